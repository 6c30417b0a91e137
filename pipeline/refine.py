"""Adaptive refinement (``study.refine``): resolution where the dynamics changes.

A uniform grid spends almost all of its points where nothing changes. After the base grid, for
every combination of the other axes, every interval between neighbouring points of the refined
axis whose end points differ by a criterion (the detected period, with "not periodic" one class
and "diverged" another; the motion type; the impact class tsi of any contact; or a jump of a
stored quantity beyond its tolerance) is bisected. The midpoints form a *level*, integrated by
the same kernel as the base grid, as Dask tasks; the next level looks at the union of all points
again, while an interval is at least twice ``min_spacing`` wide, for at most ``max_level`` levels
and ``max_points`` refined points in all (beyond the budget, the widest intervals first, then in
turn from every combination of the other axes along the refined axis).

Each point starts as its base-grid neighbours did: from the study's initial state, or in a
continued sweep (which must walk the refined axis) from the state its neighbour in the sweep's
direction ends in (that neighbour's last Poincare sample; the other neighbour's where it diverged).

Storage: level ``k`` is the zarr group ``refine/level_<k>`` inside the study's store, laid out as
the store of a one-axis grid: dimension ``refined_point``, whose cases bundle each point's model
parameters, with every grid axis as a coordinate along it (``frequency(refined_point)``, ...). It is
written as the base grid is (template staged then renamed, region writes, done marks after the
data, its own code record), so resume, verify and repair work on it unchanged; its points are fixed
in its template, so a resumed level computes exactly the points it was created with, and its config
hash is derived from the study's and those points; the store's consolidated metadata lists it, so
``xarray.open_zarr(store, group="refine/level_1")`` opens it. A level is its own group rather than a slice of
one growing array: its size is known only once the previous level is done, and appending to one
array would put the boundary between two levels inside a zarr chunk that two tasks then write.

:func:`refined_union` gives the base grid and every level as one dataset over the base grid's
dimensions, the refined axis being the sorted union of every value computed for any combination of
the other axes (a point not computed for its combination holds the fill values of a chunk not yet
computed) and a coordinate ``refine_level`` (0: base grid, k: level k, -1: not computed).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import xarray as xr
import zarr

from gearmodels.analysis.metrics import TSI_UNKNOWN
from gearmodels.analysis.periodicity import DIVERGED
from pipeline.config import ConfigError, ContinuationConfig, TransientConfig
from pipeline.grid import SOLVER_PREFIX, Axis, Grid, auto_chunk_shape
from pipeline.plan import StudyPlan
from pipeline.outputs import write_text
from pipeline.store import BOOKKEEPING, NOT_COMPUTED, build_template, create_or_open, grid_coords, open_store

log = logging.getLogger("pipeline")

#: the group of the levels inside the study's store, and the dimension of a level's points
REFINED, POINT_DIM = "refine", "refined_point"
#: the union's coordinate telling where each point comes from
LEVEL_COORD = "refine_level"
#: the attribute marking a level's coordinate of the refined axis
REFINED_ATTR = "refinement"
#: an interval at least this fraction of twice min_spacing is bisected (rounding of the midpoints)
_SPACING_SLACK = 1e-9


def refinable(axis: Axis) -> bool:
    """Whether ``axis`` is numeric and per point: a model parameter or an initial-state component."""
    return axis.cases is None and not axis.param.startswith(SOLVER_PREFIX)


def min_spacing(plan: StudyPlan) -> float:
    """``study.refine.min_spacing``, by default the refined axis' smallest spacing / 2^max_level."""
    r = plan.refine
    if r.min_spacing is not None:
        return float(r.min_spacing)
    values = np.sort(np.asarray(plan.grid.axes[plan.grid.dims.index(r.axis)].values, dtype=float))
    return float(np.diff(values).min()) / 2 ** r.max_level


