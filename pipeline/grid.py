"""A study's labelled parameter grid and its cutting into chunks.

A grid is the outer product of its axes, in the order the study lists them. A chunk is a
rectangular block of the grid; one chunk is one Dask task and one chunk-aligned region of every
gridded variable of the store, so no two tasks ever write the same zarr chunk.

An axis sweeps a model parameter, a solver setting (``solver.<key>``), a component of the initial
state (``initial.<state>``: several initial conditions per point, basins of attraction) or a named
bundle of parameters. In a continued sweep (``study.continued``) the points along one axis are
integrated in order, each from the state the previous one ended in; chunks then span that axis
completely, and with ``direction: both`` a ``direction`` axis (up, down) is added in front.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from gearmodels.models.base import Model
from gearmodels.params import Param, ParameterError
from pipeline.config import SHAPE_SETTINGS, Config, ConfigError, SolverConfig, StudyConfig, validate_settings

SOLVER_PREFIX = "solver."
INITIAL_PREFIX = "initial."
DIRECTION_AXIS = "direction"
DIRECTIONS = ("up", "down", "both")


@dataclass(frozen=True)
class Axis:
    """One grid dimension. ``param`` names the swept model parameter (or ``solver.<key>``, or
    ``initial.<state>``); a bundle axis has ``cases`` instead: case name -> {parameter: value}."""

    name: str
    values: tuple
    param: str | None = None
    cases: dict[str, dict[str, Any]] | None = None
    long_name: str | None = None  # for the store coordinate, where the axis is not a parameter
    # an axis of points of another grid (a refinement level, pipeline/refine.py), whose cases bundle
    # each point's parameters: per axis of that grid its coordinate (values, attrs), the initial-state
    # components its initial-state axes set, and, in a continued sweep, the whole state each point
    # starts from in place of the model's start (the state its neighbour's records end in)
    labels: dict[str, tuple[tuple, dict]] | None = None
    initial_components: dict[str, tuple[float, ...]] | None = None
    start_states: tuple[tuple[float, ...], ...] | None = None

    @property
    def initial_state(self) -> str | None:
        """The state component an initial-state axis sets, else None."""
        if self.param and self.param.startswith(INITIAL_PREFIX):
            return self.param[len(INITIAL_PREFIX):]
        return None

    def __len__(self) -> int:
        return len(self.values)

    @property
    def bundled_params(self) -> list[str]:
        return sorted({p for case in (self.cases or {}).values() for p in case})


@dataclass(frozen=True)
class Chunk:
    """One block of the grid: its index in the chunk grid and its slice along every axis."""

    id: int
    index: tuple[int, ...]
    region: tuple[slice, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(s.stop - s.start for s in self.region)


@dataclass(frozen=True)
class Grid:
    axes: tuple[Axis, ...]
    chunk_shape: tuple[int, ...]
    continued: str | None = None  # the axis a continued sweep walks along, None: fresh points
    direction: str = "up"  # of the continued sweep: up, down or both (then a direction axis)

    @property
    def dims(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    @property
    def chunk_counts(self) -> tuple[int, ...]:
        return tuple(-(-n // c) for n, c in zip(self.shape, self.chunk_shape))

    @property
    def swept_params(self) -> set[str]:
        """Parameters set per point by an axis (swept or bundled), not by the fixed config."""
        return {p for a in self.axes for p in ([a.param] if a.param else a.bundled_params)}

    @property
    def n_chunks(self) -> int:
        return math.prod(self.chunk_counts)

    def chunk(self, chunk_id: int) -> Chunk:
        """Chunk number ``chunk_id`` in C order of the chunk grid (the order of the done record)."""
        index = tuple(int(i) for i in np.unravel_index(chunk_id, self.chunk_counts))
        region = tuple(slice(i * c, min((i + 1) * c, n)) for i, c, n in zip(index, self.chunk_shape, self.shape))
        return Chunk(chunk_id, index, region)

    def chunks(self) -> list[Chunk]:
        return [self.chunk(cid) for cid in range(self.n_chunks)]

    def lane_values(self, region: tuple[slice, ...]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Per-lane model and solver values for the points of ``region`` (C order).

        Returns (model values, solver values): each maps a parameter to a per-lane array.
        Initial-state axes are in neither (see :meth:`initial_states`).
        """
        shape = tuple(s.stop - s.start for s in region)
        model_values: dict[str, Any] = {}
        solver_values: dict[str, np.ndarray] = {}
        for dim, (axis, sl) in enumerate(zip(self.axes, region)):
            picked = list(axis.values[sl])
            if axis.cases is not None:
                for name in axis.bundled_params:
                    column = [axis.cases[c].get(name) for c in picked]
                    model_values[name] = _typed_per_lane(column, dim, shape)
            elif axis.param.startswith(SOLVER_PREFIX):
                solver_values[axis.param[len(SOLVER_PREFIX):]] = _typed_per_lane(picked, dim, shape)
            elif axis.initial_state is None:
                model_values[axis.param] = _typed_per_lane(picked, dim, shape)
        return model_values, solver_values

    def initial_states(self, region: tuple[slice, ...], base: tuple[float, ...],
                       state_names: tuple[str, ...]) -> np.ndarray:
        """``(n_state, P)`` initial state of every point of ``region`` (C order): ``base`` with the
        components the initial-state axes set."""
        shape = tuple(s.stop - s.start for s in region)
        states = np.repeat(np.asarray(base, dtype=float)[:, None], math.prod(shape), axis=1)
        for dim, (axis, sl) in enumerate(zip(self.axes, region)):
            if axis.initial_state is not None:
                states[state_names.index(axis.initial_state)] = _per_lane(list(axis.values[sl]), dim, shape)
            for state, values in (axis.initial_components or {}).items():
                states[state_names.index(state)] = _per_lane(list(values[sl]), dim, shape)
            if axis.start_states is not None:
                for k in range(len(state_names)):
                    states[k] = _per_lane([point[k] for point in axis.start_states[sl]], dim, shape)
        return states

    @property
    def starts_given(self) -> bool:
        """Whether :meth:`initial_states` gives whole states that the model's start must not replace."""
        return any(axis.start_states is not None for axis in self.axes)

    def sweep_order(self, region: tuple[slice, ...]) -> np.ndarray:
        """``(steps, lines)`` flat indices (C order of ``region``) of the point each line integrates
        at each step; a line's next step starts from the state its previous one ended in.

        Fresh points are one step of every point. A continued sweep walks each line of the
        continued axis (which the region spans completely) in increasing or decreasing order of
        its values, by the line's direction.
        """
        shape = tuple(s.stop - s.start for s in region)
        index = np.arange(math.prod(shape)).reshape(shape)
        if self.continued is None:
            return index.reshape(1, -1)
        dim = self.dims.index(self.continued)
        ascending = np.argsort(np.asarray(self.axes[dim].values, dtype=float), kind="stable")
        lines = np.moveaxis(index, dim, 0)
        up = lines[ascending].reshape(shape[dim], -1)
        down = lines[ascending[::-1]].reshape(shape[dim], -1)
        if self.direction != "both":
            return up if self.direction == "up" else down
        d = self.dims.index(DIRECTION_AXIS)
        of_point = _per_lane(list(self.axes[d].values[region[d]]), d, shape)
        return np.where(of_point[up[0]] == "down", down, up)


