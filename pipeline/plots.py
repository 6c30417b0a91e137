"""Post-processing: figures drawn from the store, streamed so their cost does not grow with it.

Bifurcation diagrams are 2-D histograms of the Poincare samples (frequency bin x displacement bin),
accumulated block by block over the frequency axis and drawn as one raster image per panel; period
maps read one panel of the (small, integer) ``period`` variable at a time. The figures and tables are
independent files: a study with many samples has them drawn by one process per core.
"""

from __future__ import annotations

import csv
import io
import itertools
import textwrap
import os
import multiprocessing
from collections import deque
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib.colors import BoundaryNorm, LinearSegmentedColormap, ListedColormap  # noqa: E402
from matplotlib.layout_engine import PlaceHolderLayoutEngine  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from gearmodels.analysis.classify import (CHAOTIC, DIVERGED, LONG_PERIODIC, MOTION_CODES, NOT_COMPUTED, PERIODIC,  # noqa: E402
                                 QUASI_PERIODIC, UNRESOLVED)
from gearmodels.analysis.basins import DIVERGED_LABEL, NOT_COMPUTED_LABEL, NOT_PERIODIC_LABEL, identify_attractors  # noqa: E402
from gearmodels.analysis.periodicity import DIVERGED as DIVERGED_PERIOD  # noqa: E402

from pipeline.outputs import record_figures, replacing, write_text  # noqa: E402
from pipeline.config import PlotConfig  # noqa: E402
from pipeline.plan import StudyPlan  # noqa: E402
from pipeline.store import done_mask  # noqa: E402

#: threads reading a panel's chunks ahead (fewer in each of several drawing processes)
_LOAD_THREADS = os.cpu_count() or 1
# a single sample must stay visible: the density scale starts at mid-grey
_DENSITY = ListedColormap(plt.get_cmap("Greys")(np.linspace(0.55, 1.0, 256)))


def _label(plan: StudyPlan, axis) -> str:
    if axis.param and axis.param in plan.model.params:
        decl = plan.model.params[axis.param]
        unit = "" if decl.units in ("1", "") else f" [{decl.units}]"
        return f"{decl.symbol or axis.param}  ({decl.long_name}){unit}"
    return axis.name


def _format(name: str, value) -> str:
    return f"{name} = {value:.6g}" if isinstance(value, (float, np.floating)) else f"{name} = {value}"


def _panel_title(ds: xr.Dataset, dims: tuple[str, ...], index: tuple[int, ...], plan: StudyPlan) -> str:
    parts = []
    for dim, i in zip(dims, index):
        axis = next(a for a in plan.grid.axes if a.name == dim)
        value = ds[dim].values[i]
        if axis.param and axis.param in plan.model.params:
            parts.append(f"{plan.model.params[axis.param].symbol or axis.param} = {value:g}")
        else:
            parts.append(f"{dim} = {value}")
    return ", ".join(parts)


def _frequency_axis(plan: StudyPlan, plots: PlotConfig):
    name = plots.bifurcation_axis
    for axis in plan.grid.axes:
        if (name and axis.name == name) or (not name and axis.param == plan.model.frequency):
            return axis
    return None


def _panels(ds: xr.Dataset, plan: StudyPlan, exclude: tuple[str, ...]):
    dims = tuple(d for d in plan.grid.dims if d not in exclude)
    return dims, list(itertools.product(*(range(ds.sizes[d]) for d in dims)))


def _layout(n: int, rows_hint: int):
    if rows_hint == 1 and n <= 4:  # one varying axis: side by side, for comparing the panels
        return 1, n
    rows = rows_hint if 1 < rows_hint <= n and n % rows_hint == 0 else int(np.ceil(np.sqrt(n)))
    cols = int(np.ceil(n / rows))
    return rows, cols


