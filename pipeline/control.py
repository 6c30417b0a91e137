"""study.control: the orbit and the law a control study holds its points on, found once per
process from the plan (the client finds it first, so that a study without a controllable orbit
stops with one line before any task starts; every worker finds the same one)."""

from __future__ import annotations

import numpy as np

from gearmodels.analysis.control import ControlError, ControlLaw, LaneMap, control_law, find_orbit
from pipeline.config import ConfigError
from pipeline.plan import StudyPlan


#: the laws found in this process, by config hash (a worker's chunks of one study share one)
_LAWS: dict[str, ControlLaw] = {}


def control_law_of(plan: StudyPlan) -> ControlLaw:
    """The law of ``plan``'s study.control (ConfigError naming the setting when there is none)."""
    if plan.config_hash not in _LAWS:
        _LAWS[plan.config_hash] = _law(plan)
    return _LAWS[plan.config_hash]


def _law(plan: StudyPlan) -> ControlLaw:
    c, model = plan.control, plan.model
    lane_map = LaneMap(model, plan.params, c.parameter, plan.solver.steps_per_period, plan.solver.divergence_bound)
    guess = np.array([c.guess[name] for name in model.state_names]) if c.guess else None
    try:
        orbit = find_orbit(lane_map, np.array(plan.initial_state), c.period, guess, c.search_periods)
        return control_law(orbit.orbit, orbit.jacobians, orbit.sensitivity, c.capture_radius, c.dp_max, c.poles)
    except ControlError as exc:
        raise ConfigError(f"study.control ({c.parameter}, period {c.period}): {exc}") from None


def control_attrs(law: ControlLaw, plan: StudyPlan) -> dict:
    """What the store says about the orbit and the law (netCDF-safe attributes)."""
    mu = law.multipliers
    return {"control_parameter": plan.control.parameter, "control_nominal": float(plan.params[plan.control.parameter]),
            "control_period": plan.control.period, "control_orbit": law.orbit.ravel().tolist(),
            "control_multipliers_abs": np.abs(mu).tolist(), "control_multipliers_real": mu.real.tolist(),
            "control_multipliers_imag": mu.imag.tolist(), "control_gain": law.gain.tolist(),
            "control_closed_loop_abs": np.sort(np.abs(np.linalg.eigvals(law.closed_loop)))[::-1].tolist(),
            "control_capture_radius": law.capture_radius, "control_dp_max": law.dp_max,
            "control_method": "Ott, Grebogi & Yorke 1990; pole placement of Romeiras et al. 1992 "
                              "(docs/models.md, Chaos control)"}
