# SDOF torsional gear pair with backlash (gearmodels/models/sdof.py, docs/models.md).
# Defaults and valid ranges of every parameter are declared once, in the model module, and
# composed in here from `model_defaults/sdof` (registered at start-up); set values below or
# in a study.
defaults:
  - /model_defaults/sdof@_here_
  - _self_