def bifurcation_figure(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> Path | None:
    faxis = _frequency_axis(plan, plots)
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
    dims, panels = _panels(ds, plan, (faxis.name, *pooled))
    freq = ds[faxis.name].values.astype(float)
    edges_f = _frequency_edges(freq, plots.max_frequency_bins)
    rows, cols = _layout(len(panels), ds.sizes[dims[0]] if len(dims) > 1 else 1)
    fig, axes = plt.subplots(rows, cols, figsize=(max(4.2 * cols, 6.0), 3.2 * rows + 0.4), squeeze=False)
    f_bin = np.clip(np.searchsorted(edges_f, freq, side="right") - 1, 0, edges_f.size - 2)
    colours = MotionColours(ds, plan.solver.max_period)
    shown = set()
    for ax, index in zip(axes.flat, panels):
        shown |= _bifurcation_panel(ax, x.isel(dict(zip(dims, index))).transpose(faxis.name, "sample"), faxis.name,
                                    edges_f, f_bin, plots.x_bins, colours, dict(zip(dims, index)), pooled)
        ax.set_title(_panel_title(ds, dims, index, plan), fontsize=8, y=_TITLE_Y)
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    _share_x(axes, edges_f)
    for ax in axes[-1]:
        ax.set_xlabel(_label(plan, faxis), fontsize=8)
    colours.legend(fig, shown)
    title = (f"{plan.study}: bifurcation diagrams ({what}, {ds.sizes['cycle']} periods per point"
             + (", coloured by motion type)" if colours.classified else ")"))
    # about 11 characters per inch at this size: a one-panel figure breaks the title
    fig.suptitle(textwrap.fill(title, width=int(11 * fig.get_figwidth())), fontsize=10)
    fig.tight_layout(rect=(0, 0.12 / rows if shown else 0, 1, 1))
    return _save(fig, out / "bifurcation.png", dpi=150, tight=False)


def _bifurcation_panel(ax, panel: xr.DataArray, fdim: str, edges_f: np.ndarray, f_bin: np.ndarray, x_bins: int,
                       colours: "MotionColours", selection: dict, pooled: tuple[str, ...] = ()) -> set[int]:
    """A 2-D histogram of one panel's samples (frequency x value), drawn as one image; with motion
    types in the store each frequency bin takes the colour of its points' (majority) motion type,
    the points of the ``pooled`` axes included. Returns the colour codes drawn."""
    lo, hi = np.inf, -np.inf
    for _, _, block in _chunk_blocks(panel, fdim):
        if np.isfinite(block).any():
            lo, hi = min(lo, np.nanmin(block)), max(hi, np.nanmax(block))
    if not np.isfinite(lo):
        ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", fontsize=8)
        return set()
    pad = 0.02 * (hi - lo) or 0.5
    edges_x = np.linspace(lo - pad, hi + pad, x_bins + 1)
    hist = np.zeros((edges_f.size - 1) * x_bins)
    for start, stop, block in _chunk_blocks(panel, fdim):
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


def _save(fig, path: Path, dpi: int, tight: bool) -> Path:
    if tight:  # constrained-layout figures (with a shared colour bar) arrange themselves
        fig.tight_layout()
    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):
        # what tight_layout leaves behind; savefig would draw the whole figure once more for it
        fig.set_layout_engine(None)
    with replacing(path) as temporary:
        fig.savefig(temporary, dpi=dpi, format=path.suffix[1:])
    plt.close(fig)
    return path


def _chunk_blocks(panel: xr.DataArray, dim: str):
    """(start, stop, values) of ``panel`` along ``dim``, one stored chunk at a time: every chunk
    is decompressed once per pass, and at most one per core is held while the next ones load."""
    size = panel.encoding.get("preferred_chunks", {}).get(dim, panel.sizes[dim])
    bounds = list(range(0, panel.sizes[dim], size)) + [panel.sizes[dim]]
    spans = list(zip(bounds[:-1], bounds[1:]))
    workers = _LOAD_THREADS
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
    if _uniform(edges_f):
        ax.imshow(upright, origin="lower", aspect="auto", interpolation="nearest",
                  extent=(edges_f[0], edges_f[-1], edges_x[0], edges_x[-1]))
    else:
        ax.pcolormesh(edges_f, edges_x, upright, rasterized=True, shading="flat")


#: where a panel's title sits: just above the axes, as matplotlib places it when nothing is on top,
#: given rather than found (finding it measures the panel's tick labels at every layout and draw)
_TITLE_Y = 1.0


def _share_x(axes: np.ndarray, edges_f: np.ndarray) -> None:
    """What ``sharex=True`` gives a grid of panels (one frequency range, tick labels on the bottom
    row only) without linking the axes, whose every limit change then visits all the others: with
    90 panels that linking was most of the drawing time."""
    for ax in axes.flat:
        ax.set_xlim(edges_f[0], edges_f[-1])
    for ax in axes[:-1].flat:
        ax.tick_params(labelbottom=False)


def _frequency_edges(freq: np.ndarray, max_bins: int | None = None) -> np.ndarray:
    """One bin per swept value when they are few enough (or ``max_bins`` is None), else
    ``max_bins`` uniform bins."""
    if freq.size == 1:
        return np.array([freq[0] - 0.5, freq[0] + 0.5])
    order = np.sort(freq)
    if max_bins is None or freq.size <= max_bins:
        mid = 0.5 * (order[1:] + order[:-1])
        return np.concatenate([[2 * order[0] - mid[0]], mid, [2 * order[-1] - mid[-1]]])
    return np.linspace(order[0], order[-1], max_bins + 1)


