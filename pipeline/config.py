"""Structured config (the schema Hydra's composed config is checked against) and its validation.

Everything a run needs is checked here, before any store, cluster or figure is touched: types
and unknown keys by OmegaConf against the dataclasses, value ranges by each model's own parameter
declarations, and the consistency of the grid. Every failure is one line naming the key and
what is allowed (:class:`ConfigError`).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import re
import shutil
import typing
from dataclasses import dataclass, field
from numbers import Number
from pathlib import Path
from typing import Any, Optional

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException
from yaml import MarkedYAMLError

from gearmodels.analysis.classify import MIN_SAMPLES
from gearmodels.analysis.harmonic_balance import HarmonicBalanceSettings
from gearmodels.solvers import SOLVERS, check_hht_alpha
from gearmodels.params import ParameterError
from gearmodels.settings import (ANALYSIS_TRANSIENT_PERIODS, AVERAGING_PERIODS, DIVERGENCE_BOUND, KEPT_PERIODS,
                                 MAX_LOCAL_MAXIMA, RENORMALIZE_EVERY, STEPS_PER_PERIOD, TRANSIENT_PERIODS,
                                 check_settings)


class ConfigError(ValueError):
    """A config mistake, reported as one line before any work starts.

    ``key`` is the config key the line begins with (``solver.steps_per_period``, or a config
    group option such as ``model/nonexistent``), None where the mistake is not one key's.
    """

    @property
    def key(self) -> str | None:
        found = _LEADING_KEY.match(str(self))
        if found and found.group(1) in {f.name for f in dataclasses.fields(Config)}:
            return found.group(0)
        return None


# a dotted config key, optionally indexed (study.axes.damping.values[1]) or a group option (model/x)
_LEADING_KEY = re.compile(r"([A-Za-z_]\w*)(?:[./][\w+-]+|\[\d+\])*(?=[ :]|$)")


@dataclass
class ModelConfig:
    name: str = "sdof"
    params: dict[str, Any] = field(default_factory=dict)
    initial_state: dict[str, float] = field(default_factory=dict)


@dataclass
class AxisConfig:
    """One grid axis: a swept parameter (``param`` with ``values`` or ``linspace``), or a named
    bundle of parameter settings (``cases``, e.g. load cases ``light``/``heavy``)."""

    param: Optional[str] = None
    values: Optional[list[Any]] = None
    linspace: Optional[list[float]] = None
    cases: Optional[dict[str, dict[str, Any]]] = None


@dataclass
class PlotConfig:
    bifurcation_axis: Optional[str] = None
    # poincare (stroboscopic samples) or local_maxima (needs solver.local_maxima_per_period > 0)
    bifurcation_variable: str = "poincare"
    period_map_axes: Optional[list[str]] = None
    # about the pixel resolution of a panel at the figures' size and dpi
    x_bins: int = 300
    max_frequency_bins: int = 800
    # grid points (coordinate dicts like study.series, nearest value per axis) whose stored
    # Poincare samples are drawn one panel each in poincare_maps.png
    poincare_points: list[dict[str, Any]] = field(default_factory=list)
    # grid points whose scalar results (period, motion, exponents, K, extremes) are listed in
    # points.csv and points.md next to the figures
    table_points: list[dict[str, Any]] = field(default_factory=list)
    # x* of the vibration-intensity map (intensity_map.png: where max x_max > x*); null: no map
    intensity_threshold: Optional[float] = None
    # the two initial-state axes of basins.png (default: the first two with several values) and
    # the tolerance, relative to the panel's mean response swing, within which two periodic
    # points' cycles of Poincare samples are one attractor
    basin_axes: Optional[list[str]] = None
    basin_tolerance: float = 1e-3


@dataclass
class ContinuedConfig:
    """A continued sweep: along ``axis`` the state at the end of one point is the initial state of
    the next, in increasing (``up``), decreasing (``down``) or both orders of its values. No axis:
    every point starts from the initial state."""

    axis: Optional[str] = None
    direction: str = "up"


@dataclass
class ContinuationConfig:
    """Pseudo-arclength continuation of the periodic orbits at one grid point (``at``: axis name ->
    case or value, nearest per axis; the continued parameter's axis may be left out) in
    ``parameter`` from ``start`` towards ``direction`` within ``bounds``, switching branch at period
    doubling up to ``max_period`` (docs/models.md "Periodic orbits and continuation"). The start
    orbit is sought after ``transient_periods`` from the model's initial state. ``method``: shooting
    or harmonic_balance (``harmonics`` of Omega/period on ``samples`` AFT samples per forcing
    period; docs/models.md "Harmonic balance"). Null parameter: off."""

    parameter: Optional[str] = None
    start: Optional[float] = None
    bounds: Optional[list[float]] = None
    direction: str = "down"
    at: dict[str, Any] = field(default_factory=dict)
    period: int = 1
    max_period: int = 8
    step: float = 0.01
    min_step: float = 1e-5
    max_step: float = 0.05
    max_points: int = 400
    steps_per_period: int = STEPS_PER_PERIOD.default
    transient_periods: int = TRANSIENT_PERIODS.default
    method: str = "shooting"
    harmonics: int = 32
    samples: int = 512


@dataclass
class ThermalConfig:
    """How the gears' bulk temperature rise delta_T is set: ``prescribed`` (a model parameter, or an
    axis) or ``coupled``: settled at every point from its own mean flash temperature by ISO/TS
    6336-20's relation (gearmodels/thermal.py, whose Coupling declares the ranges), then integrated."""

    mode: str = "prescribed"
    relaxation: float = 0.5
    tolerance: float = 0.1
    max_iterations: int = 40
    block_periods: int = 50
    lubrication_factor: float = 1.0
    contact_factor: float = 1.0


