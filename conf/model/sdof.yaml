# SDOF torsional gear pair with backlash (gearmodels/models/sdof.py, docs/models.md).
# Defaults and valid ranges of every parameter are declared once, in the model module, and
# composed in here from `sdof_defaults`; set values below or in a study.
defaults:
  - sdof_defaults
  - _self_
