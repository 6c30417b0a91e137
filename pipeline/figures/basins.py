"""Basins of attraction: the attractor every initial state of the two basin axes reaches."""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.patches import Patch

from gearmodels.analysis.basins import DIVERGED_LABEL, NOT_COMPUTED_LABEL, NOT_PERIODIC_LABEL
from pipeline.config import PlotConfig
from pipeline.figures.panels import categorical_map, grid_shape, panel_title, save
from pipeline.plan import StudyPlan
from pipeline.tables import basins_table
from pipeline.views import grid_panels, panel_attractors


#: colours of the groups of a basin map that are not a periodic attractor
_BASIN_GROUP_COLOURS = {NOT_PERIODIC_LABEL: "lightgrey", DIVERGED_LABEL: "black", NOT_COMPUTED_LABEL: "white"}


def basins_outputs(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> list[Path]:
    """basins.png: the attractor every initial state of the two basin axes reaches, one panel per
    combination of the other axes; with it the table of those attractors
    (:func:`pipeline.tables.basins_table`), from the same identification."""
    if not plan.basin_axes:
        return []
    xa, ya = plan.basin_axes
    dims, panels = grid_panels(ds, plan, (xa, ya))
    found = []
    rows_hint = ds.sizes[dims[0]] if len(dims) > 1 else 1
    n_rows, n_cols = grid_shape(len(panels), rows_hint)
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(5.4 * n_cols, 4.2 * n_rows), squeeze=False,
                             layout="constrained")
    periodic_colours = [plt.get_cmap("tab10")(i) for i in (0, 1, 2, 3, 4, 5, 6, 8, 9)]
    for ax, index in zip(axes.flat, panels):
        labels, attractors = panel_attractors(ds, plan, plots, dict(zip(dims, index)))
        found.append((index, labels, attractors))
        next_colour = itertools.cycle(periodic_colours)
        colours = [_BASIN_GROUP_COLOURS.get(a.label) or next(next_colour) for a in attractors]
        cmap = ListedColormap(colours)
        norm = BoundaryNorm(np.arange(-0.5, len(colours)), cmap.N)
        categorical_map(ax, ds[xa].values, ds[ya].values, labels, cmap, norm)
        handles = [Patch(facecolor=c, edgecolor="0.5", label=f"{a.label} ({a.points / labels.size:.1%})")
                   for a, c in zip(attractors, colours)]
        ax.legend(handles=handles, fontsize=6, loc="upper right", framealpha=0.8)
        ax.set_title(panel_title(ds, dims, index, plan) if dims else plan.study, fontsize=8)
        ax.set_xlabel(f"{xa}: {ds[xa].attrs.get('long_name', xa)}", fontsize=8)
        ax.set_ylabel(f"{ya}: {ds[ya].attrs.get('long_name', ya)}", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    fig.suptitle(f"{plan.study}: basins of attraction ({ds.sizes['cycle']} kept periods per initial state)",
                 fontsize=10)
    return [save(fig, out / "basins.png", dpi=150, tight=False), *basins_table(ds, plan, dims, found, out)]