@dataclass
class TransientConfig:
    """Records of the response from t = 0 at the study's series points (seed 004;
    gearmodels/analysis/transient.py): each of ``outputs``' largest value over the first ``periods``
    forcing periods and after them, the mesh's tooth separations and back-side contacts, and the
    amplitude spectrum of each of ``spectrum`` after the time ``spectrum_after`` (the model's time
    units). Off while ``outputs`` is empty; needs solver.transient_periods = 0."""

    outputs: list[str] = field(default_factory=list)
    periods: int = 20
    spectrum: list[str] = field(default_factory=list)
    spectrum_after: float = 0.0


@dataclass
class RefineConfig:
    """Adaptive refinement after the base grid (pipeline/refine.py): along ``axis``, for every
    combination of the other axes, each interval whose end points differ by one of ``criteria``
    (detected period, motion type, impact class tsi) or by more than ``jumps[name]`` in a stored
    quantity is bisected, level by level, while it is at least twice ``min_spacing`` wide (default:
    the axis' smallest spacing / 2^max_level), up to ``max_level`` levels and ``max_points``
    refined points in all. No axis: off."""

    axis: Optional[str] = None
    criteria: list[str] = field(default_factory=lambda: ["period"])
    jumps: dict[str, float] = field(default_factory=dict)
    max_level: int = 4
    min_spacing: Optional[float] = None
    max_points: int = 1000


@dataclass
class ControlConfig:
    """OGY / pole-placement chaos control at every grid point (gearmodels/analysis/control.py,
    docs/models.md "Chaos control"): the period-``period`` unstable orbit of the lane kernel's map
    (Newton from ``guess``, a state mapping, or from the closest returns of the attractor reached
    from the initial state in ``search_periods``) is held by perturbing ``parameter`` once per
    forcing period by at most ``dp_max``, while the state is within ``capture_radius`` of it; the
    unstable multipliers are moved to ``poles`` (default 0). A point is captured when it stays
    within the radius for ``hold_periods``. The grid's axes must be initial-state axes. Null
    parameter: off."""

    parameter: Optional[str] = None
    period: int = 1
    capture_radius: float = 0.05
    dp_max: float = 0.01
    poles: Optional[list[float]] = None
    guess: dict[str, float] = field(default_factory=dict)
    search_periods: int = 2000
    hold_periods: int = 50