def period_map_figure(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> Path | None:
    axes_pair = _map_axes(plan, plots)
    if axes_pair is None:
        return None
    xa, ya = axes_pair
    dims, panels = _panels(ds, plan, (xa.name, ya.name))
    colours = MotionColours(ds, plan.solver.max_period)
    rows, cols = _layout(len(panels), ds.sizes[dims[0]] if len(dims) > 1 else 1)
    fig, axes = plt.subplots(rows, cols, figsize=(4.8 * cols, 3.4 * rows), squeeze=False, layout="constrained")
    mesh = None
    for ax, index in zip(axes.flat, panels):
        codes = colours.codes(dict(zip(dims, index)), (ya.name, xa.name))
        mesh = _categorical_map(ax, ds[xa.name].values, ds[ya.name].values, np.ma.masked_less(codes, 0),
                                colours.cmap, colours.norm)
        ax.set_title(_panel_title(ds, dims, index, plan), fontsize=8)
        ax.set_xlabel(_label(plan, xa), fontsize=8)
        ax.set_ylabel(_label(plan, ya), fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    bar = fig.colorbar(mesh, ax=axes, ticks=range(len(colours.labels)), shrink=0.9)
    bar.ax.set_yticklabels(colours.labels, fontsize=6)
    bar.set_label("motion type" if colours.classified else "period (forcing periods)", fontsize=8)
    fig.suptitle(f"{plan.study}: {'motion map' if colours.classified else 'period map'}", fontsize=10)
    return _save(fig, out / "period_map.png", dpi=150, tight=False)


def _uniform(values: np.ndarray) -> bool:
    steps = np.diff(values.astype(float))
    return steps.size == 0 or np.allclose(steps, steps[0], rtol=1e-6)


def _categorical_map(ax, x: np.ndarray, y: np.ndarray, values: np.ndarray, cmap, norm):
    """An image when both axes are uniform (memory independent of the cell count), else a mesh."""
    order_x, order_y = np.argsort(x), np.argsort(y)
    x, y, values = x[order_x], y[order_y], values[np.ix_(order_y, order_x)]
    ex, ey = _frequency_edges(x), _frequency_edges(y)
    if _uniform(x) and _uniform(y):
        return ax.imshow(values, origin="lower", aspect="auto", interpolation="nearest",
                         extent=(ex[0], ex[-1], ey[0], ey[-1]), cmap=cmap, norm=norm)
    return ax.pcolormesh(ex, ey, values, cmap=cmap, norm=norm, rasterized=True, shading="flat")


def _point_title(ds: xr.Dataset, plan: StudyPlan, index: tuple[int, ...]) -> str:
    parts = []
    for axis, i in zip(plan.grid.axes, index):
        if len(axis) == 1:
            continue
        value = ds[axis.name].values[i]
        symbol = plan.model.params[axis.param].symbol if axis.param in plan.model.params else ""
        parts.append(_format(symbol or axis.name, value))
    return ", ".join(parts)


def poincare_maps_figure(ds: xr.Dataset, plan: StudyPlan, out: Path) -> Path | None:
    """One Poincare map (observable against its rate, every kept period) per listed grid point."""
    if not plan.poincare_points:
        return None
    obs, rate = plan.model.state_names[plan.model.observable], plan.model.state_names[plan.model.rate]
    n = len(plan.poincare_points)
    cols = min(n, 4)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.9 * rows), squeeze=False)
    for ax, index in zip(axes.flat, plan.poincare_points):
        point = dict(zip(plan.grid.dims, index))
        samples = ds["poincare"].isel(point)
        x, v = samples.sel(state=obs).values, samples.sel(state=rate).values
        ax.plot(x, v, ".", ms=1.5, color="tab:red")
        # a periodic point collapses to a dot: keep a scale of a tenth of the orbit's swing
        swing = float(np.nanmax(ds["x_max"].isel(point).values) - np.nanmin(ds["x_min"].isel(point).values))
        for values, set_lim in ((x, ax.set_xlim), (v, ax.set_ylim)):
            if np.isfinite(values).any() and np.ptp(values[np.isfinite(values)]) < 0.1 * swing:
                centre = 0.5 * (np.nanmax(values) + np.nanmin(values))
                set_lim(centre - 0.05 * swing, centre + 0.05 * swing)
        ax.ticklabel_format(useOffset=False)
        period = int(ds["period"].isel(point).values)
        kind = {-2: "not computed", -1: "diverged", 0: "not periodic"}.get(period, f"period {period}")
        ax.set_title(f"{_point_title(ds, plan, index)}\n{kind}", fontsize=7)
        ax.set_xlabel(obs, fontsize=7)
        ax.set_ylabel(rate, fontsize=7)
        ax.tick_params(labelsize=6)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    fig.suptitle(f"{plan.study}: Poincare maps ({ds.sizes['cycle']} periods per point)", fontsize=9)
    return _save(fig, out / "poincare_maps.png", dpi=140, tight=True)


