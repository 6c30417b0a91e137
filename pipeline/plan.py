"""From a validated config to an immutable study plan: model, grid, solver, series points, hash.

The plan is what every Dask task receives; it is small (axis values, not per-point arrays) and
deterministic, so a task's key and its region follow from the plan and the chunk id alone.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
import yaml

from gearmodels import RK4Settings
from gearmodels.analysis.flash import FLASH_VARIABLES
from gearmodels.analysis.metrics import METRIC_VARIABLES
from gearmodels.integrate import ACCURACY_LIMIT, step_refusal, steps_needed
from gearmodels.models import get_model, model_module
from gearmodels.models.base import ModelError
from gearmodels.solvers import get_solver, selected_settings
from gearmodels.thermal import Coupling
from gearmodels.params import Param, ParameterError
from pipeline.config import (AnalysisConfig, Config, ConfigError, ContinuationConfig, ControlConfig, RefineConfig,
                             SolverConfig, ThermalConfig, TransientConfig, validate_settings)
from pipeline.grid import Grid, auto_chunk_shape, axis_length, build_grid

#: config sections the hash covers: physics, grid and numerics; not executor, chunking or paths
HASHED_KEYS = ("model.name", "model.params (all, defaults filled)", "model.initial_state",
               "study.axes", "study.series", "study.continued", "study.metrics (when on)",
               "study.flash_temperature (when on)", "study.thermal (when coupled)", "study.control (when on)",
               "solver.*", "analysis.* (when an analysis is on)")


@dataclass(frozen=True)
class StudyPlan:
    study: str
    model_name: str
    params: dict[str, Any]  # every model parameter, validated, defaults filled
    initial_state: tuple[float, ...]
    grid: Grid
    solver: SolverConfig
    series_points: tuple[tuple[int, ...], ...]  # grid indices of the points with a time series
    config_yaml: str
    config_hash: str
    # the per-point analyses (Lyapunov exponents, motion classification) and the grid indices
    # of the points listed in points.csv / points.md
    analysis: AnalysisConfig = field(default_factory=AnalysisConfig)
    table_points: tuple[tuple[int, ...], ...] = ()
    poincare_points: tuple[tuple[int, ...], ...] = ()  # grid indices of the Poincare-map panels
    basin_axes: tuple[str, ...] = ()  # the two initial-state axes of the basin figure, if any
    # the continuation stage's settings: outside the config hash, its results have their own
    continuation: ContinuationConfig = field(default_factory=ContinuationConfig)
    # the module defining the model, so that a worker process in which it is not registered (a
    # model from outside the package, registered by a call) imports it; outside the config hash
    model_module: str | None = None
    # the contact metrics of every point (study.metrics): stored for every contact of the model
    metrics: bool = False
    # the flash temperature of every point (study.flash_temperature), over the same contacts
    flash: bool = False
    # study.thermal: in coupled mode every point's delta_T is settled before it is integrated
    thermal: ThermalConfig = field(default_factory=ThermalConfig)
    # study.transient: records of the response from t = 0 at the series points
    transient: TransientConfig = field(default_factory=TransientConfig)
    # study.refine: outside the config hash; the refined points are stored with hashes of their own
    refine: RefineConfig = field(default_factory=RefineConfig)
    # study.control: every point integrated under OGY / pole-placement control
    control: ControlConfig = field(default_factory=ControlConfig)

    @cached_property
    def spectrum_bins(self) -> int:
        """The frequency bins of study.transient's spectra: those of the series point with the longest
        window after ``spectrum_after`` (the others NaN-padded); once per plan, not per chunk."""
        omega = point_frequencies(self.model, self.params, self.grid, self.series_points)
        n_samples = self.solver.kept_periods * self.solver.steps_per_period
        return (n_samples - int(spectrum_start(self.transient, self.solver, omega).min())) // 2 + 1

    @property
    def coupled(self) -> bool:
        return self.thermal.mode == "coupled"

    @property
    def model(self):
        # looked up, never stored: a pickled model would carry its compiled kernel to the
        # workers as a fresh function that numba's cache cannot serve
        return get_model(self.model_name, self.model_module)

    def solver_for(self, overrides: dict[str, Any] | None = None) -> SolverConfig:
        """The solver settings of a chunk: the study's, with its solver-axis values applied."""
        # axis values arrive as floats; each setting keeps its declared type
        typed = {k: type(getattr(self.solver, k))(v) for k, v in (overrides or {}).items()}
        return SolverConfig(**{**asdict(self.solver), **typed})

    def estimated_store_bytes(self) -> int:
        return store_bytes(self.grid.size, len(self.model.states), self.solver, len(self.series_points),
                           len(self.model.outputs), len(self.model.records), self.n_metric_contacts,
                           self.n_flash_contacts)

    @property
    def n_metric_contacts(self) -> int:
        """The contacts whose metrics the store holds (none with the metrics off)."""
        return len(self.model.contacts) if self.metrics else 0

    @property
    def n_flash_contacts(self) -> int:
        """The contacts whose flash temperature the store holds (none with it off)."""
        return len(self.model.contacts) if self.flash else 0

    def estimated_task_bytes(self) -> int:
        """Peak working memory of one task: the chunk's records (computed, then reshaped and
        encoded for the store) and the kernel tables, which are built per 256 lanes; the series
        outputs build such tables for every series sample. With the metrics, each contact's
        records in the kernel's output and the metrics reduced from them."""
        lanes = math.prod(self.grid.chunk_shape)
        n_state = len(self.model.states)
        n_contacts = self.n_metric_contacts
        contact_records = sum(len(c.records()) for c in self.model.contacts) if n_contacts else 0
        contact_records += sum(len(c.flash_records()) for c in self.model.contacts) if self.flash else 0
        per_lane = (self.solver.kept_periods * (n_state + 2 + len(self.model.records) + contact_records
                                                + self.solver.local_maxima_per_period) + 2
                    + metric_values(self.solver.kept_periods, n_contacts)
                    + flash_values(self.solver.kept_periods, self.n_flash_contacts))
        tables = (self.solver.steps_per_period + 2) * 3 * 4 * min(lanes, 256)
        per_sample = n_state + (len(self.model.outputs) + 3 * 4 if self.model.outputs else 0)
        series = len(self.series_points) * self.solver.kept_periods * self.solver.steps_per_period * per_sample
        return 8 * (3 * lanes * per_lane + tables + series)