@dataclass
class StudyConfig:
    name: str = "quickstart"
    description: str = ""
    # what the study reproduces, for its report (report.html; paragraphs split by blank lines);
    # like the description, not part of the config hash
    reproduces: str = ""
    # untyped here so that `+study.axes.<name>={...}` can add an axis from the command line;
    # apply_schema checks every axis against AxisConfig
    axes: dict[str, Any] = field(default_factory=dict)
    series: list[dict[str, Any]] = field(default_factory=list)
    # a time series at every grid point of a small grid (study.series then stays empty)
    series_every_point: bool = False
    transient: TransientConfig = field(default_factory=TransientConfig)
    plots: PlotConfig = field(default_factory=PlotConfig)
    continued: ContinuedConfig = field(default_factory=ContinuedConfig)
    continuation: ContinuationConfig = field(default_factory=ContinuationConfig)
    # the contact metrics (dynamic load, disengagement, tooth impacts) of every grid point, for every
    # contact the model declares (Model.contacts; gearmodels/analysis/metrics.py)
    metrics: bool = False
    # Blok's flash temperature of every grid point (gearmodels/analysis/flash.py): needs a model whose
    # mesh declares one (Contact.flash) and a gear entry (gear=<name>, conf/gear/) for its scales
    flash_temperature: bool = False
    thermal: ThermalConfig = field(default_factory=ThermalConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)
    control: ControlConfig = field(default_factory=ControlConfig)


@dataclass
class SolverConfig:
    method: str = "rk4"
    # the step settings' defaults and ranges: gearmodels/settings.py (local_maxima_per_period is its
    # max_local_maxima)
    steps_per_period: int = STEPS_PER_PERIOD.default
    transient_periods: int = TRANSIENT_PERIODS.default
    kept_periods: int = KEPT_PERIODS.default
    max_period: int = 32
    period_rtol: float = 1e-6
    period_atol: float = 1e-9
    divergence_bound: float = DIVERGENCE_BOUND.default
    local_maxima_per_period: int = MAX_LOCAL_MAXIMA.default
    # method newmark only (gearmodels.solvers.NewmarkSettings): HHT's alpha in [-1/3, 0] (0: average
    # acceleration, no numerical damping) and each step's Newton iteration
    hht_alpha: float = 0.0
    newton_tolerance: float = 1e-10
    newton_iterations: int = 25


@dataclass
class AnalysisConfig:
    """Per-point nonlinear analyses (docs/models.md: "Lyapunov exponents", "Motion classification")."""

    lyapunov: bool = False  # the Lyapunov spectrum of every point
    classify: bool = False  # the motion type of every point (needs lyapunov and >= 1000 kept periods)
    # the exponents start from the state the records end in (on the attractor the records show,
    # also in continued sweeps); these periods let the tangent vectors settle before averaging
    transient_periods: int = ANALYSIS_TRANSIENT_PERIODS.default
    averaging_periods: int = AVERAGING_PERIODS.default
    renormalize_every: int = RENORMALIZE_EVERY.default
    # decision rule of the classification: |lambda_1| <= lyapunov_tol (per unit tau) is zero;
    # the 0-1 test's K above zero_one_threshold is chaotic; median over zero_one_frequencies
    # random c drawn from zero_one_seed
    lyapunov_tol: float = 2e-3
    zero_one_threshold: float = 0.5
    zero_one_frequencies: int = 32
    zero_one_seed: int = 0


@dataclass
class ExecutorConfig:
    kind: str = "local"
    address: Optional[str] = None
    n_workers: Optional[int] = None
    threads_per_worker: int = 1
    memory_limit: str = "auto"
    dashboard_address: Optional[str] = ":0"
    # seconds a run waits for a worker of the cluster: for the first one, and again whenever it has
    # none (or cannot reach the scheduler) mid-run, before it fails with its finished chunks kept
    worker_timeout: float = 60.0
    # batch-queue clusters (kind slurm or pbs, through dask-jobqueue): per job
    jobs: int = 1
    cores: int = 1
    memory: str = "4GB"
    processes: int = 1
    walltime: str = "01:00:00"
    queue: Optional[str] = None
    account: Optional[str] = None
    job_extra_directives: list[str] = field(default_factory=list)
    job_script_prologue: list[str] = field(default_factory=list)
    scheduler_host: Optional[str] = None


@dataclass
class ExploreConfig:
    """stage=explore's server (pipeline/explore.py): where it listens; port 0 takes a free one."""

    address: str = "127.0.0.1"
    port: int = 5006


