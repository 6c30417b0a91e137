"""What the figures and the tables show of a store, without drawing it: the bifurcation axis, the
panels (combinations of the other axes), the motion category of every point, the attractors
of a basin panel and the contact metrics' names. Kept apart from ``pipeline.figures`` so that the
tables need no matplotlib.
"""

from __future__ import annotations

import itertools

import numpy as np
import xarray as xr

from gearmodels.analysis.basins import identify_attractors
from gearmodels.analysis.classify import (CHAOTIC, DIVERGED, LONG_PERIODIC, NOT_COMPUTED, QUASI_PERIODIC,
                                          UNRESOLVED)
from gearmodels.analysis.metrics import TSI_CODES
from gearmodels.analysis.periodicity import DIVERGED as DIVERGED_PERIOD
from pipeline.config import PlotConfig
from pipeline.plan import StudyPlan
from pipeline.refine import LEVEL_COORD


#: the detected period's values that are not a period, as the tables, figures and pages print them
PERIOD_LABELS = {-2: "not computed", -1: "diverged", 0: "not periodic"}


def period_label(period: int, separator: str = "-") -> str:
    """``period-n``, or what a non-positive detected period means (:data:`PERIOD_LABELS`)."""
    return PERIOD_LABELS.get(int(period), f"period{separator}{int(period)}")


def frequency_axis(plan: StudyPlan, plots: PlotConfig):
    """The axis of the bifurcation diagrams: ``study.plots.bifurcation_axis``, else the one of the
    model's forcing frequency (None: no such axis)."""
    name = plots.bifurcation_axis
    for axis in plan.grid.axes:
        if (name and axis.name == name) or (not name and axis.param == plan.model.frequency):
            return axis
    return None


def nearest_computed(ds: xr.Dataset, selection: dict, order: tuple[str, ...], values: np.ndarray) -> np.ndarray:
    """``values`` of a panel over ``order`` with, in a refined store's union (pipeline/refine.py),
    every point not computed for its own combination of the other axes given the value of the
    nearest point along the refined axis that was: a map's cell then reaches halfway to its
    computed neighbours, as on a grid. Unchanged without refinement."""
    axis = ds.attrs.get("refined_axis")
    if LEVEL_COORD not in ds.coords or axis not in order:
        return values
    k = order.index(axis)
    u = ds[axis].values.astype(float)
    level = np.moveaxis(ds[LEVEL_COORD].isel(selection).transpose(*order).values, k, -1)
    filled = np.moveaxis(np.array(values), k, -1)
    for line in np.ndindex(filled.shape[:-1]):
        have = np.flatnonzero(level[line] >= 0)
        if 0 < have.size < u.size:
            filled[line] = filled[line][have[np.searchsorted((u[have[1:]] + u[have[:-1]]) / 2, u)]]
    return np.moveaxis(filled, -1, k)


def axis_weights(ds: xr.Dataset, selection: dict, axis: str) -> np.ndarray:
    """Per value of ``axis`` at ``selection`` (the other axes' indices), the share of the axis its
    point stands for: equal on a grid; in a refined store's union (pipeline/refine.py) the span
    halfway to its computed neighbours (the end points' mirrored), 0 where no point was computed,
    so that a share of points is a share of the axis however densely a region was refined."""
    u = ds[axis].values.astype(float)
    if LEVEL_COORD not in ds.coords:
        return np.full(u.size, 1.0 / u.size)
    level = ds[LEVEL_COORD].isel(selection).transpose(axis, ...).values.reshape(u.size, -1)
    have = np.flatnonzero((level >= 0).any(axis=1))
    weights = np.zeros(u.size)
    if have.size == 1:
        weights[have] = 1.0
    elif have.size:
        at = u[have]
        edges = np.concatenate([[1.5 * at[0] - 0.5 * at[1]], (at[1:] + at[:-1]) / 2, [1.5 * at[-1] - 0.5 * at[-2]]])
        weights[have] = np.diff(edges) / (edges[-1] - edges[0])
    return weights


def grid_panels(ds: xr.Dataset, plan: StudyPlan, exclude: tuple[str, ...]):
    """The grid dimensions other than ``exclude`` and every combination of their indices."""
    dims = tuple(d for d in plan.grid.dims if d not in exclude)
    return dims, list(itertools.product(*(range(ds.sizes[d]) for d in dims)))


class MotionCategories:
    """The categories of the bifurcation diagram, the period / motion map, the Lyapunov figure and
    the motion summary: diverged, unresolved (or, without a classification, not periodic),
    period-1 ... period-max_period, and with ``motion`` in the store periodic beyond max_period,
    quasi-periodic and chaotic. :meth:`codes` maps a store selection to indices into ``labels``
    (-1: not computed)."""

    def __init__(self, ds: xr.Dataset, max_period: int):
        self.ds = ds
        self._loaded = {}
        self.max_period = max_period
        self.classified = "motion" in ds
        self.labels = ["diverged", "unresolved" if self.classified else "not periodic"]
        self.labels += [f"period-{n}" for n in range(1, max_period + 1)]
        if self.classified:
            self.labels += [f"periodic > {max_period}", "quasi-periodic", "chaotic"]

    def codes(self, selection: dict, order: tuple[str, ...] | None = None) -> np.ndarray:
        def pick(name):
            if name not in self._loaded:  # one value per point: read once for every panel's selection
                self._loaded[name] = self.ds[name].load()
            values = self._loaded[name].isel(selection)
            return (values.transpose(*order) if order else values).values

        period = pick("period")
        codes = np.where(period >= 1, 1 + period, np.where(period == DIVERGED_PERIOD, 0, 1))
        codes = np.where(period == NOT_COMPUTED, -1, codes)
        if self.classified:
            motion = pick("motion")
            beyond = 2 + self.max_period
            for kind, code in ((LONG_PERIODIC, beyond), (QUASI_PERIODIC, beyond + 1), (CHAOTIC, beyond + 2),
                               (UNRESOLVED, 1), (DIVERGED, 0), (NOT_COMPUTED, -1)):
                codes = np.where(motion == kind, code, codes)
        return codes.astype(np.int64)


def panel_attractors(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, selection: dict):
    """The attractors reached from the initial states of the two basin axes at ``selection`` (the
    other axes' indices): every point's attractor index, shaped (basin y axis, basin x axis), and
    the attractors (:func:`gearmodels.analysis.basins.identify_attractors`)."""
    xa, ya = plan.basin_axes
    n_state = len(plan.model.state_names)
    sub = ds[["poincare", "period", "x_max", "x_min"]].isel(selection).transpose(ya, xa, ...)
    shape = (ds.sizes[ya], ds.sizes[xa])
    n_points = shape[0] * shape[1]
    labels, attractors = identify_attractors(
        sub["poincare"].transpose(ya, xa, "cycle", "state").values.reshape(n_points, -1, n_state),
        sub["period"].values.reshape(n_points), sub["x_max"].values.reshape(n_points, -1),
        sub["x_min"].values.reshape(n_points, -1), plots.basin_tolerance)
    return labels.reshape(shape), attractors


#: the tooth-surface-impact classes' names, by code (``tsi`` in the store)
TSI_LABELS = {code: name.replace("_", " ").replace(" side", "-side") for code, name in TSI_CODES.items()}


def metric_contacts(ds: xr.Dataset) -> list[str]:
    """The contacts whose metrics the store holds (``study.metrics``), the gear mesh first (models
    declare it first); empty without metrics."""
    return [str(c) for c in ds["contact"].values] if "tsi" in ds else []
