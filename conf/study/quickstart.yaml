# @package _global_
# The default study: small (a minute or less here) and it exercises the whole path:
# 2 load cases x 3 damping ratios x 150 frequencies on the SDOF model.
defaults:
  - override /model: sdof

study:
  name: quickstart
  description: SDOF gear pair, light and heavy load, three damping ratios, Omega in [0.3, 2.0]
  axes:
    load_case:
      cases:
        light: {force_ratio: 0.5}
        heavy: {force_ratio: 2.0}
    damping:
      param: xi
      values: [0.03, 0.05, 0.07]
    frequency:
      param: Omega
      linspace: [0.3, 2.0, 150]
  series:
    - {load_case: light, damping: 0.03, frequency: 0.6}
    - {load_case: heavy, damping: 0.03, frequency: 1.2}

model:
  params:
    f_h: 0.2
    b: 1.0
    kappa: [0.2]

# small chunks so that both workers of the LocalCluster get work
chunk_points: 100

solver:
  transient_periods: 200
  kept_periods: 64
  max_period: 16