@dataclass
class Config:
    model: ModelConfig = field(default_factory=ModelConfig)
    study: StudyConfig = field(default_factory=StudyConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    analysis: AnalysisConfig = field(default_factory=AnalysisConfig)
    executor: ExecutorConfig = field(default_factory=ExecutorConfig)
    explore: ExploreConfig = field(default_factory=ExploreConfig)
    stage: str = "all"
    results_root: str = "results"
    chunk_points: int = 4096
    progress: bool = True
    # resume a store whose finished chunks were computed by other physics or numerics code
    resume_with_changed_code: bool = False


STAGES = ("all", "run", "plot", "report", "explore", "verify", "repair", "continuation")
SOLVER_METHODS = tuple(SOLVERS)
EXECUTOR_KINDS = ("local", "distributed", "slurm", "pbs")
#: solver settings that define the store's shape: never a grid axis
SHAPE_SETTINGS = ("kept_periods", "max_period", "local_maxima_per_period", "steps_per_period")
_STUDY_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def one_line(exc: BaseException) -> str:
    """The first line of an OmegaConf/Hydra error, prefixed with the key it concerns; a YAML
    error names the file and line."""
    cause = exc
    while cause is not None and not isinstance(cause, MarkedYAMLError):
        cause = cause.__cause__ or cause.__context__
    if cause is not None and cause.problem_mark is not None:
        mark = cause.problem_mark
        context = f" ({cause.context})" if cause.context else ""
        return f"{mark.name}, line {mark.line + 1}: {cause.problem}{context}"
    inner = exc
    # the innermost cause that says something (a bare TimeoutError under an OSError says nothing)
    while (inner.__cause__ is not None and str(inner.__cause__).strip()
           and not isinstance(inner, OmegaConfBaseException)):
        inner = inner.__cause__
    key = getattr(inner, "full_key", None)
    text = (str(getattr(inner, "msg", None) or inner).strip() or type(inner).__name__).splitlines()[0]
    return f"{key}: {text}" if key and key not in text else text


def check_known_keys(node: Any, schema: type, prefix: str = "") -> None:
    """Refuse a key that is not a field of ``schema``, in it and in every section under it.

    The merge with the structured config would keep a key added with ``+`` (Hydra's composed
    config already carries the schema's type, so OmegaConf does not refuse it there). Fields
    typed as mappings stay open: their keys are checked elsewhere (model parameters and initial
    state by the model, axes against :class:`AxisConfig`, case and point keys against the grid).
    """
    if not isinstance(node, dict):
        return
    fields = typing.get_type_hints(schema)
    for key, value in node.items():
        if key not in fields:
            close = difflib.get_close_matches(str(key), fields, n=1)
            hint = f" (did you mean {prefix}{close[0]}?)" if close else ""
            raise ConfigError(f"{prefix}{key} is not a setting{hint}: allowed {', '.join(fields)}")
        if dataclasses.is_dataclass(fields[key]):
            check_known_keys(value, fields[key], f"{prefix}{key}.")


def apply_schema(cfg: DictConfig) -> Config:
    """Check types and unknown keys of a composed config against :class:`Config`."""
    check_known_keys(OmegaConf.to_container(cfg, resolve=False), Config)
    try:
        merged = OmegaConf.merge(OmegaConf.structured(Config), cfg)
        config = OmegaConf.to_object(merged)
    except OmegaConfBaseException as exc:
        raise ConfigError(one_line(exc)) from exc
    axes = {}
    for name, spec in config.study.axes.items():
        try:
            axes[name] = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(AxisConfig), spec))
        except OmegaConfBaseException as exc:
            key = f"study.axes.{name}" + (f".{exc.full_key}" if getattr(exc, "full_key", None) else "")
            raise ConfigError(f"{key}: {str(exc.msg or exc).strip().splitlines()[0]}") from exc
        except ValueError as exc:  # not a mapping
            raise ConfigError(f"study.axes.{name} = {spec!r} is not allowed: a mapping with param and "
                              "values / linspace, or cases") from exc
    config.study.axes = axes
    return config


def _check_int(value: int, key: str, lower: int, upper: int | None = None) -> None:
    if value < lower or (upper is not None and value > upper):
        allowed = f">= {lower}" if upper is None else f"in [{lower}, {upper}]"
        raise ConfigError(f"{key} = {value} is out of range: allowed {allowed}")


def check_step_settings(section: str, values: dict[str, Any], settings: dict[str, str] | None = None) -> None:
    """The step settings of one config ``section`` (config key -> value) through their declarations
    (:func:`gearmodels.settings.check_settings`); ``settings`` maps a config key to its setting's
    name where the two differ."""
    settings = settings or {}
    named = {settings.get(key, key): value for key, value in values.items()}
    try:
        check_settings(named, {settings.get(key, key): f"{section}.{key}" for key in values})
    except ParameterError as exc:
        raise ConfigError(str(exc)) from None