def rk4_settings(s: SolverConfig) -> RK4Settings:
    """The integrator's part of the solver settings."""
    return RK4Settings(steps_per_period=s.steps_per_period, transient_periods=s.transient_periods,
                       kept_periods=s.kept_periods, divergence_bound=s.divergence_bound,
                       max_local_maxima=s.local_maxima_per_period)


def solver_settings(s: SolverConfig, metrics: bool = False, flash: bool = False):
    """The selected solver (``solver.method``) and its settings; ``metrics``: the kernels also
    record every contact's metrics records (study.metrics), ``flash`` its flash temperature's
    (study.flash_temperature)."""
    solver = get_solver(s.method)
    return solver, solver.make_settings({**asdict(rk4_settings(s)), **asdict(s), "metrics": metrics, "flash": flash})


def metric_values(kept_periods: int, n_contacts: int) -> int:
    """Values per grid point of the contact metrics (gearmodels.analysis.metrics.METRIC_VARIABLES)."""
    return n_contacts * sum(kept_periods if v.per_period else 1 for v in METRIC_VARIABLES.values())


def flash_values(kept_periods: int, n_contacts: int) -> int:
    """Values per grid point of the flash temperature (gearmodels.analysis.flash.FLASH_VARIABLES)."""
    return n_contacts * sum(kept_periods if v.per_period else 1 for v in FLASH_VARIABLES.values())


def store_bytes(n_points: int, n_state: int, solver: SolverConfig, n_series: int, n_output: int = 0,
                n_records: int = 0, n_contacts: int = 0, n_flash_contacts: int = 0) -> int:
    """Uncompressed size of a store: its upper bound on disk (``n_records``: the model's own per-period
    records; a local-maxima one counted as one value per period; ``n_contacts``: the contacts whose
    metrics are stored)."""
    per_point = (solver.kept_periods * (n_state + 2 + n_records + solver.local_maxima_per_period) + 2
                 + metric_values(solver.kept_periods, n_contacts) + flash_values(solver.kept_periods, n_flash_contacts))
    series = n_series * solver.kept_periods * solver.steps_per_period * (n_state + n_output)
    return 8 * (n_points * per_point + series)