def check_refine(plan: StudyPlan) -> None:
    """What ``study.refine`` asks of the grid and the store, checked before any work."""
    r, grid, key = plan.refine, plan.grid, "study.refine"
    if r.axis is None:
        return
    allowed = [a.name for a in grid.axes if refinable(a)]
    if r.axis not in grid.dims:
        raise ConfigError(f"{key}.axis = {r.axis!r} is not a grid axis: allowed a numeric axis "
                          f"({', '.join(allowed) or 'none in this study'})")
    axis = grid.axes[grid.dims.index(r.axis)]
    if not refinable(axis):
        what = "named cases" if axis.cases is not None else "a solver setting"
        raise ConfigError(f"{key}.axis = {r.axis!r} is not numeric per point ({what}): allowed an axis of a model "
                          f"parameter or an initial state ({', '.join(allowed) or 'none in this study'})")
    solver_axes = [a.name for a in grid.axes if a.param and a.param.startswith(SOLVER_PREFIX)]
    if solver_axes:
        raise ConfigError(f"{key} is not allowed with the solver-setting axis {solver_axes[0]!r} (a task runs one "
                          "solver setting, a level's points mix them): allowed study.refine.axis = null")
    if grid.continued not in (None, r.axis):
        raise ConfigError(f"{key}.axis = {r.axis!r} is not the continued sweep's axis {grid.continued!r}: a refined "
                          f"point continues from its neighbour along the sweep: allowed {grid.continued!r}")
    values = np.sort(np.asarray(axis.values, dtype=float))
    if values.size < 2:
        raise ConfigError(f"{key}.axis = {r.axis!r} has {values.size} value: allowed an axis of at least 2 values")
    spacing, widest = min_spacing(plan), float(np.diff(values).max())
    resolution = 8 * float(np.spacing(np.abs(values).max()))
    if spacing < resolution:
        raise ConfigError(f"{key}.min_spacing = {spacing:g} is below the float resolution of axis {r.axis!r} "
                          f"({resolution:.3g} near {np.abs(values).max():g}): allowed a spacing >= {resolution:.3g}")
    if 2 * spacing > widest * (1 + _SPACING_SLACK):
        raise ConfigError(f"{key}.min_spacing = {spacing:g} leaves no interval of axis {r.axis!r} to bisect: allowed "
                          f"at most half its widest spacing ({widest / 2:g})")
    needs = {"motion": ("analysis.classify = true", plan.analysis.classify),
             "tsi": ("study.metrics = true", plan.metrics)}
    for i, name in enumerate(r.criteria):
        if name in needs and not needs[name][1]:
            raise ConfigError(f"{key}.criteria[{i}] = {name!r} is not computed by this study: it needs "
                              f"{needs[name][0]}")
    if r.jumps:
        template = build_template(plan)
        stored = sorted(name for name, v in template.data_vars.items() if set(grid.dims) <= set(v.dims))
        for name in r.jumps:
            if name not in stored:
                raise ConfigError(f"{key}.jumps.{name} is not a quantity this study stores per point: allowed "
                                  f"{', '.join(stored)}")


def check_stored_levels(plan: StudyPlan, store: Path) -> None:
    """Refuse a refinement along another axis than the store's levels were refined along."""
    levels = stored_levels(store)
    if not levels or plan.refine.axis is None:
        return
    with xr.open_zarr(levels[0]) as first:
        axis = _refined_coordinate(first)
    if plan.refine.axis != axis:
        raise ConfigError(f"study.refine.axis = {plan.refine.axis!r}, but store {store} holds refinement levels "
                          f"along {axis!r}: allowed {axis!r}, or another study.name / results_root")


def level_path(store: Path, level: int) -> Path:
    return Path(store) / REFINED / f"level_{level}"


def stored_levels(store: Path) -> list[Path]:
    """The levels of ``store`` in order (level 1, 2, ... while they exist)."""
    levels = []
    while (level_path(store, len(levels) + 1) / "zarr.json").is_file():
        levels.append(level_path(store, len(levels) + 1))
    return levels


@dataclass(frozen=True)
class LevelPoints:
    """The points of one level: per point its base-grid index along every axis but the refined one
    (there -1), its value of the refined axis and, in a continued sweep, the state it starts from."""

    index: np.ndarray  # (n, n_axes) int
    values: np.ndarray  # (n,) float
    starts: np.ndarray | None = None  # (n, n_state)

    def __len__(self) -> int:
        return len(self.values)


