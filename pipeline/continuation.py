"""The continuation stage: pseudo-arclength continuation of the periodic orbits of one grid point's
model in one parameter (``study.continuation``, by shooting or harmonic balance: ``method``), written to ``results/<study>/continuation/``:
``branches.nc`` (every continued orbit), ``orbits.csv``/``orbits.md`` (the coexisting orbits and
their stability per parameter window, seed 002 Table 2's layout), ``bifurcations.csv``/``.md`` and
the overlay figure ``continuation.png`` on the brute-force diagram of the study's store.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import xarray as xr

from gearmodels.analysis.continuation import KINDS, ContinuationSettings, continue_orbits
from gearmodels.analysis.harmonic_balance import HarmonicBalanceSettings, continue_harmonic_balance
from gearmodels.integrate import ACCURACY_LIMIT, check_step_size
from gearmodels.analysis.orbits import Flow
from gearmodels.params import Param, ParameterError
from pipeline.config import ConfigError
from pipeline.outputs import replacing
from pipeline.plan import StudyPlan, grid_point
from pipeline.store import CF_CONVENTIONS, cf_attrs
from pipeline.tables import continuation_tables

log = logging.getLogger("pipeline")


def check_continuation(plan: StudyPlan) -> None:
    """What needs the model and the grid: a scalar model parameter, a model with switching
    functions (its Jacobian may be the finite-difference one), the grid point ``at``, the start
    value inside the model's range."""
    c = plan.continuation
    if c.parameter is None:
        return
    model = plan.model
    decl = model.params[c.parameter] if c.parameter in model.params else None
    if not isinstance(decl, Param):
        scalars = ", ".join(p.name for p in model.params if isinstance(p, Param))
        raise ConfigError(f"study.continuation.parameter = {c.parameter!r} is not a scalar parameter of model "
                          f"{model.name!r}: allowed {scalars}")
    for key, value in (("start", c.start), ("bounds[0]", c.bounds[0]), ("bounds[1]", c.bounds[1])):
        try:
            decl.check(value, f"study.continuation.{key}")
        except ParameterError as exc:
            raise ConfigError(str(exc)) from None
    if c.method == "harmonic_balance" and model.has_memory:
        raise ConfigError(f"study.continuation.method = 'harmonic_balance' cannot represent the memory states of "
                          f"model {model.name!r}: allowed shooting")
    params, _ = start_point(plan)
    try:
        check_step_size(model, model.lane_arrays({**params, c.parameter: np.array(c.bounds, dtype=float)}),
                        c.steps_per_period, ACCURACY_LIMIT)
    except ParameterError as exc:
        raise ConfigError(exc.at(f"study.continuation.{exc.param}" if exc.param else "study.continuation")) from None


def start_point(plan: StudyPlan) -> tuple[dict, np.ndarray]:
    """The model parameters and the initial state at the grid point ``study.continuation.at``
    (the continued parameter's own axis, if any, may be left out)."""
    c = plan.continuation
    at = dict(c.at)
    for axis in plan.grid.axes:
        if axis.param == c.parameter and axis.name not in at:
            at[axis.name] = c.start
    index = grid_point("study.continuation.at", at, plan.grid)
    region = tuple(slice(i, i + 1) for i in index)
    values, _ = plan.grid.lane_values(region)
    # one point: a scalar, or a case's string or list, as a single config value would be
    params = {**plan.params, **{k: (v[0].item() if isinstance(v[0], np.generic) else v[0]) for k, v in values.items()}}
    params.pop(c.parameter, None)
    initial = plan.grid.initial_states(region, plan.initial_state, plan.model.state_names)
    return params, plan.model.starting_states({**params, c.parameter: c.start}, initial)[:, 0]


def continuation_hash(plan: StudyPlan) -> str:
    """What the continuation's results depend on: the study's physics (its config hash) and the
    continuation settings, the method and its harmonics and samples among them."""
    key = {"study": plan.config_hash, "continuation": asdict(plan.continuation)}
    return hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()


def continuation_due(plan: StudyPlan, store: Path) -> bool:
    """Whether the study has a continuation without results of these very settings beside
    ``store`` (``stage=all`` then runs it after the sweep): changed settings are never answered
    with old branches."""
    if plan.continuation.parameter is None:
        return False
    done = store.parent / "continuation" / "branches.nc"
    if not done.exists():
        return True
    with xr.open_dataset(done) as old:
        return old.attrs.get("config_hash") != continuation_hash(plan)


