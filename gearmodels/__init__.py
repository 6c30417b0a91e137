"""Gear physics, gear models and the numerical algorithms that analyse them.

No orchestration, storage or configuration framework lives here: every function takes plain
values and arrays and returns plain arrays or small result objects.
"""

from gearmodels.integrate import RK4Settings, Response, integrate_lanes, series_outputs
from gearmodels.models import available_models, get_model, register
from gearmodels.analysis.periodicity import detect_period

__version__ = "0.1.0"

__all__ = ["RK4Settings", "Response", "integrate_lanes", "series_outputs", "available_models", "get_model", "register",
           "detect_period", "__version__"]