def level_plan(plan: StudyPlan, level: int, points: LevelPoints, tasks: int = 1) -> StudyPlan:
    """The plan of one level: a one-axis grid of its points, whose cases bundle each point's model
    parameters, with the base axes' coordinates, and a config hash of the study's and the points;
    cut into chunks of the study's size, or smaller so that there are at least ``tasks`` of them (a
    level waits for the previous one: its chunks should keep every worker busy)."""
    grid, dim = plan.grid, plan.grid.dims.index(plan.refine.axis)
    coords = grid_coords(plan)
    names = tuple(f"{level}.{i}" for i in range(len(points)))
    columns = [tuple(float(v) for v in points.values) if d == dim else
               tuple(axis.values[int(j)] for j in points.index[:, d]) for d, axis in enumerate(grid.axes)]
    cases = {name: {} for name in names}
    for axis, column in zip(grid.axes, columns):
        for name, value in zip(names, column):
            if axis.cases is not None:
                cases[name].update(axis.cases[value])
            elif axis.initial_state is None:
                cases[name][axis.param] = value
    labels = {axis.name: (column, {**coords[axis.name][2], **({REFINED_ATTR: "bisected along this axis"}
                                                               if d == dim else {})})
              for d, (axis, column) in enumerate(zip(grid.axes, columns))}
    initial = {axis.initial_state: column for axis, column in zip(grid.axes, columns) if axis.initial_state}
    starts = None if points.starts is None else tuple(tuple(float(v) for v in s) for s in points.starts)
    axis = Axis(POINT_DIM, names, cases=cases, long_name=f"point of refinement level {level} along {plan.refine.axis}",
                labels=labels, initial_components=initial or None, start_states=starts)
    identity = {"study": plan.config_hash, "level": level, "index": points.index.tolist(),
                "values": [float(v) for v in points.values], "starts": None if starts is None else list(starts)}
    digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()
    chunk = auto_chunk_shape((len(points),), min(math.prod(grid.chunk_shape), -(-len(points) // tasks)), set())
    return replace(plan, study=f"{plan.study} refinement level {level}", grid=Grid((axis,), chunk),
                   config_hash=digest, series_points=(), table_points=(), poincare_points=(), basin_axes=(),
                   continuation=ContinuationConfig(), transient=TransientConfig())


def stored_level_plan(plan: StudyPlan, path: Path) -> StudyPlan:
    """The plan of the level stored at ``path``, from the points its template holds."""
    with xr.open_zarr(path) as ds:
        plan = replace(plan, refine=replace(plan.refine, axis=_refined_coordinate(ds)))
        grid, dim = plan.grid, plan.grid.dims.index(plan.refine.axis)
        index = np.full((ds.sizes[POINT_DIM], len(grid.axes)), -1, dtype=np.int64)
        for d, axis in enumerate(grid.axes):
            if d != dim:
                position = {v: j for j, v in enumerate(axis.values)}
                index[:, d] = [position[v] for v in ds[axis.name].values.tolist()]
        values = ds[plan.refine.axis].values.astype(float)
        starts = ds["start_state"].values if "start_state" in ds.coords else None
        level = int(path.name.rsplit("_", 1)[1])
    return level_plan(plan, level, LevelPoints(index, values, starts))


def _refined_coordinate(level: xr.Dataset) -> str:
    return next(name for name, c in level.coords.items() if REFINED_ATTR in c.attrs)


def _fill(variable: xr.DataArray, name: str):
    if variable.dtype.kind == "f":
        return np.nan
    return TSI_UNKNOWN if name == "tsi" else NOT_COMPUTED


def refined_union(store: Path, variables: list[str] | None = None, **open_kwargs) -> xr.Dataset:
    """The study's store with its refined points: one dataset over the base grid's dimensions, the
    refined axis the sorted union of every computed value, with the coordinate ``refine_level``
    (0 base grid, k level k, -1 not computed for that combination of the other axes). Without
    levels, the store's dataset as it is. ``variables``: only these of the gridded ones (and no
    others); ``open_kwargs``: for ``xarray.open_zarr``."""
    base = open_store(store, **open_kwargs)
    if variables is not None:
        base = base[variables]
    levels = stored_levels(store)
    if not levels:
        return base
    parts = [open_store(path, **open_kwargs) for path in levels]
    axis = _refined_coordinate(parts[0])
    grid_dims = [d for d in base.dims if d in parts[0].coords and parts[0][d].dims == (POINT_DIM,)]
    gridded = [name for name, v in base.data_vars.items() if axis in v.dims]
    fills = {name: _fill(base[name], name) for name in gridded} | {LEVEL_COORD: -1}
    refined = []
    for level, part in enumerate(parts, 1):
        part = part[gridded].drop_vars([c for c in part.coords if POINT_DIM in part[c].dims and c not in grid_dims])
        refined.append(part.assign({LEVEL_COORD: (POINT_DIM, np.full(part.sizes[POINT_DIM], level, np.int8))}))
    other = [d for d in grid_dims if d != axis]
    refined = xr.concat(refined, POINT_DIM)
    if other:
        refined = (refined.set_index({POINT_DIM: grid_dims}).unstack(POINT_DIM, fill_value=fills)
                   .reindex({d: base[d].values for d in other}, fill_value=fills))
    else:
        refined = refined.swap_dims({POINT_DIM: axis})
    ours = base[gridded].assign({LEVEL_COORD: xr.zeros_like(base["period"], dtype=np.int8)})
    refined = refined.assign_coords({d: base[d] for d in other}).transpose(*ours[LEVEL_COORD].dims, ...)
    union = xr.concat([ours, refined[list(ours.data_vars)]], dim=axis, coords="minimal", compat="override",
                      join="override").sortby(axis)
    union = union.set_coords(LEVEL_COORD)
    union[LEVEL_COORD].attrs = {"long_name": "where the point was computed: 0 base grid, k refinement level k, "
                                             "-1 not computed for this combination of the other axes",
                                "units": "1"}
    union[axis].attrs = base[axis].attrs
    union = union.assign({name: v for name, v in base.data_vars.items() if name not in gridded})
    union.attrs = {**base.attrs, "refined_axis": axis,
                   "refinement": f"{len(levels)} level(s) of adaptive refinement along {axis}, "
                                 f"{sum(p.sizes[POINT_DIM] for p in parts)} refined point(s)"}
    return union


def computed_points(ds: xr.Dataset) -> xr.DataArray:
    """Where over the grid's dimensions ``ds`` (a store's dataset, or its union with refined points)
    holds a point that was computed or is to be: everywhere in a store, ``refine_level >= 0`` in a union."""
    if LEVEL_COORD in ds.coords:
        return ds[LEVEL_COORD] >= 0
    return xr.ones_like(ds["status"], dtype=bool)


def union_plan(plan: StudyPlan, union: xr.Dataset) -> StudyPlan:
    """The plan as the figures see the union: the refined axis holding every computed value, the
    grid indices of the series, table and Poincare points moved to their places in it."""
    if LEVEL_COORD not in union.coords:
        return plan
    grid, axis = plan.grid, union.attrs["refined_axis"]
    dim = grid.dims.index(axis)
    values = tuple(float(v) for v in union[axis].values)
    position = {v: j for j, v in enumerate(values)}
    old = grid.axes[dim]

    def moved(points):
        return tuple(tuple(position[float(old.values[i])] if d == dim else i for d, i in enumerate(p)) for p in points)

    axes = tuple(replace(a, values=values) if d == dim else a for d, a in enumerate(grid.axes))
    return replace(plan, grid=replace(grid, axes=axes), series_points=moved(plan.series_points),
                   table_points=moved(plan.table_points), poincare_points=moved(plan.poincare_points))


def next_level(plan: StudyPlan, union: xr.Dataset, level: int, budget: int) -> LevelPoints:
    """The midpoints of the intervals the union's points call for (at most ``budget``)."""
    r, grid = plan.refine, plan.grid
    other = [d for d in grid.dims if d != r.axis]
    order = other + [r.axis]
    u = union[r.axis].values.astype(float)

    def per_point(name: str, reduce=()) -> np.ndarray:
        values = union[name]
        for d in reduce:
            if d in values.dims:
                values = values.max(d)
        values = values.transpose(*order, ...).values
        return values.reshape(-1, u.size, int(np.prod(values.shape[len(order):], dtype=int)))

    period = per_point("period")[..., 0]
    computed = period != NOT_COMPUTED
    classes = [per_point(name) for name in r.criteria]
    jumps = [(per_point(name, reduce=("cycle", "peak", "event")), tol) for name, tol in r.jumps.items()]
    narrowest = 2 * min_spacing(plan) * (1 - _SPACING_SLACK)
    picked = []  # (-width in units of the finest interval, rank within its combination, combination, left, right)
    for combo in range(period.shape[0]):
        at = np.flatnonzero(computed[combo])
        left, right = at[:-1], at[1:]
        differs = np.zeros(left.size, dtype=bool)
        for c in classes:
            differs |= (c[combo, left] != c[combo, right]).any(axis=-1)
        for values, tol in jumps:
            a, b = values[combo, left], values[combo, right]
            differs |= ((np.isnan(a) != np.isnan(b)) | (np.abs(a - b) > tol)).any(axis=-1)
        chosen = np.flatnonzero(differs & (u[right] - u[left] >= narrowest))
        picked += [(-round((u[right[k]] - u[left[k]]) / narrowest), rank, combo, left[k], right[k])
                   for rank, k in enumerate(chosen)]
    picked.sort()  # the widest first (left over by an earlier budget cut), then in turn from every combination
    if len(picked) > budget:
        log.warning("study %s: refinement level %d asks for %d points, %d left of study.refine.max_points = %d: "
                    "%d interval(s) stay unresolved", plan.study, level, len(picked), budget, r.max_points,
                    len(picked) - budget)
        picked = picked[:budget]
    picked = sorted(p[2:] for p in picked)
    shape = tuple(union.sizes[d] for d in other)
    index = np.full((len(picked), len(grid.dims)), -1, dtype=np.int64)
    if picked:
        combos = np.unravel_index([p[0] for p in picked], shape) if other else ()
        for d, column in zip(other, combos):
            index[:, grid.dims.index(d)] = column
    values = np.array([(u[left] + u[right]) / 2 for _, left, right in picked], dtype=float)
    starts = _continued_starts(plan, union, order, picked) if grid.continued and picked else None
    return LevelPoints(index, values, starts)


def _continued_starts(plan: StudyPlan, union: xr.Dataset, order: list[str], picked: list) -> np.ndarray:
    """Per picked interval (combination, left, right), the state its midpoint starts from in a continued sweep: its neighbour's
    in the sweep's direction, the other neighbour's where that one diverged, else the initial state."""
    grid = plan.grid
    last = union["poincare"].isel(cycle=-1).transpose(*order, "state").values
    last = last.reshape(-1, union.sizes[plan.refine.axis], last.shape[-1])
    period = union["period"].transpose(*order).values.reshape(last.shape[:2])
    directions = None
    if grid.direction == "both":
        shape = tuple(union.sizes[d] for d in order[:-1])
        position = order.index(grid.dims[0])
        directions = [union[grid.dims[0]].values[np.unravel_index(p[0], shape)[position]] for p in picked]
    starts = []
    for k, (combo, left, right) in enumerate(picked):
        up = (directions[k] if directions else grid.direction) == "up"
        for neighbour in ((left, right) if up else (right, left)):
            state = last[combo, neighbour]
            if period[combo, neighbour] != DIVERGED and np.isfinite(state).all():
                break
        else:
            state = np.asarray(plan.initial_state, dtype=float)
        starts.append(state)
    return np.array(starts, dtype=float)


def prepare_level(plan: StudyPlan, store: Path, level: int, refined_so_far: int, tasks=lambda: 1) -> StudyPlan | None:
    """The plan of level ``level``: the stored one, or a new level's (its template created, in at
    least ``tasks()`` chunks: the cluster's worker threads), or None when the refinement is finished
    (no interval to bisect, max_level or max_points reached)."""
    path = level_path(store, level)
    if (path / "zarr.json").is_file():
        opened = create_or_open(path, stored_level_plan(plan, path))
        list_level(store, path)  # a run that stopped between making the level and listing it
        return opened
    budget = plan.refine.max_points - refined_so_far
    if level > plan.refine.max_level or budget <= 0:
        return None
    needed = ["period", *plan.refine.criteria, *plan.refine.jumps] + (["poincare"] if plan.grid.continued else [])
    # read whole, without dask: a level's small chunks would make a graph of thousands of tasks
    with refined_union(store, sorted(set(needed)), chunks=None) as union:
        points = next_level(plan, union, level, budget)
    if not len(points):
        return None
    zarr.open_group(str(store), mode="r+", zarr_format=3, use_consolidated=False).require_group(REFINED)
    made = create_or_open(path, level_plan(plan, level, points, tasks()))
    list_level(store, path)
    return made


def list_level(store: Path, path: Path) -> None:
    """Add the level at ``path`` to the consolidated metadata in the store's root ``zarr.json``, so
    that plain ``xarray.open_zarr(store, group="refine/level_<k>")`` finds it.

    Only added, never rebuilt from what is on disk: a store whose per-array metadata was lost keeps
    the copy verify and repair restore it from. The level's bookkeeping is left out (its attrs change
    as it runs; xarray does not read it)."""
    root = Path(store) / "zarr.json"
    document = json.loads(root.read_text())
    listing = document["consolidated_metadata"]["metadata"]
    group = f"{REFINED}/{path.name}"
    if group in listing:
        return
    empty = {"kind": "inline", "must_understand": False, "metadata": {}}
    level = json.loads((path / "zarr.json").read_text())
    added = {REFINED: {**json.loads((Path(store) / REFINED / "zarr.json").read_text()), "consolidated_metadata": empty},
             group: {**level, "consolidated_metadata": empty}}
    added.update({f"{group}/{name}": entry for name, entry in level["consolidated_metadata"]["metadata"].items()
                  if name.split("/")[0] != BOOKKEEPING})
    listing.update(added)
    write_text(root, json.dumps(document, indent=2))