def run_continuation(plan: StudyPlan, store: Path) -> list[Path]:
    """Continue, write the tables and the branches, draw the overlay figure; the written paths."""
    c = plan.continuation
    model = plan.model
    params, initial = start_point(plan)
    settings = ContinuationSettings(step=c.step, min_step=c.min_step, max_step=c.max_step, max_points=c.max_points,
                                    max_period=c.max_period, steps_per_period=c.steps_per_period)
    began = time.perf_counter()
    flow = Flow(model, {**params, c.parameter: c.start}, c.steps_per_period)
    guess = flow.run(initial, c.transient_periods, variational=False).state
    direction = 1.0 if c.direction == "up" else -1.0
    if c.method == "harmonic_balance":
        result = continue_harmonic_balance(model, params, c.parameter, c.start, guess, c.period, tuple(c.bounds),
                                           direction, settings, HarmonicBalanceSettings(c.harmonics, c.samples))
    else:
        result = continue_orbits(model, params, c.parameter, c.start, guess, c.period, tuple(c.bounds), direction,
                                 settings)
    seconds = time.perf_counter() - began
    out = store.parent / "continuation"
    out.mkdir(parents=True, exist_ok=True)
    ds = branches_dataset(result, model, c, seconds)
    ds.attrs["config_hash"] = continuation_hash(plan)
    log.info("continuation %s: %d branches, %d points, %d bifurcations in %.1f s", plan.study, len(result.branches),
             ds.sizes["point"], len(result.bifurcations), seconds)
    written = continuation_tables(result, c, out)
    from pipeline.figures import continuation_figure  # matplotlib only in runs that continue

    figure = continuation_figure(store if store.exists() else None, plan, ds, dict(c.at), out)
    # last: its presence (with this config's hash) is what says the continuation's outputs are complete
    with replacing(out / "branches.nc") as temporary:
        ds.to_netcdf(temporary)
    return [out / "branches.nc", *written, *([figure] if figure else [])]


def branches_dataset(result, model, c, seconds: float) -> xr.Dataset:
    """Every continued orbit as one row of ``point`` (branches concatenated in order); the attrs
    name the method (and harmonic balance's harmonics and samples)."""
    points = [(i, b, p) for i, b in enumerate(result.branches) for p in b.points]
    n, width, n_state = len(points), max(b.period for b in result.branches), len(model.states)
    poincare = np.full((n, width, n_state), np.nan)
    mu = np.zeros((n, n_state), dtype=complex)
    for row, (_, branch, p) in enumerate(points):
        poincare[row, : branch.period] = p.poincare
        mu[row] = p.multipliers
    codes = {kind: k + 1 for k, kind in enumerate(KINDS)}
    method = {"method": c.method, **({"harmonics": c.harmonics, "samples_per_period": c.samples}
                                     if c.method == "harmonic_balance" else {})}
    return cf_attrs(xr.Dataset(
        {"branch": ("point", np.array([i for i, _, _ in points], dtype=np.int32), {"long_name": "branch index"}),
         "period": ("point", np.array([b.period for _, b, _ in points], dtype=np.int32),
                    {"long_name": "orbit period (forcing periods)", "units": "1"}),
         c.parameter: ("point", np.array([p.parameter for _, _, p in points]), {"long_name": "continued parameter"}),
         "poincare": (("point", "poincare_index", "state"), poincare,
                      {"long_name": "states at the ends of the orbit's forcing periods (from phase 0), NaN-padded"}),
         "multiplier_real": (("point", "multiplier"), mu.real, {"long_name": "Floquet multipliers, real part"}),
         "multiplier_imag": (("point", "multiplier"), mu.imag, {"long_name": "Floquet multipliers, imaginary part"}),
         "stable": ("point", np.array([p.stable for _, _, p in points], dtype=np.int8),
                    {"long_name": "1 if every |multiplier| < 1"}),
         "bifurcation": ("point", np.array([codes.get(p.bifurcation, 0) for _, _, p in points], dtype=np.int8),
                         {"long_name": "bifurcation at this point", "flag_values": list(range(len(KINDS) + 1)),
                          "flag_meanings": "none " + " ".join(KINDS)})},
        coords={"state": list(model.state_names)},
        attrs={"Conventions": CF_CONVENTIONS, "model": model.name, "parameter": c.parameter, "start": c.start,
               "bounds": list(c.bounds), "steps_per_period": c.steps_per_period, "branch_ends": " | ".join(b.end for b in result.branches),
               "branch_parents": [-1 if b.parent is None else b.parent for b in result.branches],
               "wall_seconds": seconds, **method}))
