"""Bifurcation diagrams from every Poincare section of a model with event sections (seed 001's
five): the stroboscopic section's samples of the observable, then each event section's impact
velocities (the gap's rate at each crossing), one panel each, per combination of the other axes;
drawn as the bifurcation diagrams are (pipeline.figures.bifurcation)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.config import PlotConfig
from pipeline.figures.bifurcation import bifurcation_panel
from pipeline.figures.panels import MotionColours, axis_label, frequency_edges, panel_title
from pipeline.figures.tiles import PanelTemplate, TiledImage
from pipeline.plan import StudyPlan
from pipeline.views import frequency_axis, grid_panels


def sections_figure(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> Path | None:
    sections = [s for s in plan.model.sections if s.rates in ds]
    faxis = frequency_axis(plan, plots)
    if not sections or faxis is None:
        return None
    obs = plan.model.state_names[plan.model.observable]
    columns = [(r"$\Sigma_n$: Poincare " + obs, ds["poincare"].sel(state=obs).rename(cycle="sample"))]
    columns += [(rf"$\Sigma_{s.symbol}$: impact velocity ({s.long_name})",
                 ds[s.rates].stack(sample=("cycle", "event")).drop_vars(["sample", "cycle", "event"], errors="ignore"))
                for s in sections]
    dims, panels = grid_panels(ds, plan, (faxis.name,))
    freq = ds[faxis.name].values.astype(float)
    edges_f = frequency_edges(freq, plots.max_frequency_bins)
    f_bin = np.clip(np.searchsorted(edges_f, freq, side="right") - 1, 0, edges_f.size - 2)
    colours = MotionColours(ds, plan.solver.max_period)
    # each title to the panel's width (about 14 characters an inch at 8 pt), the grid values under it
    titles = [textwrap.fill(label, width=46) for label, _ in columns]
    template = PanelTemplate((2.2,), 3.3, (edges_f[0], edges_f[-1]), axis_label(plan, faxis),
                             title_lines=max(t.count("\n") + 1 for t in titles) + bool(dims))
    image = TiledImage(len(panels) * len(columns), len(columns), [template.shape])
    shown = set()
    for row, index in enumerate(panels):
        selection = dict(zip(dims, index))
        for col, (label, (_, values)) in enumerate(zip(titles, columns)):
            (ax,) = template.fresh()
            shown |= bifurcation_panel(template, ax, values.isel(selection).transpose(faxis.name, "sample"), faxis.name,
                                       edges_f, f_bin, plots.x_bins, colours, selection)
            ax.set_title(label if not dims else f"{label}\n{panel_title(ds, dims, index, plan)}", fontsize=8)
            image.place(row * len(columns) + col, template.render())
    title = (f"{plan.study}: bifurcation diagrams from the {len(columns)} Poincare sections "
             f"(stroboscopic, and the {len(sections)} event sections at the contacts' onsets)")
    return image.save(out / "sections.png", title, colours.handles(shown))