def validate_settings(cfg: Config) -> None:
    """Checks that need no model: stage, solver, executor and path settings."""
    for key, value, allowed in (("stage", cfg.stage, STAGES), ("solver.method", cfg.solver.method, SOLVER_METHODS),
                                ("executor.kind", cfg.executor.kind, EXECUTOR_KINDS)):
        if value not in allowed:
            raise ConfigError(f"{key} = {value!r} is not allowed: one of {', '.join(allowed)}")
    _check_int(cfg.explore.port, "explore.port", 0, 65535)
    s = cfg.solver
    check_step_settings("solver", {"steps_per_period": s.steps_per_period, "transient_periods": s.transient_periods,
                                   "kept_periods": s.kept_periods, "divergence_bound": s.divergence_bound,
                                   "local_maxima_per_period": s.local_maxima_per_period},
                        {"local_maxima_per_period": "max_local_maxima"})
    _check_int(s.max_period, "solver.max_period", 1)
    # period detection compares two cycles of the longest period
    _check_int(s.kept_periods, "solver.kept_periods", 2 * s.max_period)
    _check_int(s.newton_iterations, "solver.newton_iterations", 1)
    defaults = SolverConfig()
    for other in SOLVERS.values():
        for name in other.own_settings:
            if other.name != s.method and getattr(s, name) != getattr(defaults, name):
                raise ConfigError(f"solver.{name} is a setting of solver.method = {other.name!r}, not of "
                                  f"{s.method!r}: allowed with solver={other.name}")
    for key, value in (("solver.period_rtol", s.period_rtol), ("solver.period_atol", s.period_atol),
                       ("solver.newton_tolerance", s.newton_tolerance)):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{key} = {value} is out of range: allowed a finite number > 0")
    try:
        check_hht_alpha(s.hht_alpha, "solver.hht_alpha")
    except ParameterError as exc:
        raise ConfigError(str(exc)) from None
    _check_int(cfg.chunk_points, "chunk_points", 1)
    validate_analysis(cfg)
    validate_continuation(cfg)
    validate_refine(cfg.study.refine)
    validate_control(cfg.study.control)
    variables = ("poincare", "local_maxima")
    if cfg.study.plots.bifurcation_variable not in variables:
        raise ConfigError(f"study.plots.bifurcation_variable = {cfg.study.plots.bifurcation_variable!r} is not "
                          f"allowed: one of {', '.join(variables)}")
    if not (math.isfinite(cfg.study.plots.basin_tolerance) and cfg.study.plots.basin_tolerance > 0):
        raise ConfigError(f"study.plots.basin_tolerance = {cfg.study.plots.basin_tolerance} is out of range: "
                          "allowed a finite number > 0")
    if cfg.study.plots.bifurcation_variable == "local_maxima" and not s.local_maxima_per_period:
        raise ConfigError("study.plots.bifurcation_variable = 'local_maxima' needs solver.local_maxima_per_period "
                          ">= 1: allowed poincare, or record local maxima")
    e = cfg.executor
    if e.kind == "distributed" and not e.address:
        raise ConfigError("executor.address is required with executor=distributed: allowed tcp://HOST:PORT")
    if e.n_workers is not None:
        _check_int(e.n_workers, "executor.n_workers", 1)
    _check_int(e.threads_per_worker, "executor.threads_per_worker", 1)
    if not (math.isfinite(e.worker_timeout) and e.worker_timeout > 0):
        raise ConfigError(f"executor.worker_timeout = {e.worker_timeout} is out of range: allowed a finite number > 0")
    if e.kind in ("slurm", "pbs"):
        _check_int(e.jobs, "executor.jobs", 1)
        _check_int(e.cores, "executor.cores", 1)
        _check_int(e.processes, "executor.processes", 1, e.cores)
    if not _STUDY_NAME.match(cfg.study.name) or ".." in cfg.study.name:
        raise ConfigError(f"study.name = {cfg.study.name!r} is not allowed: letters, digits, '_', '-', '.' "
                          "(no path separators or '..'), starting with a letter or digit")


