"""Maps over two numeric axes of the grid: the period (or motion type) of every point and where
the vibration intensity exceeds a threshold."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.colors import BoundaryNorm, ListedColormap

from pipeline.config import PlotConfig
from pipeline.figures.panels import MotionColours, axis_label, categorical_map, grid_shape, panel_title, save
from pipeline.plan import StudyPlan
from pipeline.views import frequency_axis, grid_panels, nearest_computed


def period_map_figure(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> Path | None:
    axes_pair = map_axes(plan, plots)
    if axes_pair is None:
        return None
    xa, ya = axes_pair
    dims, panels = grid_panels(ds, plan, (xa.name, ya.name))
    colours = MotionColours(ds, plan.solver.max_period)
    fig, axes, mesh = categorical_panels(ds, plan, dims, panels, (xa, ya), colours.cmap, colours.norm,
                                         lambda index: colours.codes(dict(zip(dims, index)), (ya.name, xa.name)))
    bar = fig.colorbar(mesh, ax=axes, ticks=range(len(colours.labels)), shrink=0.9)
    bar.ax.set_yticklabels(colours.labels, fontsize=6)
    bar.set_label("motion type" if colours.classified else "period (forcing periods)", fontsize=8)
    fig.suptitle(f"{plan.study}: {'motion map' if colours.classified else 'period map'}", fontsize=10)
    return save(fig, out / "period_map.png", dpi=150, tight=False)


def intensity_map_figure(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> Path | None:
    """Where the vibration intensity exceeds ``study.plots.intensity_threshold`` x*: max over the
    kept periods of x_max > x* (seed 002 sec. 3.3), over the period map's two axes."""
    if plots.intensity_threshold is None:
        return None
    axes_pair = map_axes(plan, plots)
    if axes_pair is None:
        return None
    xa, ya = axes_pair
    threshold = plots.intensity_threshold
    dims, panels = grid_panels(ds, plan, (xa.name, ya.name))
    cmap = ListedColormap(["#d9e6f2", "tab:red"])
    norm = BoundaryNorm([-0.5, 0.5, 1.5], 2)
    rows, cols = grid_shape(len(panels), ds.sizes[dims[0]] if len(dims) > 1 else 1)
    fig, axes = plt.subplots(rows, cols, figsize=(4.8 * cols, 3.4 * rows), squeeze=False, layout="constrained")
    mesh = None
    for ax, index in zip(axes.flat, panels):
        peak = ds["x_max"].isel(dict(zip(dims, index))).max("cycle").transpose(ya.name, xa.name).values
        above = np.ma.masked_invalid(np.where(np.isfinite(peak), (peak > threshold).astype(float), np.nan))
        mesh = categorical_map(ax, ds[xa.name].values, ds[ya.name].values, above, cmap, norm)
        share = float(above.mean()) if above.count() else float("nan")
        ax.set_title(panel_title(ds, dims, index, plan) + f" ({share:.0%} above)", fontsize=8)
        ax.set_xlabel(axis_label(plan, xa), fontsize=8)
        ax.set_ylabel(axis_label(plan, ya), fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    bar = fig.colorbar(mesh, ax=axes, ticks=[0, 1], shrink=0.9)
    bar.ax.set_yticklabels([f"max x_max <= {threshold:g}", f"max x_max > {threshold:g}"], fontsize=7)
    fig.suptitle(f"{plan.study}: vibration intensity above x* = {threshold:g}", fontsize=10)
    return save(fig, out / "intensity_map.png", dpi=150, tight=False)


def categorical_panels(ds: xr.Dataset, plan: StudyPlan, dims: tuple, panels: list, axes_pair: tuple, cmap, norm,
                       codes_of):
    """A figure of categorical maps over ``axes_pair`` (x, y), one panel per combination of the
    other axes' ``panels``: ``codes_of(index)`` is a panel's codes over (y, x), negative ones left
    blank. Returns the figure, its axes and the last panel's mesh (for a colour bar)."""
    xa, ya = axes_pair
    rows, cols = grid_shape(len(panels), ds.sizes[dims[0]] if len(dims) > 1 else 1)
    fig, axes = plt.subplots(rows, cols, figsize=(4.8 * cols, 3.4 * rows), squeeze=False, layout="constrained")
    mesh = None
    for ax, index in zip(axes.flat, panels):
        codes = nearest_computed(ds, dict(zip(dims, index)), (ya.name, xa.name), codes_of(index))
        mesh = categorical_map(ax, ds[xa.name].values, ds[ya.name].values, np.ma.masked_less(codes, 0), cmap, norm)
        ax.set_title(panel_title(ds, dims, index, plan), fontsize=8)
        ax.set_xlabel(axis_label(plan, xa), fontsize=8)
        ax.set_ylabel(axis_label(plan, ya), fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    return fig, axes, mesh


def map_axes(plan: StudyPlan, plots: PlotConfig):
    """The two numeric axes of the period, motion and intensity maps (None: fewer than two)."""
    numeric = [a for a in plan.grid.axes if a.cases is None and len(a) > 1]
    if plots.period_map_axes:
        chosen = [a for name in plots.period_map_axes for a in numeric if a.name == name]
    else:
        faxis = frequency_axis(plan, plots)
        chosen = ([faxis] if faxis in numeric else []) + [a for a in numeric if a is not faxis]
    return (chosen[0], chosen[1]) if len(chosen) >= 2 else None

