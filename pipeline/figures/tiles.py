"""Figures of many like panels, each panel drawn on one small template figure and its pixels tiled.

matplotlib's cost grows with the artists a figure holds (every axes' ticks, tick labels, spines) and
is paid again by every layout pass over them: a bifurcation figure of 90 panels with their metric
panels is 270 axes, and laying them out and drawing them took 20 s. Here a panel's axes are made
once, at fixed places given in inches (no layout pass measures them); what every panel shares (the
frequency axes, their ticks and labels) is drawn once, and for each panel only its own artists
(data, y axes, title) are drawn over a copy of that, and the pixels copied into the figure's image.
The title and the legend are drawn on strips of the figure's width above and below the panels. A
tile is the panel as a figure of its own would show it: with its title, its axis labels and the
frequency axis' tick labels under its lowest axes.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import ScalarFormatter
from PIL import Image

from pipeline.outputs import replacing

#: inches around a panel's axes: the y tick labels and label on the left, the title above, the
#: frequency axis' tick labels and label below, the space between stacked axes
LEFT, RIGHT, TITLE_LINE, BOTTOM, GAP = 0.8, 0.15, 0.17, 0.48, 0.1
#: where the y label's centre sits left of the axes, in inches: clear of tick labels of up to seven
#: characters at 7 pt, which the formatter's power limits below keep them to
Y_LABEL_AT = 0.64
#: where the x label's centre sits below the lowest axes, in inches: under the tick labels
X_LABEL_AT = 0.33
#: zlib level of the tiled PNGs: level 6 (PIL's default) takes 2-3x as long for files a few percent smaller
PNG_COMPRESSION = 1


class PanelTiles:
    """An image of ``n_panels`` tiles in ``cols`` columns (row by row), each tile a stack of axes
    of ``heights`` inches on a template of ``width`` inches, over the shared frequency range
    ``xlim`` labelled ``xlabel``; ``title_lines`` lines of panel title.

    For each panel: ``axes = tiles.fresh()``, draw into ``axes``, ``tiles.place(i)``; then
    ``tiles.save(path, title, handles)``."""

    def __init__(self, n_panels: int, cols: int, heights: Sequence[float], width: float, xlim: tuple[float, float],
                 xlabel: str, dpi: int = 150, title_lines: int = 1):
        self.cols, self.rows, self.dpi = cols, math.ceil(n_panels / cols), dpi
        top = 0.08 + TITLE_LINE * title_lines
        height = top + sum(heights) + GAP * (len(heights) - 1) + BOTTOM
        self.template = Figure(figsize=(width, height), dpi=dpi)
        FigureCanvasAgg(self.template)
        self.axes = []
        y = height - top
        for i, h in enumerate(heights):
            y -= h
            ax = self.template.add_axes((LEFT / width, y / height, (width - LEFT - RIGHT) / width, h / height))
            ax.tick_params(labelsize=7, labelbottom=i == len(heights) - 1)
            # every tick and tick label is drawn per panel: as few as read well on a panel this size
            ax.locator_params(axis="x", nbins=5)
            ax.locator_params(axis="y", nbins=4)
            formatter = ScalarFormatter()
            formatter.set_powerlimits((-3, 4))
            ax.yaxis.set_major_formatter(formatter)
            # labels and title at given places: placed automatically, they measure the tick labels at every draw
            ax.yaxis.set_label_coords(-Y_LABEL_AT / (width - LEFT - RIGHT), 0.5)
            ax.xaxis.set_label_coords(0.5, -X_LABEL_AT / h)
            ax.set_title("", y=1.0)
            ax.set_xlim(*xlim)
            self.axes.append(ax)
            y -= GAP
        self.axes[-1].set_xlabel(xlabel, fontsize=8)
        self.tile_height, self.tile_width = self.template.canvas.get_width_height()[::-1]
        self.image = np.full((self.rows * self.tile_height, cols * self.tile_width, 3), 255, dtype=np.uint8)
        # what the panels share, drawn once: the frequency axes (the y axes differ from panel to panel)
        for ax in self.axes:
            ax.yaxis.set_visible(False)
        self.template.canvas.draw()
        self._shared = self.template.canvas.copy_from_bbox(self.template.bbox)
        for ax in self.axes:
            ax.yaxis.set_visible(True)

    def fresh(self) -> list:
        """The template's axes without the previous panel's data, titles, legends and y limits."""
        for ax in self.axes:
            for artist in [*ax.images, *ax.lines, *ax.collections, *ax.patches, *ax.texts]:
                artist.remove()
            if ax.get_legend() is not None:
                ax.get_legend().remove()
            ax.set_title("")
            ax.relim()
            ax.set_autoscaley_on(True)
        return self.axes

    def place(self, i: int) -> None:
        """Draw the panel in the template over what the panels share and copy it into tile ``i``."""
        canvas = self.template.canvas
        canvas.restore_region(self._shared)
        renderer = canvas.get_renderer()
        for ax in self.axes:
            ax.get_ylim()  # settles the autoscaled limits, which drawing the axes would have done
            for artist in sorted(ax.get_children(), key=lambda a: a.get_zorder()):
                if artist is not ax.patch and artist is not ax.xaxis:
                    artist.draw(renderer)
        row, col = divmod(i, self.cols)
        self.image[row * self.tile_height:(row + 1) * self.tile_height,
                   col * self.tile_width:(col + 1) * self.tile_width] = np.asarray(canvas.buffer_rgba())[..., :3]

    def save(self, path: Path, title: str, handles: list = ()) -> Path:
        """The tiles under ``title`` (wrapped to the image's width), over a legend of ``handles``,
        written as one PNG in one rename."""
        width = self.cols * self.tile_width / self.dpi
        lines = textwrap.fill(title, width=int(11 * width))
        # a pixel wider than the tiles, cut to them: the strips' widths in pixels are rounded down
        header = _strip(width + 1 / self.dpi, 0.12 + 0.2 * (lines.count("\n") + 1), self.dpi,
                        lambda fig: fig.text(0.5, 0.5, lines, ha="center", va="center", fontsize=10))
        parts = [header, self.image]
        if handles:
            parts.append(_strip(width + 1 / self.dpi, 0.4, self.dpi, lambda fig: fig.legend(
                handles=list(handles), loc="center", ncol=min(len(handles), 5), fontsize=7, frameon=False)))
        with replacing(path) as temporary:
            Image.fromarray(np.concatenate([p[:, :self.image.shape[1]] for p in parts])).save(
                temporary, format="png", compress_level=PNG_COMPRESSION)
        return path


def _strip(width: float, height: float, dpi: int, draw) -> np.ndarray:
    """The RGB pixels of a ``width`` x ``height`` inch figure with what ``draw(figure)`` puts on it."""
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    draw(fig)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