def validate_analysis(cfg: Config) -> None:
    """The analysis settings, and what the classification needs of the solver."""
    a = cfg.analysis
    check_step_settings("analysis", {"transient_periods": a.transient_periods, "averaging_periods": a.averaging_periods,
                                     "renormalize_every": a.renormalize_every})
    _check_int(a.zero_one_frequencies, "analysis.zero_one_frequencies", 1)
    if not (math.isfinite(a.lyapunov_tol) and a.lyapunov_tol > 0):
        raise ConfigError(f"analysis.lyapunov_tol = {a.lyapunov_tol} is out of range: allowed a finite number > 0")
    if not 0 < a.zero_one_threshold < 1:
        raise ConfigError(f"analysis.zero_one_threshold = {a.zero_one_threshold} is out of range: allowed (0, 1)")
    if a.classify and not a.lyapunov:
        raise ConfigError("analysis.classify = true needs analysis.lyapunov = true: allowed both on, or classify off")
    if a.classify and cfg.solver.kept_periods < MIN_SAMPLES:
        raise ConfigError(f"analysis.classify = true needs solver.kept_periods >= {MIN_SAMPLES} (the 0-1 test on "
                          f"non-periodic points), got {cfg.solver.kept_periods}: allowed more kept periods, or "
                          "classify off")
    threshold = cfg.study.plots.intensity_threshold
    if threshold is not None and not math.isfinite(threshold):
        raise ConfigError(f"study.plots.intensity_threshold = {threshold} is out of range: allowed a finite number")


#: how study.continuation computes the periodic orbits
CONTINUATION_METHODS = ("shooting", "harmonic_balance")


def validate_continuation(cfg: Config) -> None:
    """The model-free continuation settings (the model's own checks: pipeline.continuation)."""
    c = cfg.study.continuation
    if c.parameter is None:
        if cfg.stage == "continuation":
            raise ConfigError("stage = 'continuation' needs study.continuation.parameter: allowed a model parameter")
        return
    key = "study.continuation"
    if c.start is None or not math.isfinite(c.start):
        raise ConfigError(f"{key}.start = {c.start} is required: allowed a finite number")
    if (c.bounds is None or len(c.bounds) != 2 or not all(math.isfinite(b) for b in c.bounds)
            or not c.bounds[0] < c.bounds[1]):
        raise ConfigError(f"{key}.bounds = {c.bounds} is not allowed: [lower, upper] with lower < upper")
    if not c.bounds[0] <= c.start <= c.bounds[1]:
        raise ConfigError(f"{key}.start = {c.start} is outside {key}.bounds: allowed "
                          f"[{c.bounds[0]:g}, {c.bounds[1]:g}]")
    if c.direction not in ("up", "down"):
        raise ConfigError(f"{key}.direction = {c.direction!r} is not allowed: one of up, down")
    _check_int(c.period, f"{key}.period", 1)
    _check_int(c.max_period, f"{key}.max_period", c.period)
    _check_int(c.max_points, f"{key}.max_points", 2)
    check_step_settings(key, {"steps_per_period": c.steps_per_period, "transient_periods": c.transient_periods})
    for name, value in (("min_step", c.min_step), ("step", c.step), ("max_step", c.max_step)):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{key}.{name} = {value} is out of range: allowed a finite number > 0")
    if not c.min_step <= c.step <= c.max_step:
        raise ConfigError(f"{key}.step = {c.step} is not allowed: min_step <= step <= max_step "
                          f"({c.min_step:g}, {c.max_step:g})")
    if c.method not in CONTINUATION_METHODS:
        raise ConfigError(f"{key}.method = {c.method!r} is not allowed: one of {', '.join(CONTINUATION_METHODS)}")
    if c.method == "harmonic_balance":
        try:
            HarmonicBalanceSettings(c.harmonics, c.samples).check(c.period)
        except ValueError as exc:
            raise ConfigError(f"{key}.{exc}") from None