def grid_points(cfg: Config) -> int:
    """The number of grid points the study's axes ask for, without expanding them."""
    return math.prod(axis_length(spec) for spec in cfg.study.axes.values())


def make_plan(cfg: Config) -> StudyPlan:
    """Validate everything in ``cfg`` that defines the study and build its plan."""
    validate_settings(cfg)
    try:
        model = get_model(cfg.model.name)
    except KeyError as exc:
        raise ConfigError(f"model.name: {exc.args[0]}") from None
    solver = get_solver(cfg.solver.method)
    try:
        solver.check_model(model)
    except ModelError as exc:
        raise ConfigError(f"solver.method = {solver.name!r}: {exc}") from None
    if cfg.study.metrics and not model.contacts:
        raise ConfigError(f"study.metrics = true is not allowed: model {model.name!r} declares no contacts "
                          "(Model.contacts): allowed false")
    if cfg.study.flash_temperature:
        _check_flash_model(model)
    if cfg.analysis.lyapunov and solver.name != "rk4":
        raise ConfigError(f"analysis.lyapunov integrates the variational equations with RK4, not with solver.method "
                          f"= {solver.name!r}: allowed solver=rk4, or analysis.lyapunov=false")
    try:
        fixed = model.validate(dict(cfg.model.params))
    except ParameterError as exc:
        raise ConfigError(exc.at(f"model.params.{exc.param}")) from None
    params = {**model.params.defaults(), **fixed}
    initial = _initial_state(cfg, model)
    grid = build_grid(cfg.study, model, cfg.solver, cfg.chunk_points, params)
    if cfg.study.flash_temperature or cfg.study.thermal.mode != "prescribed":
        _check_thermal(cfg, model, params, grid)
    _check_combinations(model, params, grid, cfg.solver, solver.study_limit)
    series = _series_points(cfg.study, grid)
    _check_transient(cfg, model, grid, series)
    poincare_points = tuple(grid_point(f"study.plots.poincare_points[{i}]", point, grid)
                            for i, point in enumerate(cfg.study.plots.poincare_points))
    if len(set(series)) != len(series):
        raise ConfigError("study.series names the same grid point twice: allowed distinct points")
    basins = _basin_axes(grid, cfg.study.plots.basin_axes)
    _check_control(cfg, model, params, grid, solver)
    hashed = {
        "model": {"name": model.name, "params": _jsonable(params), "initial_state": list(initial)},
        "study": {"axes": _jsonable({a.name: {"param": a.param, "values": list(a.values), "cases": a.cases}
                                     for a in grid.axes}),
                  "series": [list(p) for p in series],
                  # absent when off: the hashes of stores without metrics stay as they were
                  **({"metrics": True} if cfg.study.metrics else {}),
                  **({"flash_temperature": True} if cfg.study.flash_temperature else {}),
                  **({"thermal": asdict(cfg.study.thermal)} if cfg.study.thermal.mode != "prescribed" else {}),
                  **({"transient": asdict(cfg.study.transient)} if cfg.study.transient.outputs else {}),
                  **({"control": asdict(cfg.study.control)} if cfg.study.control.parameter else {})},
        # the selected solver's settings: the hashes of rk4 stores, and of newmark stores without
        # HHT damping, stay as they were
        "solver": _hashed_solver(cfg),
        # absent when off: the hashes of stores without analyses stay as they were
        **({"analysis": asdict(cfg.analysis)} if analyses_on(cfg.analysis) else {}),
    }
    if grid.continued is not None:  # absent otherwise: the hashes of fresh-sweep stores stay as they were
        hashed["study"]["continued"] = {"axis": grid.continued, "direction": grid.direction}
    digest = hashlib.sha256(json.dumps(hashed, sort_keys=True).encode()).hexdigest()
    resolved = {"model": {"name": model.name, "params": _jsonable(params),
                          "initial_state": dict(zip(model.state_names, initial))},
                "study": _jsonable(asdict(cfg.study)), "solver": selected_settings(cfg.solver.method, asdict(cfg.solver)),
                "analysis": asdict(cfg.analysis)}
    table_points = tuple(grid_point(f"study.plots.table_points[{i}]", point, grid)
                         for i, point in enumerate(cfg.study.plots.table_points))
    return StudyPlan(cfg.study.name, model.name, params, initial, grid, cfg.solver, series,
                     yaml.safe_dump(resolved, sort_keys=False), digest, poincare_points=poincare_points,
                     basin_axes=basins, analysis=cfg.analysis, table_points=table_points,
                     continuation=cfg.study.continuation, model_module=model_module(model.name),
                     metrics=cfg.study.metrics, flash=cfg.study.flash_temperature, thermal=cfg.study.thermal,
                     transient=cfg.study.transient, refine=cfg.study.refine, control=cfg.study.control)


