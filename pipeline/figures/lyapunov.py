"""The largest Lyapunov exponent against the bifurcation axis, under the bifurcation diagram."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.config import PlotConfig
from pipeline.figures.bifurcation import bifurcation_panel
from pipeline.figures.panels import MotionColours, axis_label, frequency_edges, grid_shape, panel_title
from pipeline.figures.tiles import PanelTiles
from pipeline.plan import StudyPlan
from pipeline.views import frequency_axis, grid_panels


def lyapunov_figure(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> Path | None:
    """The largest Lyapunov exponent against the bifurcation axis, under the bifurcation diagram
    of the same panel (coloured by motion type when the store has it)."""
    faxis = frequency_axis(plan, plots)
    if "lyapunov" not in ds or faxis is None:
        return None
    obs = plan.model.state_names[plan.model.observable]
    x = ds["poincare"].sel(state=obs).rename(cycle="sample")
    dims, panels = grid_panels(ds, plan, (faxis.name,))
    freq = ds[faxis.name].values.astype(float)
    order = np.argsort(freq)
    edges_f = frequency_edges(freq, plots.max_frequency_bins)
    f_bin = np.clip(np.searchsorted(edges_f, freq, side="right") - 1, 0, edges_f.size - 2)
    _, cols = grid_shape(len(panels), ds.sizes[dims[0]] if len(dims) > 1 else 1)
    tiles = PanelTiles(len(panels), cols, (2.6, 1.75), width=max(4.6, 7.0 / cols),
                       xlim=(edges_f[0], edges_f[-1]), xlabel=axis_label(plan, faxis))
    colours = MotionColours(ds, plan.solver.max_period)
    shown = set()
    for i, index in enumerate(panels):
        top, bottom = tiles.fresh()
        selection = dict(zip(dims, index))
        shown |= bifurcation_panel(top, x.isel(selection).transpose(faxis.name, "sample"), faxis.name, edges_f,
                                   f_bin, plots.x_bins, colours, selection)
        top.set_title(panel_title(ds, dims, index, plan), fontsize=8)
        top.set_ylabel(f"Poincare {obs}", fontsize=8)
        largest = ds["lyapunov"].isel(selection).isel(exponent=0).values
        bottom.axhline(0.0, color="black", lw=0.5)
        bottom.plot(freq[order], largest[order], lw=0.5, color="0.6")
        codes = colours.codes(selection)
        drawn = codes >= 0
        bottom.scatter(freq[drawn], largest[drawn], c=codes[drawn], cmap=colours.cmap, norm=colours.norm, s=3,
                       linewidths=0)
        shown |= set(np.unique(codes[drawn]).tolist()) if colours.classified else set()
        bottom.set_ylabel(r"$\lambda_1$ (per unit $\tau$)", fontsize=8)
        tiles.place(i)
    return tiles.save(out / "lyapunov.png", f"{plan.study}: largest Lyapunov exponent "
                      f"({plan.analysis.averaging_periods} averaging periods) and bifurcation diagram",
                      colours.handles(shown))
