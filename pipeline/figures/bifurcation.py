"""Bifurcation diagrams, streamed so that their cost does not grow with the store: 2-D histograms
of the Poincare samples (or local maxima) over (frequency bin, value bin), accumulated one stored
chunk at a time along the frequency axis and drawn as one raster image per panel, coloured by the
motion type of each frequency bin when the store has one; with contact metrics in the store, each
panel has the DLC and DC1 panels under it (pipeline.figures.metrics)."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Iterable

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.colors import ListedColormap

from pipeline.config import PlotConfig
from pipeline.figures.metrics import MetricArrays, metric_panels
from pipeline.figures.panels import MotionColours, axis_label, frequency_edges, grid_shape, panel_title
from pipeline.figures.tiles import PanelTemplate, TiledImage
from pipeline.plan import StudyPlan
from pipeline.refine import LEVEL_COORD
from pipeline.views import frequency_axis, grid_panels

#: threads reading a panel's chunks ahead (fewer in each of several drawing processes: see
#: pipeline.figures.stage)
LOAD_THREADS = os.cpu_count() or 1
#: a panel's samples up to this size are read once for both passes over them (range, histogram);
#: a larger one is read twice, a chunk at a time, so that the memory a panel takes does not grow
#: with the frequency axis
HELD_PANEL_BYTES = 8 * 2**20
# a single sample must stay visible: the density scale starts at mid-grey
_DENSITY = ListedColormap(plt.get_cmap("Greys")(np.linspace(0.55, 1.0, 256)))


class BifurcationFigures:
    """bifurcation.png and, where the store has Lyapunov exponents, lyapunov.png (the largest
    exponent under each diagram), drawn panel by panel: each panel's diagram is read and drawn once
    for both. ``draw`` takes any of the panels, so several processes can draw their own into the
    figures' files (``files``: the pixel files in ``out``, made by ``create``) before one ``save``."""

    def __init__(self, ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path, files: bool = False,
                 create: bool = True):
        self.ds, self.plan, self.plots, self.out = ds, plan, plots, out
        self.faxis = faxis = frequency_axis(plan, plots)
        if faxis is None:
            self.panels, self.images = [], {}
            return
        obs = plan.model.state_names[plan.model.observable]
        if plots.bifurcation_variable == "local_maxima":
            x = ds["local_maxima"].stack(sample=("cycle", "peak"))
            self.label, self.what = f"local maxima of {obs}", "local maxima of x"
        else:
            x = ds["poincare"].sel(state=obs).rename(cycle="sample")
            self.label, self.what = f"Poincare {obs}", "stroboscopic samples"
        # several initial states per point share a panel: coexisting attractors side by side
        self.pooled = pooled = tuple(a.name for a in plan.grid.axes
                                     if a.initial_state is not None and a.name != faxis.name)
        if pooled:
            x = x.stack(pooled_sample=(*pooled, "sample")).drop_vars(["pooled_sample", *pooled, "sample"],
                                                                     errors="ignore").rename(pooled_sample="sample")
        self.x = x
        self.dims, self.panels = grid_panels(ds, plan, (faxis.name, *pooled))
        self.freq = ds[faxis.name].values.astype(float)
        self.edges_f = frequency_edges(self.freq, plots.max_frequency_bins)
        self.f_bin = np.clip(np.searchsorted(self.edges_f, self.freq, side="right") - 1, 0, self.edges_f.size - 2)
        self.colours = MotionColours(ds, plan.solver.max_period)
        self.metrics = MetricArrays(ds)
        _, cols = grid_shape(len(self.panels), ds.sizes[self.dims[0]] if len(self.dims) > 1 else 1)
        width, xlim, xlabel = max(4.2, 6.0 / cols), (self.edges_f[0], self.edges_f[-1]), axis_label(plan, faxis)
        # per panel: the diagram, under it the DLC and DC1 panels (with metrics), or the exponent
        self.diagram = PanelTemplate((2.55,), width, xlim, None if self.metrics.contacts else xlabel)
        self.parts = {}
        if self.metrics.contacts:
            self.parts["bifurcation.png"] = PanelTemplate((0.95, 0.95), width, xlim, xlabel, title_lines=0)
        if "lyapunov" in ds:
            self.parts["lyapunov.png"] = PanelTemplate((1.75,), width, xlim, xlabel, title_lines=0)
        self.images = {name: TiledImage(len(self.panels), cols,
                                        [self.diagram.shape] + ([self.parts[name].shape] if name in self.parts else []),
                                        out / f".{name}.tiles" if files else None, create)
                       for name in ("bifurcation.png", *(["lyapunov.png"] if "lyapunov" in ds else []))}

    def draw(self, panels: Iterable[int]) -> set[int]:
        """Draw the panels numbered ``panels`` into the figures; the motion types' codes drawn."""
        shown = set()
        fill = {"bifurcation.png": self._metric_panels, "lyapunov.png": self._exponent_panel}
        for i in panels:
            index = self.panels[i]
            selection = dict(zip(self.dims, index))
            (ax,) = self.diagram.fresh()
            shown |= bifurcation_panel(self.diagram, ax, self.x.isel(selection).transpose(self.faxis.name, "sample"),
                                       self.faxis.name, self.edges_f, self.f_bin, self.plots.x_bins, self.colours,
                                       selection, self.pooled)
            ax.set_title(panel_title(self.ds, self.dims, index, self.plan), fontsize=8)
            ax.set_ylabel(self.label, fontsize=8)
            self._mark_refined(ax, selection)
            diagram = self.diagram.render()
            for name, image in self.images.items():
                if name in self.parts:
                    shown |= fill[name](self.parts[name].fresh(), selection, legend=i == 0)
                    image.place(i, diagram, self.parts[name].render())
                else:
                    image.place(i, diagram)
        return shown

    def _mark_refined(self, ax, selection: dict) -> None:
        """Ticks along the bottom of a panel at the points adaptive refinement added (pipeline/refine.py)."""
        if LEVEL_COORD not in self.ds.coords:
            return
        level = self.ds[LEVEL_COORD].isel(selection).transpose(self.faxis.name, ...).values
        refined = (level.reshape(self.freq.size, -1) > 0).any(axis=1)
        ax.plot(self.freq[refined], np.zeros(int(refined.sum())), "|", color="tab:red", ms=4, mew=0.6,
                transform=ax.get_xaxis_transform(), clip_on=False)

    def _metric_panels(self, axes: list, selection: dict, legend: bool) -> set[int]:
        metric_panels(*axes, self.metrics, selection, self.faxis.name, self.freq, self.pooled, legend=legend)
        return set()

    def _exponent_panel(self, axes: list, selection: dict, legend: bool) -> set[int]:
        """The largest Lyapunov exponent against the frequency at ``selection``, coloured by motion
        type (one line per point of the pooled axes); the codes drawn."""
        (ax,) = axes
        order = np.argsort(self.freq)
        dims = (self.faxis.name, *self.pooled)
        largest = self.ds["lyapunov"].isel(selection).isel(exponent=0).transpose(*dims).values
        largest = largest.reshape(self.freq.size, -1)
        codes = self.colours.codes(selection, order=dims).reshape(self.freq.size, -1)
        ax.axhline(0.0, color="black", lw=0.5)
        ax.plot(self.freq[order], largest[order], lw=0.5, color="0.6")
        drawn = codes >= 0
        freq = np.broadcast_to(self.freq[:, None], codes.shape)
        ax.scatter(freq[drawn], largest[drawn], c=codes[drawn], cmap=self.colours.cmap, norm=self.colours.norm, s=3,
                   linewidths=0)
        ax.set_ylabel(r"$\lambda_1$ (per unit $\tau$)", fontsize=8)
        return set(np.unique(codes[drawn]).tolist()) if self.colours.classified else set()

    def save(self, shown: set[int], names: Iterable[str] | None = None) -> list[Path]:
        """Write the figures ``names`` (default: all) with the legend of the codes ``shown``."""
        titles = {
            "bifurcation.png": (
                f"{self.plan.study}: bifurcation diagrams ({self.what}, {self.ds.sizes['cycle']} periods per point"
                + (", coloured by motion type)" if self.colours.classified else ")")
                + ("; red ticks: points added by adaptive refinement" if LEVEL_COORD in self.ds.coords else "")
                + (f"; under each, the {self.metrics.contacts[0]}'s dynamic load coefficient DLC and the "
                   "disengagement duty cycle DC1" + (" of every contact" if len(self.metrics.contacts) > 1 else "")
                   if self.metrics.contacts else "")),
            "lyapunov.png": (f"{self.plan.study}: largest Lyapunov exponent "
                             f"({self.plan.analysis.averaging_periods} averaging periods) and bifurcation diagram"),
        }
        handles = self.colours.handles(shown)
        return [self.images[name].save(self.out / name, titles[name], handles)
                for name in (self.images if names is None else names)]