def _check_control(cfg: Config, model, params: dict, grid: Grid, solver) -> None:
    """study.control: a scalar parameter of the model that stays in range and keeps the switching
    phases under the largest perturbation, a grid of initial states only, fresh points, RK4."""
    c, key = cfg.study.control, "study.control"
    if c.parameter is None:
        return
    scalars = [p.name for p in model.params if isinstance(p, Param)]
    if c.parameter not in scalars:
        raise ConfigError(f"{key}.parameter = {c.parameter!r} is not a scalar parameter of model {model.name!r}: "
                          f"allowed {', '.join(scalars)}")
    for axis in grid.axes:
        if axis.initial_state is None:
            raise ConfigError(f"{key} needs a grid of initial states: axis {axis.name!r} is not an initial-state "
                              "axis (one orbit and one law per study): allowed axes with param initial.<state>")
    if grid.continued is not None:
        raise ConfigError(f"{key} with study.continued is not allowed: every controlled point starts afresh")
    if cfg.study.refine.axis is not None:
        raise ConfigError(f"{key} with study.refine is not allowed: allowed study.refine.axis = null")
    if solver.name != "rk4":
        raise ConfigError(f"{key} controls the RK4 lane kernel's map, not solver.method = {solver.name!r}: "
                          "allowed solver=rk4")
    horizon = cfg.solver.transient_periods + cfg.solver.kept_periods
    if c.hold_periods >= horizon:
        raise ConfigError(f"{key}.hold_periods = {c.hold_periods} is not allowed: fewer than the periods "
                          f"integrated (solver.transient_periods + solver.kept_periods = {horizon})")
    unknown = sorted(set(c.guess) - set(model.state_names))
    if unknown or (c.guess and len(c.guess) != len(model.state_names)):
        raise ConfigError(f"{key}.guess = {dict(c.guess)} is not allowed: every state of model {model.name!r} "
                          f"({', '.join(model.state_names)}), or none")
    nominal = float(params[c.parameter])
    decl = model.params[c.parameter]
    for value in (nominal - c.dp_max, nominal + c.dp_max):
        try:
            decl.check(value, c.parameter)
        except ParameterError:
            raise ConfigError(f"{key}.dp_max = {c.dp_max:g} takes {c.parameter} = {nominal:g} to {value:g}, "
                              f"outside its range: allowed a smaller dp_max") from None
        moved = model.lane_arrays({**params, c.parameter: value})
        if not np.array_equal(model.switching_phases(moved), model.switching_phases(model.lane_arrays(params)),
                              equal_nan=True):
            raise ConfigError(f"{key}.parameter = {c.parameter!r} moves the switching phases of model "
                              f"{model.name!r}, on which a period's steps are fixed: allowed another parameter")


#: the most grid points study.series_every_point stores a time series of
MAX_SERIES_POINTS = 1024


def _series_points(study, grid: Grid) -> tuple[tuple[int, ...], ...]:
    if not study.series_every_point:
        return tuple(grid_point(f"study.series[{i}]", point, grid) for i, point in enumerate(study.series))
    if study.series:
        raise ConfigError("study.series lists points while study.series_every_point = true: allowed one of the two")
    if grid.size > MAX_SERIES_POINTS:
        raise ConfigError(f"study.series_every_point = true on a grid of {grid.size} points is not allowed: "
                          f"at most {MAX_SERIES_POINTS} (each stores its whole time series)")
    return tuple(tuple(int(i) for i in index) for index in np.ndindex(*grid.shape))


