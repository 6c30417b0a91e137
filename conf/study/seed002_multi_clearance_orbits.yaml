# @package _global_
defaults:
  - override /model: multi_clearance
study:
  name: seed002_multi_clearance_orbits
  description: seed 002 Table 2 on the 3-DOF multi-clearance model, brute force and continuation
  reproduces: >-
    Seed 002 Table 2 (coexisting periodic orbits and their stability over Omega = 1.42-1.54, sec. 4's
    3-DOF model with bearing clearances) on the multi_clearance model: the SDOF cascade's excitation
    (f_m 0.1, f_h 0.4, kappa 0.3, b 1) with mesh damping xi_m = 0.05 (xi = 0.0376), seed 003's
    bearing clearances and preloads (B_i 0.25, f_i 0.15) and supports 5 times stiffer than seed
    003's Table 1 (k_i 6e9 N/m), which moves the period-doubling cascade P1 -> P2 -> P4 -> P8 into
    Table 2's window (docs/models.md "The seed002_multi_clearance_orbits study"). The bearings
    separate and re-contact every period. The sweep is the brute-force diagram; study.continuation
    continues the orbits through it with branch switching up to P8.
  metrics: true
  axes:
    frequency: {param: Omega, linspace: [1.42, 1.58, 641]}
  plots:
    bifurcation_axis: frequency
  continuation:
    parameter: Omega
    start: 1.58
    bounds: [1.42, 1.58]
    direction: down
    max_period: 8
    step: 0.01
    max_step: 0.02
model:
  params: {xi: 0.0376, f_m: 0.1, f_h: 0.4, kappa: [0.3], psi: [0.0], b: 1.0, bearing_clearance: 0.25,
           f1: 0.15, f2: 0.15, k1: 6.0e9, k2: 6.0e9}
  # near the static equilibrium: the mesh in contact (b + f_m), both bearings pressed by their preloads
  initial_state: {Y: 1.1, Y1: 0.3, Y2: 0.3}
chunk_points: 321
solver: {transient_periods: 3000, kept_periods: 64, max_period: 16, period_rtol: 1e-5}