def _label_harmonics(ax, harmonic: np.ndarray, spectrum: np.ndarray, period: int, count: int = 8) -> None:
    """Name the strongest spectral peaks of a period-``period`` response as fractions of the
    forcing frequency (Omega/2, 2Omega/3, ...); a broadband spectrum has no lines to name."""
    if period < 1:
        return
    from fractions import Fraction

    peak = (spectrum[1:-1] > spectrum[:-2]) & (spectrum[1:-1] >= spectrum[2:])
    candidates = np.flatnonzero(peak) + 1
    candidates = candidates[(harmonic[candidates] > 0) & (harmonic[candidates] <= ax.get_xlim()[1])]
    strongest = candidates[np.argsort(spectrum[candidates])[::-1][:count]]
    floor = 1e-3 * spectrum[strongest].max() if strongest.size else 0.0
    for i in strongest:
        if spectrum[i] < floor:
            continue
        ratio = Fraction(float(harmonic[i])).limit_denominator(period)
        num, den = ratio.numerator, ratio.denominator
        text = ("" if num == 1 else str(num)) + r"$\Omega$" + ("" if den == 1 else f"/{den}")
        ax.annotate(text, (harmonic[i], spectrum[i]), textcoords="offset points", xytext=(0, 3),
                    ha="center", fontsize=6, color="tab:red")


#: kept periods shown in the output time histories of the series figure
_HISTORY_PERIODS = 4


def series_figure(ds: xr.Dataset, plan: StudyPlan, out: Path) -> Path | None:
    """Phase portrait with Poincare points and amplitude spectrum at each series point, and the
    first model output (the dynamic mesh force) over the last kept periods when the model has any."""
    if "series" not in ds:
        return None
    obs, rate = plan.model.state_names[plan.model.observable], plan.model.state_names[plan.model.rate]
    n = ds.sizes["series_point"]
    with_output = "series_output" in ds
    fig, axes = plt.subplots(n, 3 if with_output else 2, figsize=(13.5 if with_output else 9, 3.0 * n),
                             squeeze=False)
    per_period = plan.solver.steps_per_period
    for i in range(n):
        s = ds["series"].isel(series_point=i)
        xs, vs = s.sel(state=obs).values, s.sel(state=rate).values
        title = ", ".join(_format(a.name, ds[f"series_{a.name}"].values[i]) for a in plan.grid.axes)
        ax = axes[i, 0]
        ax.plot(xs, vs, lw=0.4, color="tab:blue")
        ax.plot(xs[::per_period], vs[::per_period], ".", ms=3, color="tab:red",
                label="Poincare")
        ax.set_xlabel(obs)
        ax.set_ylabel(rate)
        ax.set_title(title, fontsize=8)
        ax.legend(fontsize=7)
        spectrum = np.abs(np.fft.rfft((xs - xs.mean()) * np.hanning(xs.size))) * 2 / xs.size
        harmonic = np.fft.rfftfreq(xs.size, d=1.0 / per_period)  # in multiples of the forcing frequency
        ax = axes[i, 1]
        ax.semilogy(harmonic, spectrum + 1e-16, lw=0.6)
        ax.set_xlim(0, min(6, harmonic[-1]))
        _label_harmonics(ax, harmonic, spectrum, int(ds["period"].isel(dict(zip(plan.grid.dims, plan.series_points[i]))).values))
        ax.set_xlabel("frequency / forcing frequency")
        ax.set_ylabel(f"|X| of {obs}")
        if with_output:
            first = ds["output"].values[0]
            shown = slice(-min(_HISTORY_PERIODS, plan.solver.kept_periods) * per_period, None)
            ax = axes[i, 2]
            ax.plot(ds["tau"].isel(series_point=i).values[shown],
                    ds["series_output"].isel(series_point=i).sel(output=first).values[shown], lw=0.7)
            ax.set_xlabel("tau (after the transient)")
            ax.set_ylabel(first)
            ax.set_title(str(ds["output_long_name"].values[0]), fontsize=7)
    return _save(fig, out / "series.png", dpi=130, tight=True)