def point_frequencies(model, params: dict, grid: Grid, points) -> np.ndarray:
    """The forcing frequency (the model's ``frequency`` lane, which its ``derive`` may compute) at
    each of the grid ``points``."""
    omega = []
    for point in points:
        values, _ = grid.lane_values(tuple(slice(i, i + 1) for i in point))
        omega.append(float(model.lane_arrays({**params, **values})[model.frequency][0]))
    return np.array(omega, dtype=float)


#: the fewest samples a spectrum of study.transient is taken over
MIN_SPECTRUM_SAMPLES = 64


def spectrum_start(transient: TransientConfig, solver: SolverConfig, omega: np.ndarray) -> np.ndarray:
    """Per point of forcing frequency ``omega``, the first sample at or after ``transient.spectrum_after``."""
    spacing = 2 * np.pi / np.asarray(omega) / solver.steps_per_period
    return np.ceil(transient.spectrum_after / spacing * (1.0 - 1e-12)).astype(np.int64)


def _check_transient(cfg: Config, model, grid: Grid, series) -> None:
    """study.transient: outputs of the model, a response kept from t = 0, windows inside it, series points."""
    transient, solver = cfg.study.transient, cfg.solver
    if not transient.outputs:
        if transient.spectrum:
            raise ConfigError("study.transient.spectrum needs study.transient.outputs: allowed a list of the "
                              "model's outputs")
        return
    names = [o.name for o in model.outputs]
    for key in ("outputs", "spectrum"):
        for i, name in enumerate(getattr(transient, key)):
            if name not in names:
                raise ConfigError(f"study.transient.{key}[{i}] = {name!r} is not an output of model {model.name!r}: "
                                  f"allowed {', '.join(names) or 'none'}")
    if not model.contacts:
        raise ConfigError(f"study.transient is not allowed: model {model.name!r} declares no contacts (Model.contacts)")
    if solver.transient_periods != 0:
        raise ConfigError(f"study.transient needs the response from t = 0: solver.transient_periods = "
                          f"{solver.transient_periods} is not allowed: allowed 0")
    if not 1 <= transient.periods < solver.kept_periods:
        raise ConfigError(f"study.transient.periods = {transient.periods} is not allowed: 1 to solver.kept_periods - 1 "
                          f"= {solver.kept_periods - 1}")
    if not series:
        raise ConfigError("study.transient needs time series: allowed study.series points or "
                          "study.series_every_point = true")
    if not (math.isfinite(transient.spectrum_after) and transient.spectrum_after >= 0.0):
        raise ConfigError(f"study.transient.spectrum_after = {transient.spectrum_after} is not allowed: a time >= 0")
    if transient.spectrum:
        omega = point_frequencies(model, {**model.params.defaults(), **model.validate(dict(cfg.model.params))},
                                  grid, series)
        samples = solver.kept_periods * solver.steps_per_period - spectrum_start(transient, solver, omega)
        if samples.min() < MIN_SPECTRUM_SAMPLES:
            duration = solver.kept_periods * 2 * np.pi / omega.max()
            raise ConfigError(f"study.transient.spectrum_after = {transient.spectrum_after:g} {model.time_units} "
                              f"leaves {max(int(samples.min()), 0)} samples of the series: allowed a time that leaves "
                              f"at least {MIN_SPECTRUM_SAMPLES} (the series lasts {duration:g} {model.time_units})")


def coupling(thermal: ThermalConfig) -> Coupling:
    """The coupled thermal mode's settings (gearmodels.thermal.Coupling) of ``study.thermal``."""
    return Coupling(**{k: v for k, v in asdict(thermal).items() if k != "mode"})


def _check_flash_model(model) -> None:
    """study.flash_temperature needs a model whose contact declares a flash temperature and takes a
    gear entry."""
    if not any(contact.flash for contact in model.contacts) or "backlash_scale" not in model.params:
        raise ConfigError(f"study.flash_temperature = true is not allowed: model {model.name!r} declares no flash "
                          "temperature (Contact.flash) or takes no gear entry: allowed false, or model=sdof, "
                          "sdof_contact_damping or friction_sdof")


