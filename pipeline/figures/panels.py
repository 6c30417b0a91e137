"""What the figure families share: grids of panels and their titles, axis labels, bin edges,
categorical maps, the motion types' colours, and saving."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.colors import BoundaryNorm, LinearSegmentedColormap, ListedColormap
from matplotlib.layout_engine import PlaceHolderLayoutEngine
from matplotlib.patches import Patch

from pipeline.outputs import replacing
from pipeline.plan import StudyPlan
from pipeline.views import MotionCategories

try:  # mathtext's own table of TeX names (private: without it the titles keep their math)
    from matplotlib._mathtext_data import tex2uni
except ImportError:
    tex2uni = {}


def axis_label(plan: StudyPlan, axis) -> str:
    if axis.param and axis.param in plan.model.params:
        decl = plan.model.params[axis.param]
        unit = "" if decl.units in ("1", "") else f" [{decl.units}]"
        return f"{decl.symbol or axis.param}  ({decl.long_name}){unit}"
    return axis.name


def format_value(name: str, value) -> str:
    return f"{name} = {value:.6g}" if isinstance(value, (float, np.floating)) else f"{name} = {value}"


def panel_title(ds: xr.Dataset, dims: tuple[str, ...], index: tuple[int, ...], plan: StudyPlan) -> str:
    parts = []
    for dim, i in zip(dims, index):
        axis = next(a for a in plan.grid.axes if a.name == dim)
        value = ds[dim].values[i]
        if axis.param and axis.param in plan.model.params:
            parts.append(f"{plain_symbol(plan.model.params[axis.param].symbol or axis.param)} = {value:g}")
        else:
            parts.append(f"{dim} = {value}")
    return ", ".join(parts)


def plain_symbol(symbol: str) -> str:
    """``symbol`` as plain text where it is one letter in math mode (``$b$``, ``$\\xi$``): a panel
    title is new text at every panel, and laying out math costs 10-15 ms a title."""
    match = re.fullmatch(r"\$(?:([A-Za-z])|\\([A-Za-z]+))\$", symbol)
    if match is None:
        return symbol
    letter, name = match.groups()
    return letter or (chr(tex2uni[name]) if name in tex2uni else symbol)


def grid_shape(n: int, rows_hint: int):
    """Rows and columns of a grid of ``n`` panels (``rows_hint``: the first other axis's size)."""
    if rows_hint == 1 and n <= 4:  # one varying axis: side by side, for comparing the panels
        return 1, n
    rows = rows_hint if 1 < rows_hint <= n and n % rows_hint == 0 else int(np.ceil(np.sqrt(n)))
    cols = int(np.ceil(n / rows))
    return rows, cols


def frequency_edges(freq: np.ndarray, max_bins: int | None = None) -> np.ndarray:
    """One bin per swept value when they are few enough (or ``max_bins`` is None), else
    ``max_bins`` uniform bins."""
    if freq.size == 1:
        return np.array([freq[0] - 0.5, freq[0] + 0.5])
    order = np.sort(freq)
    if max_bins is None or freq.size <= max_bins:
        mid = 0.5 * (order[1:] + order[:-1])
        return np.concatenate([[2 * order[0] - mid[0]], mid, [2 * order[-1] - mid[-1]]])
    return np.linspace(order[0], order[-1], max_bins + 1)


def uniform(values: np.ndarray) -> bool:
    steps = np.diff(values.astype(float))
    return steps.size == 0 or np.allclose(steps, steps[0], rtol=1e-6)


def categorical_map(ax, x: np.ndarray, y: np.ndarray, values: np.ndarray, cmap, norm):
    """An image when both axes are uniform (memory independent of the cell count), else a mesh."""
    order_x, order_y = np.argsort(x), np.argsort(y)
    x, y, values = x[order_x], y[order_y], values[np.ix_(order_y, order_x)]
    ex, ey = frequency_edges(x), frequency_edges(y)
    if uniform(x) and uniform(y):
        return ax.imshow(values, origin="lower", aspect="auto", interpolation="nearest",
                         extent=(ex[0], ex[-1], ey[0], ey[-1]), cmap=cmap, norm=norm)
    return ax.pcolormesh(ex, ey, values, cmap=cmap, norm=norm, rasterized=True, shading="flat")


def save(fig, path: Path, dpi: int, tight: bool) -> Path:
    if tight:  # constrained-layout figures (with a shared colour bar) arrange themselves
        fig.tight_layout()
    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):
        # what tight_layout leaves behind; savefig would draw the whole figure once more for it
        fig.set_layout_engine(None)
    with replacing(path) as temporary:
        fig.savefig(temporary, dpi=dpi, format=path.suffix[1:])
    plt.close(fig)
    return path


class MotionColours(MotionCategories):
    """The motion categories' colours, shared by the bifurcation diagram, the period / motion map
    and the Lyapunov figure (``colours[code]`` for ``labels[code]``)."""

    def __init__(self, ds: xr.Dataset, max_period: int):
        super().__init__(ds, max_period)
        # distinct colours for the short periods that dominate gear responses (red is chaos's), a ramp beyond
        short = [plt.get_cmap("tab10")(i) for i in (0, 1, 2, 4, 5, 6, 8, 9)][:max_period]
        ramp = [plt.get_cmap("viridis")(v) for v in np.linspace(0.15, 0.85, max(max_period - len(short), 0))]
        self.colours = ["black", "lightgrey"] + short + ramp
        if self.classified:
            self.colours += ["slategrey", "gold", "tab:red"]
        self.cmap = ListedColormap(self.colours)
        self.norm = BoundaryNorm(np.arange(-0.5, len(self.colours)), self.cmap.N)

    def ramp(self, code: int):
        """Light to dark in the colour of ``code``: the density scale of a bifurcation layer."""
        rgb = np.array(matplotlib.colors.to_rgb(self.colours[code]))
        return LinearSegmentedColormap.from_list("", [0.45 * rgb + 0.55, 0.75 * rgb])

    def handles(self, codes) -> list[Patch]:
        """Legend entries of the motion types ``codes``."""
        return [Patch(color=self.colours[c], label=self.labels[c]) for c in sorted(codes)]