def cycle_curves_figure(plan: StudyPlan, out: Path) -> Path | None:
    """The model's time-varying coefficients over one mesh cycle at each series point (the
    coefficients can depend on the point's parameters, e.g. friction on the running speed)."""
    model = plan.model
    if model.cycle_curves is None or not plan.series_points:
        return None
    per_point = [plan.grid.lane_values(tuple(slice(i, i + 1) for i in point))[0] for point in plan.series_points]
    values = {name: np.concatenate([v[name] for v in per_point]) for name in per_point[0]}
    lanes = model.lane_arrays(model.with_lanes({**plan.params, **values}, len(plan.series_points)))
    phase = np.linspace(0.0, 1.0, 2001)
    curves = model.cycle_curves(lanes, phase)
    titles = [", ".join(_format(a.name, a.values[i]) for a, i in zip(plan.grid.axes, point) if len(a) > 1)
              for point in plan.series_points]
    fig, axes = plt.subplots(1, len(curves), figsize=(4.6 * len(curves), 3.6), squeeze=False)
    colours = plt.get_cmap("tab10")
    for ax, (panel, lines) in zip(axes[0], curves.items()):
        for (label, value), style in zip(lines.items(), itertools.cycle(["-", "--", ":", "-."])):
            for lane, title in enumerate(titles):
                ax.plot(phase, value[:, lane], style, lw=0.9, color=colours(lane % 10),
                        label=f"{label}: {title}" if len(lines) > 1 else title)
        ax.set_title(panel, fontsize=9)
        ax.set_xlabel("mesh cycle phase (cycles)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=5)
    fig.suptitle(f"{plan.study}: time-varying coefficients over one mesh cycle", fontsize=10)
    return _save(fig, out / "cycle_curves.png", dpi=140, tight=True)


class MotionColours:
    """Categorical colours shared by the bifurcation diagram, the period / motion map and the
    Lyapunov figure: diverged, unresolved (or, without a classification, not periodic),
    period-1 ... period-max_period, and with ``motion`` in the store periodic beyond max_period,
    quasi-periodic and chaotic. :meth:`codes` maps a store selection to indices into them
    (-1: not computed)."""

    def __init__(self, ds: xr.Dataset, max_period: int):
        self.ds = ds
        self.max_period = max_period
        self.classified = "motion" in ds
        # distinct colours for the short periods that dominate gear responses (red is chaos's), a ramp beyond
        short = [plt.get_cmap("tab10")(i) for i in (0, 1, 2, 4, 5, 6, 8, 9)][:max_period]
        ramp = [plt.get_cmap("viridis")(v) for v in np.linspace(0.15, 0.85, max(max_period - len(short), 0))]
        self.labels = ["diverged", "unresolved" if self.classified else "not periodic"]
        self.labels += [f"period-{n}" for n in range(1, max_period + 1)]
        self.colours = ["black", "lightgrey"] + short + ramp
        if self.classified:
            self.labels += [f"periodic > {max_period}", "quasi-periodic", "chaotic"]
            self.colours += ["slategrey", "gold", "tab:red"]
        self.cmap = ListedColormap(self.colours)
        self.norm = BoundaryNorm(np.arange(-0.5, len(self.colours)), self.cmap.N)

    def codes(self, selection: dict, order: tuple[str, ...] | None = None) -> np.ndarray:
        def pick(name):
            values = self.ds[name].isel(selection)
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

    def ramp(self, code: int):
        """Light to dark in the colour of ``code``: the density scale of a bifurcation layer."""
        rgb = np.array(matplotlib.colors.to_rgb(self.colours[code]))
        return LinearSegmentedColormap.from_list("", [0.45 * rgb + 0.55, 0.75 * rgb])

    def legend(self, fig, codes) -> None:
        if codes:
            handles = [Patch(color=self.colours[c], label=self.labels[c]) for c in sorted(codes)]
            fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 5), fontsize=7, frameon=False,
                       bbox_to_anchor=(0.5, 0.0))


