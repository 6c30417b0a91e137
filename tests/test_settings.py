"""The step settings are declared once (gearmodels.settings) and checked through the declarations
wherever they are set: settings dataclasses, the orbit integrator and the config."""

import dataclasses

import pytest

from gearmodels.analysis.continuation import ContinuationSettings
from gearmodels.analysis.orbits import Flow
from gearmodels.models import get_model
from gearmodels.params import ParameterError
from gearmodels.settings import (ANALYSIS_TRANSIENT_PERIODS, ORBIT_STEPS_PER_PERIOD, SETTINGS, LyapunovSettings,
                                 RK4Settings)
from pipeline.config import AnalysisConfig, ConfigError, ContinuationConfig, SolverConfig, validate_settings
from tests.conftest import make_config

CONFIG_NAMES = {"local_maxima_per_period": "max_local_maxima"}


def test_every_default_comes_from_one_declaration():
    for settings in (RK4Settings(), LyapunovSettings(), SolverConfig(), ContinuationConfig(), AnalysisConfig()):
        for f in dataclasses.fields(settings):
            name = CONFIG_NAMES.get(f.name, f.name)
            if name not in SETTINGS or (isinstance(settings, AnalysisConfig) and name == "transient_periods"):
                continue
            assert getattr(settings, f.name) == SETTINGS[name].default, (type(settings).__name__, f.name)
    # the two contexts that start elsewhere say so in their own declaration
    assert AnalysisConfig().transient_periods == ANALYSIS_TRANSIENT_PERIODS.default == 100
    assert Flow.__init__.__defaults__[0] == ORBIT_STEPS_PER_PERIOD.default == 512
    assert ContinuationSettings().steps_per_period == SETTINGS["steps_per_period"].default == 256


@pytest.mark.parametrize("build, message", [
    (lambda: RK4Settings(steps_per_period=4), r"^steps_per_period = 4 is out of range: allowed >= 8"),
    (lambda: RK4Settings(kept_periods=-1), r"^kept_periods = -1 is out of range: allowed >= 0"),
    (lambda: RK4Settings(max_local_maxima=65), r"^max_local_maxima = 65 is out of range: allowed in \[0, 64\]"),
    (lambda: RK4Settings(divergence_bound=0.0), r"^divergence_bound = 0 is out of range: allowed divergence_bound > 0"),
    (lambda: RK4Settings(transient_periods=2.5), r"^transient_periods = 2.5 is not an integer"),
    (lambda: LyapunovSettings(averaging_periods=1001, renormalize_every=2),
     r"^averaging_periods = 1001 is not allowed: a multiple of renormalize_every = 2"),
    (lambda: ContinuationSettings(steps_per_period=2), r"^steps_per_period = 2 is out of range"),
    (lambda: Flow(get_model("sdof"), {}, steps_per_period=0), r"^steps_per_period = 0 is out of range"),
])
def test_settings_objects_are_checked_against_the_declarations(build, message):
    with pytest.raises(ParameterError, match=message):
        build()


@pytest.mark.parametrize("overrides, message", [
    (["solver.local_maxima_per_period=65"], "solver.local_maxima_per_period = 65 is out of range: allowed in [0, 64]"),
    (["solver.steps_per_period=4"], "solver.steps_per_period = 4 is out of range: allowed >= 8 (uniform steps"),
    (["analysis.renormalize_every=0"], "analysis.renormalize_every = 0 is out of range: allowed >= 1"),
    (["study=seed002_periodic_orbits", "study.continuation.transient_periods=-1"],
     "study.continuation.transient_periods = -1 is out of range: allowed >= 0"),
])
def test_config_keys_are_checked_through_the_declarations(tmp_path, overrides, message):
    with pytest.raises(ConfigError) as error:
        validate_settings(make_config(tmp_path, *overrides))
    assert str(error.value).startswith(message), str(error.value)
