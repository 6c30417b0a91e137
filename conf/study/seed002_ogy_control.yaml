# @package _global_
defaults:
  - override /model: sdof

study:
  name: seed002_ogy_control
  description: OGY control of the unstable period-1 orbit in the chaotic band below the cascade, by the mean load, over 16 x 16 initial states
  reproduces: >-
    Seed 002 sec. 4.2 "OGY chaos control: stabilizes unstable periodic orbits (UPOs) by perturbing
    system parameters", on the SDOF pair of seed002_periodic_orbits at Omega = 1.44, below its
    period-doubling cascade, where the motion is chaotic. The period-1 orbit (a saddle, multiplier
    about -1.53) is found by Newton on the RK4 kernel's own stroboscopic map from the closest returns
    of the attractor and held by perturbing the mean load f_m = 0.1 by at most 0.01 once per forcing
    period (Ott, Grebogi & Yorke 1990), from every initial state of the grid. Choices and results:
    docs/models.md, "Chaos control".
  axes:
    x0:
      param: initial.x
      linspace: [-1.5, 1.5, 16]
    v0:
      param: initial.v
      linspace: [-1.5, 1.5, 16]
  control:
    parameter: f_m
    period: 1
    capture_radius: 0.05
    dp_max: 0.01
    hold_periods: 100

model:
  params: {Omega: 1.44, xi: 0.05, f_m: 0.1, f_h: 0.4, kappa: [0.3], b: 1.0}
  initial_state: {x: 0.1, v: 0.0}

# 1,500 periods in all; the controlled sequence from the start is control_section, the kept periods
# (poincare, period) the motion after capture for the points captured by then
solver: {transient_periods: 1200, kept_periods: 300, max_period: 16, period_rtol: 1e-5}