def _check_thermal(cfg: Config, model, params: dict, grid: Grid) -> None:
    """study.flash_temperature, and the coupled thermal mode (which needs it), need at every point a
    gear entry's length scale (``backlash_scale > 0``, set by ``gear=<name>``); the coupled mode
    computes delta_T, so no axis may set it."""
    thermal = cfg.study.thermal
    if thermal.mode not in ("prescribed", "coupled"):
        raise ConfigError(f"study.thermal.mode = {thermal.mode!r} is not allowed: one of prescribed, coupled")
    if thermal.mode == "coupled":
        if not cfg.study.flash_temperature:
            raise ConfigError("study.thermal.mode = 'coupled' settles delta_T from the flash temperature: allowed "
                              "with study.flash_temperature = true")
        try:
            coupling(thermal)
        except ParameterError as exc:
            raise ConfigError(exc.at(f"study.thermal.{exc.param}")) from None
        for axis in grid.axes:
            if axis.param == "delta_T" or "delta_T" in axis.bundled_params:
                raise ConfigError(f"study.axes.{axis.name} sets delta_T, which study.thermal.mode = 'coupled' computes: "
                                  "allowed no axis of delta_T (or mode prescribed)")
        if grid.continued is not None:
            raise ConfigError("study.continued is not allowed with study.thermal.mode = 'coupled': allowed a fresh sweep")
        if cfg.solver.method != "rk4":
            raise ConfigError(f"study.thermal.mode = 'coupled' settles delta_T with the RK4 lane kernel, not solver.method "
                              f"= {cfg.solver.method!r}: allowed solver=rk4")
    values = [params["backlash_scale"]]
    for axis in grid.axes:
        if axis.param == "backlash_scale":
            values += list(axis.values)
        for case in (axis.cases or {}).values():
            values += [case["backlash_scale"]] if "backlash_scale" in case else []
    if min(float(v) for v in values) <= 0.0:
        raise ConfigError("study.flash_temperature = true needs a gear entry for its scales: add gear=seed000 (or "
                          "another entry of conf/gear/), or set model.params.backlash_scale > 0 (m)")


def analyses_on(analysis: AnalysisConfig) -> bool:
    return analysis.lyapunov or analysis.classify


def _basin_axes(grid: Grid, named: list[str] | None) -> tuple[str, ...]:
    """The two initial-state axes of the basin figure: ``named``, or the first two with several
    values (none: no basins)."""
    initial = [a.name for a in grid.axes if a.initial_state is not None and len(a) > 1]
    if named is None:
        return tuple(initial[:2]) if len(initial) >= 2 else ()
    if len(named) != 2 or len(set(named)) != 2 or not set(named) <= set(initial):
        raise ConfigError(f"study.plots.basin_axes = {list(named)} is not allowed: two distinct initial-state "
                          f"axes with several values ({', '.join(initial) or 'none in this study'})")
    return tuple(named)


def _hashed_solver(cfg: Config) -> dict:
    settings = selected_settings(cfg.solver.method, asdict(cfg.solver))
    if settings.get("hht_alpha") == 0.0:
        del settings["hht_alpha"]
    return settings


def _initial_state(cfg: Config, model) -> tuple[float, ...]:
    names = model.state_names
    unknown = set(cfg.model.initial_state) - set(names)
    if unknown:
        raise ConfigError(f"model.initial_state.{sorted(unknown)[0]} is not a state of model {model.name!r}: "
                          f"allowed {', '.join(names)}")
    values = []
    for name in names:
        v = cfg.model.initial_state.get(name, 0.0)
        if not math.isfinite(v):
            raise ConfigError(f"model.initial_state.{name} = {v} is out of range: allowed a finite number")
        values.append(float(v))
    return tuple(values)


#: grid points whose lane arrays are built at once by the checks before any work
_CHECK_BLOCK = 65536