def lyapunov_figure(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> Path | None:
    """The largest Lyapunov exponent against the bifurcation axis, under the bifurcation diagram
    of the same panel (coloured by motion type when the store has it)."""
    faxis = _frequency_axis(plan, plots)
    if "lyapunov" not in ds or faxis is None:
        return None
    obs = plan.model.state_names[plan.model.observable]
    x = ds["poincare"].sel(state=obs).rename(cycle="sample")
    dims, panels = _panels(ds, plan, (faxis.name,))
    freq = ds[faxis.name].values.astype(float)
    order = np.argsort(freq)
    edges_f = _frequency_edges(freq, plots.max_frequency_bins)
    f_bin = np.clip(np.searchsorted(edges_f, freq, side="right") - 1, 0, edges_f.size - 2)
    rows, cols = _layout(len(panels), ds.sizes[dims[0]] if len(dims) > 1 else 1)
    fig, axes = plt.subplots(2 * rows, cols, figsize=(max(4.6 * cols, 7.0), 5.4 * rows + 0.6), squeeze=False,
                             gridspec_kw={"height_ratios": [3, 2] * rows})
    colours = MotionColours(ds, plan.solver.max_period)
    shown = set()
    for i, index in enumerate(panels):
        top, bottom = axes[2 * (i // cols), i % cols], axes[2 * (i // cols) + 1, i % cols]
        selection = dict(zip(dims, index))
        shown |= _bifurcation_panel(top, x.isel(selection).transpose(faxis.name, "sample"), faxis.name, edges_f,
                                    f_bin, plots.x_bins, colours, selection)
        top.set_title(_panel_title(ds, dims, index, plan), fontsize=8, y=_TITLE_Y)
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
    _share_x(axes, edges_f)
    for ax in axes[-1]:
        ax.set_xlabel(_label(plan, faxis), fontsize=8)
    colours.legend(fig, shown)
    fig.suptitle(f"{plan.study}: largest Lyapunov exponent\n({plan.analysis.averaging_periods} averaging periods) "
                 "and bifurcation diagram", fontsize=10)
    fig.tight_layout(rect=(0, 0.1 / rows if shown else 0, 1, 1))
    return _save(fig, out / "lyapunov.png", dpi=150, tight=False)


def intensity_map_figure(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> Path | None:
    """Where the vibration intensity exceeds ``study.plots.intensity_threshold`` x*: max over the
    kept periods of x_max > x* (seed 002 sec. 3.3), over the period map's two axes."""
    if plots.intensity_threshold is None:
        return None
    axes_pair = _map_axes(plan, plots)
    if axes_pair is None:
        return None
    xa, ya = axes_pair
    threshold = plots.intensity_threshold
    dims, panels = _panels(ds, plan, (xa.name, ya.name))
    cmap = ListedColormap(["#d9e6f2", "tab:red"])
    norm = BoundaryNorm([-0.5, 0.5, 1.5], 2)
    rows, cols = _layout(len(panels), ds.sizes[dims[0]] if len(dims) > 1 else 1)
    fig, axes = plt.subplots(rows, cols, figsize=(4.8 * cols, 3.4 * rows), squeeze=False, layout="constrained")
    mesh = None
    for ax, index in zip(axes.flat, panels):
        peak = ds["x_max"].isel(dict(zip(dims, index))).max("cycle").transpose(ya.name, xa.name).values
        above = np.ma.masked_invalid(np.where(np.isfinite(peak), (peak > threshold).astype(float), np.nan))
        mesh = _categorical_map(ax, ds[xa.name].values, ds[ya.name].values, above, cmap, norm)
        share = float(above.mean()) if above.count() else float("nan")
        ax.set_title(_panel_title(ds, dims, index, plan) + f" ({share:.0%} above)", fontsize=8)
        ax.set_xlabel(_label(plan, xa), fontsize=8)
        ax.set_ylabel(_label(plan, ya), fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    bar = fig.colorbar(mesh, ax=axes, ticks=[0, 1], shrink=0.9)
    bar.ax.set_yticklabels([f"max x_max <= {threshold:g}", f"max x_max > {threshold:g}"], fontsize=7)
    fig.suptitle(f"{plan.study}: vibration intensity above x* = {threshold:g}", fontsize=10)
    return _save(fig, out / "intensity_map.png", dpi=150, tight=False)


def _map_axes(plan: StudyPlan, plots: PlotConfig):
    """The two numeric axes of the period, motion and intensity maps (None: fewer than two)."""
    numeric = [a for a in plan.grid.axes if a.cases is None and len(a) > 1]
    if plots.period_map_axes:
        chosen = [a for name in plots.period_map_axes for a in numeric if a.name == name]
    else:
        faxis = _frequency_axis(plan, plots)
        chosen = ([faxis] if faxis in numeric else []) + [a for a in numeric if a is not faxis]
    return (chosen[0], chosen[1]) if len(chosen) >= 2 else None


def write_table(out: Path, stem: str, header: list[str], rows: list[list]) -> list[Path]:
    """``<stem>.csv`` and ``<stem>.md`` with the same rows."""
    def cell(v):
        return f"{v:.6g}" if isinstance(v, (float, np.floating)) else str(v)

    table = io.StringIO(newline="")
    writer = csv.writer(table)
    writer.writerow(header)
    writer.writerows([[cell(v) for v in row] for row in rows])
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return [write_text(out / f"{stem}.csv", table.getvalue()), write_text(out / f"{stem}.md", "\n".join(lines) + "\n")]


def _motion_name(ds: xr.Dataset, selection: dict) -> str:
    period = int(ds["period"].isel(selection).values)
    if "motion" not in ds:
        return {-2: "not computed", -1: "diverged", 0: "not periodic"}.get(period, f"period-{period}")
    motion = int(ds["motion"].isel(selection).values)
    return f"period-{period}" if motion == PERIODIC else MOTION_CODES[motion].replace("_", " ")


def points_table(ds: xr.Dataset, plan: StudyPlan, out: Path) -> list[Path]:
    """points.csv / points.md: at every ``study.plots.table_points`` entry the axis values, the motion
    type, the Lyapunov exponents (per unit tau and per forcing period), the 0-1 test's K and the
    extremes of x over the kept periods, from whatever of these the store holds."""
    if not plan.table_points:
        return []
    varying = [a for a in plan.grid.axes if len(a) > 1]
    n_exp = ds.sizes.get("exponent", 0) if "lyapunov" in ds else 0
    header = [a.name for a in varying] + ["motion"]
    header += [f"lambda_{i + 1} (1/tau)" for i in range(n_exp)] + [f"lambda_{i + 1} (1/period)" for i in range(n_exp)]
    header += ["K (0-1 test)"] * ("zero_one_K" in ds) + ["x_max", "x_min"]
    rows = []
    for index in plan.table_points:
        selection = dict(zip(plan.grid.dims, index))
        row = [ds[a.name].values[selection[a.name]] for a in varying] + [_motion_name(ds, selection)]
        if n_exp:
            row += list(ds["lyapunov"].isel(selection).values) + list(ds["lyapunov_per_period"].isel(selection).values)
        if "zero_one_K" in ds:
            row.append(float(ds["zero_one_K"].isel(selection).values))
        row += [float(ds["x_max"].isel(selection).max().values), float(ds["x_min"].isel(selection).min().values)]
        rows.append(row)
    return write_table(out, "points", header, rows)


def motion_summary(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> list[Path]:
    """motion_summary.csv / .md: per combination of the other axes, the share of every motion type
    along the bifurcation axis and the range of its chaotic values."""
    faxis = _frequency_axis(plan, plots)
    if "motion" not in ds or faxis is None:
        return []
    dims, panels = _panels(ds, plan, (faxis.name,))
    colours = MotionColours(ds, plan.solver.max_period)
    freq = ds[faxis.name].values.astype(float)
    chaotic_code = len(colours.labels) - 1
    per_panel = [colours.codes(dict(zip(dims, index))) for index in panels]
    present = sorted(set(np.concatenate(per_panel).tolist()) - {-1})
    header = list(dims) + [f"share {colours.labels[c]}" for c in present] + [f"chaotic {faxis.name} range"]
    rows = []
    for index, codes in zip(panels, per_panel):
        chaotic = freq[codes == chaotic_code]
        span = f"{chaotic.min():.4g}-{chaotic.max():.4g}" if chaotic.size else "none"
        rows.append([ds[d].values[i] for d, i in zip(dims, index)]
                    + [float((codes == c).mean()) for c in present] + [span])
    return write_table(out, "motion_summary", header, rows)


#: colours of the groups of a basin map that are not a periodic attractor
_BASIN_GROUP_COLOURS = {NOT_PERIODIC_LABEL: "lightgrey", DIVERGED_LABEL: "black", NOT_COMPUTED_LABEL: "white"}


def basins_outputs(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> list[Path]:
    """basins.png: the attractor every initial state of the two basin axes reaches, one panel per
    combination of the other axes; basins.csv / basins.md: per panel, every attractor's label,
    period, basin size and fraction and the first point of its kept cycle."""
    if not plan.basin_axes:
        return []
    xa, ya = plan.basin_axes
    dims, panels = _panels(ds, plan, (xa, ya))
    state_names = list(plan.model.state_names)
    header = list(dims) + ["attractor", "period", "points", "fraction"] + [f"cycle {s}" for s in state_names]
    rows = []
    rows_hint = ds.sizes[dims[0]] if len(dims) > 1 else 1
    n_rows, n_cols = _layout(len(panels), rows_hint)
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(5.4 * n_cols, 4.2 * n_rows), squeeze=False,
                             layout="constrained")
    periodic_colours = [plt.get_cmap("tab10")(i) for i in (0, 1, 2, 3, 4, 5, 6, 8, 9)]
    for ax, index in zip(axes.flat, panels):
        selection = dict(zip(dims, index))
        sub = ds[["poincare", "period", "x_max", "x_min"]].isel(selection).transpose(ya, xa, ...)
        shape = (ds.sizes[ya], ds.sizes[xa])
        n_points = shape[0] * shape[1]
        labels, attractors = identify_attractors(
            sub["poincare"].transpose(ya, xa, "cycle", "state").values.reshape(n_points, -1, len(state_names)),
            sub["period"].values.reshape(n_points), sub["x_max"].values.reshape(n_points, -1),
            sub["x_min"].values.reshape(n_points, -1), plots.basin_tolerance)
        colours, next_colour = [], itertools.cycle(periodic_colours)
        for a in attractors:
            colours.append(_BASIN_GROUP_COLOURS.get(a.label) or next(next_colour))
            first = list(a.cycle[0]) if a.cycle.size else [""] * len(state_names)
            rows.append([ds[d].values[i] for d, i in zip(dims, index)]
                        + [a.label, a.period, a.points, a.points / n_points] + first)
        cmap = ListedColormap(colours)
        norm = BoundaryNorm(np.arange(-0.5, len(colours)), cmap.N)
        _categorical_map(ax, ds[xa].values, ds[ya].values, labels.reshape(shape), cmap, norm)
        handles = [Patch(facecolor=c, edgecolor="0.5", label=f"{a.label} ({a.points / n_points:.1%})")
                   for a, c in zip(attractors, colours)]
        ax.legend(handles=handles, fontsize=6, loc="upper right", framealpha=0.8)
        ax.set_title(_panel_title(ds, dims, index, plan) if dims else plan.study, fontsize=8)
        ax.set_xlabel(f"{xa}: {ds[xa].attrs.get('long_name', xa)}", fontsize=8)
        ax.set_ylabel(f"{ya}: {ds[ya].attrs.get('long_name', ya)}", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    fig.suptitle(f"{plan.study}: basins of attraction ({ds.sizes['cycle']} kept periods per initial state)",
                 fontsize=10)
    return [_save(fig, out / "basins.png", dpi=150, tight=False), *write_table(out, "basins", header, rows)]


#: what make_figures writes, in this order, each called as (store dataset, plan, plot config, figures
#: directory); the names are looked up when called, so a test may replace one
_OUTPUTS = {
    "bifurcation_figure": lambda ds, plan, plots, out: bifurcation_figure(ds, plan, plots, out),
    "period_map_figure": lambda ds, plan, plots, out: period_map_figure(ds, plan, plots, out),
    "series_figure": lambda ds, plan, plots, out: series_figure(ds, plan, out),
    "poincare_maps_figure": lambda ds, plan, plots, out: poincare_maps_figure(ds, plan, out),
    "cycle_curves_figure": lambda ds, plan, plots, out: cycle_curves_figure(plan, out),
    "lyapunov_figure": lambda ds, plan, plots, out: lyapunov_figure(ds, plan, plots, out),
    "intensity_map_figure": lambda ds, plan, plots, out: intensity_map_figure(ds, plan, plots, out),
    "points_table": lambda ds, plan, plots, out: points_table(ds, plan, out),
    "motion_summary": lambda ds, plan, plots, out: motion_summary(ds, plan, plots, out),
    "basins_outputs": lambda ds, plan, plots, out: basins_outputs(ds, plan, plots, out),
}
#: the outputs that read every Poincare sample, largest first: started first when drawn in parallel
_READ_EVERY_SAMPLE = ("lyapunov_figure", "bifurcation_figure", "basins_outputs")
#: Poincare samples (grid points x kept periods) from which the figures are drawn in parallel;
#: below it a process's start-up (about 2 s to import matplotlib, xarray and zarr) is not repaid
PARALLEL_FROM_SAMPLES = 2_000_000


def _draw(store: Path, plan: StudyPlan, plots: PlotConfig, out: Path, names: list[str]) -> list[Path]:
    """The outputs ``names`` (entries of _OUTPUTS) drawn from ``store``."""
    made = []
    # chunks=None: plain lazy indexing, each read goes straight to zarr without a dask graph
    with xr.open_dataset(store, engine="zarr", chunks=None, cache=False) as ds:
        for name in names:
            result = _OUTPUTS[name](ds, plan, plots, out)
            made += [p for p in (result if isinstance(result, list) else [result]) if p is not None]
    return made


def _worker_start(load_threads: int) -> None:
    global _LOAD_THREADS
    _LOAD_THREADS = load_threads


def figure_processes(plan: StudyPlan) -> int:
    """How many processes draw the figures: one per core for a study with many samples, else one."""
    cores = os.cpu_count() or 1
    return cores if plan.grid.size * plan.solver.kept_periods >= PARALLEL_FROM_SAMPLES else 1


def _draw_in_parallel(store: Path, plan: StudyPlan, plots: PlotConfig, out: Path, names: list[str],
                      processes: int) -> dict[str, list[Path]]:
    """The outputs ``names`` drawn by ``processes`` processes, this one included: it takes the
    largest output itself while the others start (importing matplotlib, xarray and zarr takes them
    about 2 s), then, like them, the next one not started."""
    queue = deque(sorted(names, key=lambda name: (_READ_EVERY_SAMPLE + (name,)).index(name)))
    made, running = {}, {}
    # spawned, not forked: the caller may hold threads (Dask's, zarr's) that a fork would copy mid-state
    with ProcessPoolExecutor(processes - 1, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_start,
                             initargs=(max(1, (os.cpu_count() or 1) // processes),)) as pool:
        own = queue.popleft()
        while own is not None:
            while queue and sum(not f.done() for f in running.values()) < processes - 1:
                name = queue.popleft()
                running[name] = pool.submit(_draw, store, plan, plots, out, [name])
            made[own] = _draw(store, plan, plots, out, [own])
            own = queue.popleft() if queue else None
        made.update({name: future.result() for name, future in running.items()})
    return made


def make_figures(store: Path, plan: StudyPlan, plots: PlotConfig, processes: int | None = None) -> list[Path]:
    """Draw every figure the study's grid supports into ``<study dir>/figures``, then record them
    in its manifest (so a drawing interrupted half-way is redrawn by the next run). The figures are
    independent files: with ``processes`` > 1 (default: :func:`figure_processes`) that many
    processes draw them."""
    out = store.parent / "figures"
    out.mkdir(exist_ok=True)
    names = list(_OUTPUTS)
    processes = figure_processes(plan) if processes is None else processes
    if processes > 1:
        drawn = _draw_in_parallel(store, plan, plots, out, names, processes)
        made = [p for name in names for p in drawn[name]]
    else:
        made = _draw(store, plan, plots, out, names)
    record_figures(out, plan.config_hash, done_mask(store), made)
    return made
