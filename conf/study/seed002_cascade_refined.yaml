# @package _global_
defaults:
  - override /model: sdof
study:
  name: seed002_cascade_refined
  description: seed 002's period-doubling cascade on the SDOF model, resolved to 2.5e-5 in Omega by adaptive refinement
  reproduces: >-
    The brute-force diagram of seed002_periodic_orbits (seed 002 Table 2's cascade P1 -> P2 -> P4 -> P8 -> chaos
    on the SDOF model, Omega in [1.44, 1.62]) at the resolution of 7,201 uniform frequencies (2.5e-5) from 226 base
    points: study.refine bisects every interval whose end points differ in detected period, five levels down,
    278 points in all (benchmarks/bench_refine.py; README "Adaptive refinement").


    The period changes between settled runs are located at the same pair of frequencies as the uniform grid; the
    flicker between the period-2 orbit and a coexisting attractor near Omega = 1.47-1.48, which a fixed initial
    state lands on point by point, is not resolved (an interval whose end points agree is not bisected).
  metrics: false
  axes:
    frequency: {param: Omega, linspace: [1.44, 1.62, 226]}
  refine:
    axis: frequency
    criteria: [period]
    max_level: 5
model:
  params: {xi: 0.05, f_m: 0.1, f_h: 0.4, kappa: [0.3], b: 1.0}
  initial_state: {x: 0.1, v: 0.0}
solver: {transient_periods: 3000, kept_periods: 64, max_period: 16, period_rtol: 1e-5}