def bifurcation_figures(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> list[Path]:
    """bifurcation.png and lyapunov.png (where the store has exponents), drawn here."""
    figures = BifurcationFigures(ds, plan, plots, out)
    return figures.save(figures.draw(range(len(figures.panels)))) if figures.panels else []


def bifurcation_panel(template: PanelTemplate, ax, panel: xr.DataArray, fdim: str, edges_f: np.ndarray, f_bin: np.ndarray, x_bins: int,
                      colours: MotionColours, selection: dict, pooled: tuple[str, ...] = ()) -> set[int]:
    """A 2-D histogram of one panel's samples (frequency x value), drawn as one image on ``ax`` of
    ``template``; with motion
    types in the store each frequency bin takes the colour of its points' (majority) motion type,
    the points of the ``pooled`` axes included. Returns the colour codes drawn."""
    # read once when small enough to hold (a panel of 1,000 samples at 161 frequencies is 1.3 MB)
    held = list(_chunk_blocks(panel, fdim)) if panel.nbytes <= HELD_PANEL_BYTES else None

    def blocks():
        return held if held is not None else _chunk_blocks(panel, fdim)

    lo, hi = np.inf, -np.inf
    for _, _, block in blocks():
        if np.isfinite(block).any():
            lo, hi = min(lo, np.nanmin(block)), max(hi, np.nanmax(block))
    if not np.isfinite(lo):
        ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", fontsize=8)
        return set()
    pad = 0.02 * (hi - lo) or 0.5
    edges_x = np.linspace(lo - pad, hi + pad, x_bins + 1)
    hist = np.zeros((edges_f.size - 1) * x_bins)
    for start, stop, block in blocks():
        keep = np.isfinite(block)
        x_bin = np.clip(((block[keep] - edges_x[0]) * (x_bins / (edges_x[-1] - edges_x[0]))).astype(np.int64),
                        0, x_bins - 1)
        rows = np.broadcast_to(f_bin[start:stop, None], block.shape)[keep]
        hist += np.bincount(rows * x_bins + x_bin, minlength=hist.size)
    hist = hist.reshape(edges_f.size - 1, x_bins)
    if not colours.classified:
        template.paste(ax, edges_f, edges_x, _density_rgba(hist))
        return set()
    codes = colours.codes(selection, order=(fdim, *pooled))
    codes = codes.reshape(codes.shape[0], -1)
    bins = np.broadcast_to(f_bin[:, None], codes.shape)
    valid = codes >= 0
    n = len(colours.labels)
    votes = np.bincount(bins[valid] * n + codes[valid], minlength=(edges_f.size - 1) * n).reshape(-1, n)
    column = votes.argmax(axis=1)
    rgba = np.zeros((*hist.shape, 4), dtype=np.uint8)
    drawn = set()
    # each motion type its own density scale over its own frequency bins
    for code in np.unique(column[votes.sum(axis=1) > 0]):
        bins_of_code = column == code
        if hist[bins_of_code].any():
            rgba[bins_of_code] = _density_rgba(hist[bins_of_code], colours.ramp(code))
            drawn.add(int(code))
    if drawn:
        template.paste(ax, edges_f, edges_x, rgba)
    return drawn


def _chunk_blocks(panel: xr.DataArray, dim: str):
    """(start, stop, values) of ``panel`` along ``dim``, one stored chunk at a time: every chunk
    is decompressed once per pass, and at most one per core is held while the next ones load."""
    size = panel.encoding.get("preferred_chunks", {}).get(dim, panel.sizes[dim])
    bounds = list(range(0, panel.sizes[dim], size)) + [panel.sizes[dim]]
    spans = list(zip(bounds[:-1], bounds[1:]))
    workers = LOAD_THREADS
    with ThreadPoolExecutor(workers) as pool:
        loads = [pool.submit(lambda a, b: panel.isel({dim: slice(a, b)}).values, a, b) for a, b in spans[:workers]]
        for i, (start, stop) in enumerate(spans):
            block = loads[i].result()
            loads[i] = None
            if i + workers < len(spans):
                loads.append(pool.submit(lambda a, b: panel.isel({dim: slice(a, b)}).values, *spans[i + workers]))
            yield int(start), int(stop), block


def _density_rgba(hist: np.ndarray, cmap=_DENSITY) -> np.ndarray:
    """Counts per (frequency, x) bin as colours on a log scale from 1 to the largest count (LogNorm's,
    without its masked arrays), empty bins transparent."""
    rgba = cmap(np.log10(np.maximum(hist, 1)) / np.log10(max(hist.max(), 2)), bytes=True)
    rgba[hist == 0] = 0
    return rgba