def _check_combinations(model, params: dict[str, Any], grid: Grid, solver: SolverConfig,
                        limit: float | None = ACCURACY_LIMIT) -> None:
    """Cross-parameter checks (e.g. stiffness harmonics) and the step size of every grid point
    (against the solver's ``limit`` on ``|lambda| h``, :data:`gearmodels.integrate.ACCURACY_LIMIT`
    for RK4; None: no step check), before any work.

    The grid is walked in blocks of :data:`_CHECK_BLOCK` points, so a huge grid is never expanded
    at once. ``solver.steps_per_period`` is never a grid axis (it shapes the store), so one step
    count holds for every point; the refusal names the point that needs the most steps, so the value
    it suggests is safe for the whole grid.
    """
    blocks = replace(grid, chunk_shape=auto_chunk_shape(grid.shape, _CHECK_BLOCK, set()))
    worst = None
    for block in blocks.chunks():
        values, _ = blocks.lane_values(block.region)
        try:
            lanes = model.lane_arrays({**params, **values})
        except ParameterError as exc:
            raise ConfigError(exc.at(_parameter_key(grid, exc.param))) from None
        if limit is None:
            continue
        # lanes are one per point, or a single one when only initial states vary
        n_points = math.prod(block.shape)
        needed, rate = (np.broadcast_to(a, (n_points,)) for a in steps_needed(model, lanes, limit))
        lane = int(needed.argmax())
        if needed[lane] > solver.steps_per_period and (worst is None or needed[lane] > worst[0]):
            omega = float(np.broadcast_to(lanes[model.frequency], (n_points,))[lane])
            worst = (int(needed[lane]), omega, float(rate[lane]), _point_label(blocks, block.region, lane))
    if worst is not None:
        needed, omega, rate, where = worst
        raise ConfigError(step_refusal(model, solver.steps_per_period, needed, omega, rate, limit,
                                       f" (grid point {where})", setting="solver.steps_per_period"))


def _parameter_key(grid: Grid, param: str | None) -> str:
    """The config key of a model parameter (an axis sweeping it, else ``model.params``)."""
    if param is None:
        return "model.params"
    name = param.split("[")[0]
    axis = next((a for a in grid.axes if a.param == name or (a.cases and any(name in c for c in a.cases.values()))),
                None)
    return f"study.axes.{axis.name}: {param}" if axis is not None else f"model.params.{param}"


def _point_label(grid: Grid, region: tuple[slice, ...], flat: int) -> str:
    """``axis=value, ...`` of point ``flat`` (C order) of ``region``."""
    index = np.unravel_index(flat, tuple(s.stop - s.start for s in region))
    return ", ".join(f"{a.name}={a.values[s.start + i]:g}" if a.cases is None else f"{a.name}={a.values[s.start + i]}"
                     for a, s, i in zip(grid.axes, region, index))


def grid_point(key: str, point: dict[str, Any], grid: Grid) -> tuple[int, ...]:
    """Grid indices of ``point`` (axis name -> case name or value, nearest value per numeric
    axis; axes of one value may be left out), checked with errors naming ``key``."""
    unknown = set(point) - set(grid.dims)
    if unknown:
        raise ConfigError(f"{key}.{sorted(unknown)[0]} is not a grid axis: allowed {', '.join(grid.dims)}")
    index = []
    for axis in grid.axes:
        if axis.name not in point:
            if len(axis) == 1:
                index.append(0)
                continue
            raise ConfigError(f"{key}.{axis.name} is required: the axis has {len(axis)} values")
        value = point[axis.name]
        if axis.cases is not None:
            if value not in axis.values:
                raise ConfigError(f"{key}.{axis.name} = {value!r} is not a case: allowed {', '.join(axis.values)}")
            index.append(axis.values.index(value))
            continue
        values = np.asarray(axis.values, dtype=float)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}.{axis.name} = {value!r} is not a number")
        span = values.max() - values.min()
        step = span / max(len(values) - 1, 1)
        if not (values.min() - 0.5 * step <= value <= values.max() + 0.5 * step):
            raise ConfigError(f"{key}.{axis.name} = {value} is outside the sweep: allowed "
                              f"[{values.min():g}, {values.max():g}]")
        index.append(int(np.abs(values - value).argmin()))
    return tuple(index)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj
