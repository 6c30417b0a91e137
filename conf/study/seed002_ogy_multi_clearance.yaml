# @package _global_
defaults:
  - override /model: multi_clearance

study:
  name: seed002_ogy_multi_clearance
  description: pole-placement control of a period-1 orbit with two unstable multipliers on the 3-DOF model, by the transmission-error amplitude
  reproduces: >-
    Seed 002 conclusion 2, "improved OGY algorithm effectively stabilizes high-dimensional spur gear
    systems", read as Romeiras et al.'s (1992) pole placement for maps with more than one unstable
    direction, on the 6-state multi_clearance model in the chaotic heavy-load band of
    seed003_frequency_damping (Delta = 2, xi = 0.03, Omega = 0.75). Its period-1 orbit has a complex
    pair of multipliers of modulus 1.57 (two unstable directions); perturbing the transmission-error
    amplitude f_h = 0.2 by at most 0.02 once per forcing period moves both to 0, from every initial
    state of the grid. Choices and results: docs/models.md, "Chaos control".
  axes:
    Y0:
      param: initial.Y
      linspace: [-1.0, 1.0, 8]
    Y10:
      param: initial.Y1
      linspace: [-0.5, 0.5, 8]
  control:
    parameter: f_h
    period: 1
    capture_radius: 0.05
    dp_max: 0.02
    hold_periods: 100
    search_periods: 1000

model:
  params:
    Omega: 0.75
    xi: 0.03
    force_ratio: 2.0
    f_h: 0.2
    b: 1.0
    bearing_clearance: 0.25
    f1: 0.15
    f2: 0.15
    kappa: [0.2]
    psi: [0.0]

solver: {transient_periods: 1200, kept_periods: 300, max_period: 16, period_rtol: 1e-5}