def _per_lane(column: list, dim: int, shape: tuple[int, ...]) -> np.ndarray:
    """The values along axis ``dim`` of a region of ``shape``, repeated over its other axes (C order)."""
    arr = np.empty(len(column), dtype=object)
    arr[:] = column
    expand = [1] * len(shape)
    expand[dim] = len(column)
    return np.broadcast_to(arr.reshape(expand), shape).ravel()


def _typed_per_lane(column: list, dim: int, shape: tuple[int, ...]) -> np.ndarray:
    """:func:`_per_lane` of ``column``: a float array when it holds numbers (None: NaN), else object
    (choices, harmonics). The types are read from the column, not from every lane."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) or v is None for v in column):
        return _per_lane(column, dim, shape).astype(float)
    return _per_lane(column, dim, shape)


def auto_chunk_shape(shape: tuple[int, ...], chunk_points: int, unit_dims: set[int],
                     full_dims: set[int] = frozenset()) -> tuple[int, ...]:
    """Chunks of about ``chunk_points`` points, filled from the last (fastest) axis backwards.

    ``unit_dims`` must have chunk size 1 (solver-setting axes: one kernel call per setting),
    ``full_dims`` their whole length (a continued sweep's axis: one task walks whole lines).
    """
    chunk = [shape[d] if d in full_dims else 1 for d in range(len(shape))]
    budget = max(1, chunk_points // math.prod(chunk))
    for dim in reversed(range(len(shape))):
        if dim in unit_dims or dim in full_dims:
            continue
        chunk[dim] = max(1, min(shape[dim], budget))
        budget = max(1, budget // chunk[dim])
    return tuple(chunk)


def build_grid(study: StudyConfig, model: Model, solver: SolverConfig, chunk_points: int,
               fixed: dict[str, Any] | None = None) -> Grid:
    """Expand the study's axes, checking every value with the model's own declarations. A case
    that leaves out a parameter another case of its axis sets takes it from ``fixed`` (the study's
    model parameters; default the model's defaults)."""
    if not study.axes:
        raise ConfigError("study.axes is empty: allowed at least one axis, e.g. "
                          "frequency: {param: Omega, linspace: [0.1, 2.0, 100]}")
    axes = []
    swept: dict[str, str] = {}
    for name, spec in study.axes.items():
        key = f"study.axes.{name}"
        axis = _build_axis(name, spec, key, model, solver, {**model.params.defaults(), **(fixed or {})})
        for param in ([axis.param] if axis.param else axis.bundled_params):
            if param in swept:
                raise ConfigError(f"{key} sets {param}, which axis {swept[param]!r} already sweeps: "
                                  "allowed one axis per parameter")
            swept[param] = name
        axes.append(axis)
    continued, direction = _continued(study, axes)
    unit_dims = {i for i, a in enumerate(axes) if a.param and a.param.startswith(SOLVER_PREFIX)}
    full_dims = {i for i, a in enumerate(axes) if a.name == continued}
    shape = tuple(len(a) for a in axes)
    return Grid(tuple(axes), auto_chunk_shape(shape, chunk_points, unit_dims, full_dims), continued, direction)


def _continued(study: StudyConfig, axes: list[Axis]) -> tuple[str | None, str]:
    """Check ``study.continued`` against the axes (adding the direction axis for ``both``)."""
    spec = study.continued
    if spec.axis is None:
        return None, "up"
    key = "study.continued"
    if spec.direction not in DIRECTIONS:
        raise ConfigError(f"{key}.direction = {spec.direction!r} is not allowed: one of {', '.join(DIRECTIONS)}")
    allowed = [a.name for a in axes if a.cases is None and not a.param.startswith(SOLVER_PREFIX)
               and a.initial_state is None]
    if spec.axis not in allowed:
        what = ("is not a grid axis" if spec.axis not in [a.name for a in axes]
                else "does not sweep a model parameter")
        raise ConfigError(f"{key}.axis = {spec.axis!r} {what}: allowed an axis of a model parameter "
                          f"({', '.join(allowed) or 'none in this study'})")
    if spec.direction == "both":
        if DIRECTION_AXIS in [a.name for a in axes]:
            raise ConfigError(f"{key}.direction = 'both' adds the grid axis {DIRECTION_AXIS!r}, which study.axes "
                              "already has: allowed another name for that axis")
        axes.insert(0, Axis(DIRECTION_AXIS, ("up", "down"), cases={"up": {}, "down": {}},
                            long_name=f"direction of the continued sweep along {spec.axis}"))
    return spec.axis, spec.direction


def axis_length(spec) -> int:
    """How many values an axis spec asks for (1 for a malformed one, which build_grid reports)."""
    if spec.cases is not None:
        return max(len(spec.cases), 1)
    listed = len(spec.values) if spec.values is not None else 0
    if spec.linspace is not None and len(spec.linspace) == 3:
        count = spec.linspace[2]
        return (int(count) if float(count).is_integer() and count >= 1 else 1) + listed
    return max(listed, 1)


def _build_axis(name: str, spec, key: str, model: Model, solver: SolverConfig, fixed: dict[str, Any]) -> Axis:
    given = [k for k in ("values", "linspace", "cases") if getattr(spec, k) is not None]
    if len(given) != 1 and given != ["values", "linspace"]:
        raise ConfigError(f"{key} must give one of values, linspace (or both: their union) or cases "
                          f"(got {', '.join(given) or 'none'})")
    if spec.cases is not None:
        if spec.param is not None:
            raise ConfigError(f"{key}.param is not allowed with cases: each case names its own parameters")
        if not spec.cases:
            raise ConfigError(f"{key}.cases is empty: allowed at least one named case")
        cases = {}
        for case, settings in spec.cases.items():
            try:
                cases[str(case)] = model.validate(dict(settings))
            except ParameterError as exc:
                raise ConfigError(exc.at(f"{key}.cases.{case}.{exc.param}")) from None
        bundled = {param for settings in cases.values() for param in settings}
        cases = {case: {param: settings.get(param, fixed[param]) for param in sorted(bundled)}
                 for case, settings in cases.items()}
        return Axis(name, tuple(cases), cases=cases)
    if spec.param is None:
        raise ConfigError(f"{key}.param is required: allowed a parameter of model {model.name!r} "
                          f"({', '.join(p.name for p in model.params)}), solver.<setting> or initial.<state>")
    if spec.linspace is not None:
        if len(spec.linspace) != 3 or not float(spec.linspace[2]).is_integer() or spec.linspace[2] < 1:
            raise ConfigError(f"{key}.linspace = {list(spec.linspace)} is not allowed: [start, stop, count] with count >= 1")
        if not all(math.isfinite(v) for v in spec.linspace[:2]):
            raise ConfigError(f"{key}.linspace = {list(spec.linspace)} is not allowed: a finite start and stop")
        values = np.linspace(spec.linspace[0], spec.linspace[1], int(spec.linspace[2])).tolist()
        if spec.values is not None:
            # a sweep plus the points a document singles out, e.g. the frequencies of its spectra;
            # a listed value within rounding of a sweep point replaces it (no near-twin points)
            listed = [float(v) for v in spec.values]
            tol = 1e-9 * max(abs(spec.linspace[1] - spec.linspace[0]), abs(spec.linspace[0]), 1e-300)
            values = sorted([v for v in values if min(abs(v - w) for w in listed) > tol] + listed)
    else:
        values = list(spec.values)
    if not values:
        raise ConfigError(f"{key}.values is empty: allowed at least one value")
    # 1 and 1.0 are one grid point
    if len({float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else repr(v) for v in values}) != len(values):
        raise ConfigError(f"{key}.values has repeated entries: allowed distinct values")
    if spec.param.startswith(SOLVER_PREFIX):
        return Axis(name, tuple(_solver_axis_values(spec.param, values, key, solver)), param=spec.param)
    if spec.param.startswith(INITIAL_PREFIX):
        return Axis(name, tuple(_initial_axis_values(spec.param, values, key, model)), param=spec.param)
    if spec.param not in model.params:
        raise ConfigError(f"{key}.param = {spec.param!r} is not a parameter of model {model.name!r}: "
                          f"allowed {', '.join(p.name for p in model.params)}, solver.<setting> or initial.<state>")
    decl = model.params[spec.param]
    if not isinstance(decl, Param):
        raise ConfigError(f"{key}.param = {spec.param!r} is not a scalar parameter: sweep it through cases instead")
    where = "linspace point" if spec.linspace is not None else "values"
    try:
        checked = tuple(decl.check(v, f"{key}.{where}[{i}]") for i, v in enumerate(values))
    except ParameterError as exc:
        raise ConfigError(str(exc)) from None
    return Axis(name, checked, param=spec.param)


def _initial_axis_values(param: str, values: list, key: str, model: Model) -> list[float]:
    state = param[len(INITIAL_PREFIX):]
    if state not in model.state_names:
        raise ConfigError(f"{key}.param = {param!r} is not a state of model {model.name!r}: allowed "
                          + ", ".join(INITIAL_PREFIX + s for s in model.state_names))
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"{key}.values[{i}] = {v!r} is not allowed: a finite number for {param}")
    return [float(v) for v in values]


def _solver_axis_values(param: str, values: list, key: str, solver: SolverConfig) -> list:
    setting = param[len(SOLVER_PREFIX):]
    if not hasattr(solver, setting) or setting in SHAPE_SETTINGS or setting == "method":
        allowed = sorted(k for k in vars(solver) if k not in SHAPE_SETTINGS and k != "method")
        raise ConfigError(f"{key}.param = {param!r} cannot be swept: allowed solver.{', solver.'.join(allowed)}")
    kind = type(getattr(solver, setting))
    out = []
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (kind is int and int(v) != v):
            raise ConfigError(f"{key}.values[{i}] = {v!r} is not allowed: a {kind.__name__} for solver.{setting}")
        probe = SolverConfig(**{**vars(solver), setting: kind(v)})
        _probe_solver(probe, f"{key}.values[{i}]")
        out.append(kind(v))
    return out


def _probe_solver(solver: SolverConfig, key: str) -> None:
    try:
        validate_settings(Config(solver=solver))
    except ConfigError as exc:
        raise ConfigError(f"{key}: {exc}") from None
