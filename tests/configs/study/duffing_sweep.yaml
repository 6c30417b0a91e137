# @package _global_
# A frequency sweep of the test model duffing_one_sided (tests/duffing_model.py), found on
# hydra.searchpath=[file://<this folder's parent>] with the model registered from outside the package.
defaults:
  - override /model: duffing_one_sided

study:
  name: duffing_sweep
  description: Duffing oscillator with a one-sided spring, Omega in [0.5, 2.4]
  axes:
    frequency:
      param: Omega
      linspace: [0.5, 2.4, 20]
  series:
    - {frequency: 1.2}

model:
  params:
    F: 1.0
    k_c: 4.0
    d: 0.5

chunk_points: 5

solver:
  steps_per_period: 128
  transient_periods: 100
  kept_periods: 16
  max_period: 8
