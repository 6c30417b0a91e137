# The Duffing oscillator with a one-sided spring of tests/duffing_model.py, a model from outside the
# package: its defaults come from the model's declarations, registered as model_defaults/<name>.
defaults:
  - /model_defaults/duffing_one_sided@_here_
  - _self_
