"""Bifurcation diagrams, streamed so that their cost does not grow with the store: 2-D histograms
of the Poincare samples (or local maxima) over (frequency bin, value bin), accumulated one stored
chunk at a time along the frequency axis and drawn as one raster image per panel, coloured by the
motion type of each frequency bin when the store has one; with contact metrics in the store, each
panel has the DLC and DC1 panels under it (pipeline.figures.metrics)."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.colors import ListedColormap

from pipeline.config import PlotConfig
from pipeline.figures.metrics import MetricArrays, metric_panels
from pipeline.figures.panels import MotionColours, axis_label, frequency_edges, grid_shape, panel_title, uniform
from pipeline.figures.tiles import PanelTiles
from pipeline.plan import StudyPlan
from pipeline.views import frequency_axis, grid_panels

#: threads reading a panel's chunks ahead (fewer in each of several drawing processes: see
#: pipeline.figures.stage)
LOAD_THREADS = os.cpu_count() or 1
#: a panel's samples up to this size are read once for both passes over them (range, histogram)
HELD_PANEL_BYTES = 256 * 2**20
# a single sample must stay visible: the density scale starts at mid-grey
_DENSITY = ListedColormap(plt.get_cmap("Greys")(np.linspace(0.55, 1.0, 256)))


def bifurcation_figure(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> Path | None:
    faxis = frequency_axis(plan, plots)
    if faxis is None:
        return None
    obs = plan.model.state_names[plan.model.observable]
    if plots.bifurcation_variable == "local_maxima":
        x = ds["local_maxima"].stack(sample=("cycle", "peak"))
        label, what = f"local maxima of {obs}", "local maxima of x"
    else:
        x = ds["poincare"].sel(state=obs).rename(cycle="sample")
        label, what = f"Poincare {obs}", "stroboscopic samples"
    # several initial states per point share a panel: coexisting attractors side by side
    pooled = tuple(a.name for a in plan.grid.axes if a.initial_state is not None and a.name != faxis.name)
    if pooled:
        x = x.stack(pooled_sample=(*pooled, "sample")).drop_vars(["pooled_sample", *pooled, "sample"],
                                                                 errors="ignore").rename(pooled_sample="sample")
    dims, panels = grid_panels(ds, plan, (faxis.name, *pooled))
    freq = ds[faxis.name].values.astype(float)
    edges_f = frequency_edges(freq, plots.max_frequency_bins)
    _, cols = grid_shape(len(panels), ds.sizes[dims[0]] if len(dims) > 1 else 1)
    metrics = MetricArrays(ds)
    # per panel: the diagram, then (with metrics) its DLC and DC1 panels on the same frequency axis
    heights = (2.55, 0.95, 0.95) if metrics.contacts else (2.55,)
    tiles = PanelTiles(len(panels), cols, heights, width=max(4.2, 6.0 / cols),
                       xlim=(edges_f[0], edges_f[-1]), xlabel=axis_label(plan, faxis))
    f_bin = np.clip(np.searchsorted(edges_f, freq, side="right") - 1, 0, edges_f.size - 2)
    colours = MotionColours(ds, plan.solver.max_period)
    shown = set()
    for i, index in enumerate(panels):
        axes = tiles.fresh()
        selection = dict(zip(dims, index))
        shown |= bifurcation_panel(axes[0], x.isel(selection).transpose(faxis.name, "sample"), faxis.name,
                                   edges_f, f_bin, plots.x_bins, colours, selection, pooled)
        axes[0].set_title(panel_title(ds, dims, index, plan), fontsize=8)
        axes[0].set_ylabel(label, fontsize=8)
        if metrics.contacts:
            metric_panels(axes[1], axes[2], metrics, selection, faxis.name, freq, pooled, legend=i == 0)
        tiles.place(i)
    title = (f"{plan.study}: bifurcation diagrams ({what}, {ds.sizes['cycle']} periods per point"
             + (", coloured by motion type)" if colours.classified else ")")
             + (f"; under each, the {metrics.contacts[0]}'s dynamic load coefficient DLC and the disengagement "
                "duty cycle DC1" + (" of every contact" if len(metrics.contacts) > 1 else "")
                if metrics.contacts else ""))
    return tiles.save(out / "bifurcation.png", title, colours.handles(shown))


def bifurcation_panel(ax, panel: xr.DataArray, fdim: str, edges_f: np.ndarray, f_bin: np.ndarray, x_bins: int,
                      colours: MotionColours, selection: dict, pooled: tuple[str, ...] = ()) -> set[int]:
    """A 2-D histogram of one panel's samples (frequency x value), drawn as one image; with motion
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
        _image(ax, edges_f, edges_x, _density_rgba(hist))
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
        _image(ax, edges_f, edges_x, rgba)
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


def _image(ax, edges_f: np.ndarray, edges_x: np.ndarray, rgba: np.ndarray) -> None:
    """One raster per panel (frequency bins across, x bins up), whatever the number of samples or
    motion types in it."""
    upright = rgba.transpose(1, 0, 2)
    if uniform(edges_f):
        ax.imshow(upright, origin="lower", aspect="auto", interpolation="nearest",
                  extent=(edges_f[0], edges_f[-1], edges_x[0], edges_x[-1]))
    else:
        ax.pcolormesh(edges_f, edges_x, upright, rasterized=True, shading="flat")

