"""The largest Lyapunov exponent against the bifurcation axis, under the bifurcation diagram."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from pipeline.config import PlotConfig
from pipeline.figures.bifurcation import bifurcation_panel
from pipeline.figures.panels import (TITLE_Y, MotionColours, axis_label, frequency_edges, grid_shape, panel_title,
                                     save, share_x)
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
    rows, cols = grid_shape(len(panels), ds.sizes[dims[0]] if len(dims) > 1 else 1)
    fig, axes = plt.subplots(2 * rows, cols, figsize=(max(4.6 * cols, 7.0), 5.4 * rows + 0.6), squeeze=False,
                             gridspec_kw={"height_ratios": [3, 2] * rows})
    colours = MotionColours(ds, plan.solver.max_period)
    shown = set()
    for i, index in enumerate(panels):
        top, bottom = axes[2 * (i // cols), i % cols], axes[2 * (i // cols) + 1, i % cols]
        selection = dict(zip(dims, index))
        shown |= bifurcation_panel(top, x.isel(selection).transpose(faxis.name, "sample"), faxis.name, edges_f,
                                   f_bin, plots.x_bins, colours, selection)
        top.set_title(panel_title(ds, dims, index, plan), fontsize=8, y=TITLE_Y)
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
        for ax in (top, bottom):
            ax.tick_params(labelsize=7)
    for j in range(len(panels), rows * cols):
        axes[2 * (j // cols), j % cols].set_visible(False)
        axes[2 * (j // cols) + 1, j % cols].set_visible(False)
    share_x(axes, edges_f)
    for ax in axes[-1]:
        ax.set_xlabel(axis_label(plan, faxis), fontsize=8)
    colours.legend(fig, shown)
    fig.suptitle(f"{plan.study}: largest Lyapunov exponent\n({plan.analysis.averaging_periods} averaging periods) "
                 "and bifurcation diagram", fontsize=10)
    fig.tight_layout(rect=(0, 0.1 / rows if shown else 0, 1, 1))
    return save(fig, out / "lyapunov.png", dpi=150, tight=False)