def validate_control(c: ControlConfig) -> None:
    """The model-free control settings (those that need the model and the grid: pipeline.plan)."""
    if c.parameter is None:
        return
    key = "study.control"
    _check_int(c.period, f"{key}.period", 1)
    _check_int(c.hold_periods, f"{key}.hold_periods", 1)
    _check_int(c.search_periods, f"{key}.search_periods", 10 * c.period)
    for name in ("capture_radius", "dp_max"):
        value = getattr(c, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigError(f"{key}.{name} = {value} is out of range: allowed a finite number > 0")
    for i, pole in enumerate(c.poles or []):
        if not (isinstance(pole, (int, float)) and abs(pole) < 1):
            raise ConfigError(f"{key}.poles[{i}] = {pole} is not allowed: a real number inside (-1, 1)")


#: what study.refine.criteria may name: the class a point's stored records put it in
REFINE_CRITERIA = ("period", "motion", "tsi")


def validate_refine(r: RefineConfig) -> None:
    """The model-free refinement settings (those that need the grid and the store: pipeline.refine)."""
    if r.axis is None:
        return
    key = "study.refine"
    for i, name in enumerate(r.criteria):
        if name not in REFINE_CRITERIA:
            raise ConfigError(f"{key}.criteria[{i}] = {name!r} is not allowed: one of {', '.join(REFINE_CRITERIA)} "
                              f"(a stored quantity's jump: {key}.jumps.<name>: tolerance)")
    if not r.criteria and not r.jumps:
        raise ConfigError(f"{key}.criteria is empty and {key}.jumps too: allowed at least one criterion")
    for name, tolerance in r.jumps.items():
        if isinstance(tolerance, bool) or not isinstance(tolerance, Number) or not (math.isfinite(tolerance)
                                                                                    and tolerance > 0):
            raise ConfigError(f"{key}.jumps.{name} = {tolerance!r} is out of range: allowed a finite number > 0")
    _check_int(r.max_level, f"{key}.max_level", 1, 30)
    _check_int(r.max_points, f"{key}.max_points", 1)
    if r.min_spacing is not None and not (math.isfinite(r.min_spacing) and r.min_spacing > 0):
        raise ConfigError(f"{key}.min_spacing = {r.min_spacing} is out of range: allowed a finite number > 0")


def store_path(cfg: Config) -> Path:
    """``<results_root>/<study>/store.zarr``; the study directory must stay inside the root."""
    try:
        root = Path(cfg.results_root).expanduser().resolve()
        study_dir = (root / cfg.study.name).resolve()
    except RuntimeError as exc:  # pathlib's report of a symlink loop
        raise ConfigError(f"results_root = {cfg.results_root!r} is not allowed: a symlink loop ({exc}): "
                          "allowed a path that resolves to a directory") from None
    if root not in study_dir.parents:
        raise ConfigError(f"study.name = {cfg.study.name!r} escapes results_root {str(root)!r}")
    return study_dir / "store.zarr"


def check_writable(root: Path, needed_bytes: int, what: str = "the store") -> None:
    """Refuse a results root we cannot write to, or one without room for the store."""
    existing = root
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK):
        raise ConfigError(f"results_root: {str(root)!r} cannot be created or written ({str(existing)!r} is not a "
                          "writable directory): allowed a writable directory")
    free = shutil.disk_usage(existing).free
    if needed_bytes > free:
        raise ConfigError(f"{what} would need a store of up to {format_bytes(needed_bytes)} but results_root has "
                          f"{format_bytes(free)} free: allowed a smaller grid, fewer kept periods or another results_root")


def check_store_writable(store: Path, stage: str) -> None:
    """Refuse an existing store that this stage would write to (chunks; the lock and the figures
    beside it) but cannot, before any work."""
    writes = {"all": (store.parent, store), "run": (store.parent, store), "repair": (store.parent, store),
              "plot": (store.parent,), "report": (store.parent,), "continuation": (store.parent,)}
    for directory in writes.get(stage, ()):
        if not os.access(directory, os.W_OK | os.X_OK):
            raise ConfigError(f"results_root: {str(directory)!r} is read-only, and stage = {stage!r} writes there: "
                              "allowed a writable results_root, or stage=verify (which only reads)")


def format_bytes(n: float) -> str:
    """A size in GiB, MiB below 1 GiB, KiB below 1 MiB: a small store on a full disk stays readable."""
    for unit, size in (("GiB", 2**30), ("MiB", 2**20)):
        if n >= size:
            return f"{n / size:,.1f} {unit}"
    return f"{n / 2**10:,.1f} KiB"


__all__ = ["Config", "ConfigError", "ParameterError", "apply_schema", "validate_settings", "store_path",
           "check_writable", "check_store_writable", "format_bytes", "one_line", "SHAPE_SETTINGS"]
