"""Figures of many like panels, each panel drawn on one small template figure and its pixels tiled.

matplotlib's cost grows with the artists a figure holds (every axes' ticks, tick labels, spines) and
is paid again by every layout pass over them: a bifurcation figure of 90 panels with their metric
panels is 270 axes, and laying them out and drawing them took 20 s. Here a panel's axes are made
once, at fixed places given in inches (no layout pass measures them); what every panel shares (the
frequency axes, their ticks and labels) is drawn once, and for each panel only its own artists
(data, y axes, title) are drawn over a copy of that. A tile is one or more templates' pixels
stacked, so that two figures can share a part (the bifurcation diagram above the metric panels in
one and above the Lyapunov exponent in the other). The tiles are copied into the figure's image,
which may be a file that several processes fill, each with its own panels; the title and the
legend are drawn on strips of the figure's width above and below the tiles.
"""

from __future__ import annotations

import math
import struct
import textwrap
import zlib
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import ScalarFormatter

from pipeline.outputs import replacing

#: inches around a panel's axes: the y tick labels and label on the left, each title line above,
#: the frequency axis' tick labels and label below (or only its ticks), the space between axes
LEFT, RIGHT, TITLE_LINE, BOTTOM, TICKS_ONLY, GAP = 0.8, 0.15, 0.17, 0.48, 0.06, 0.1
#: above the axes without a title: with a part stacked above, the space between the two
TOP = 0.08
#: where the y label's centre sits left of the axes, in inches: clear of tick labels of up to seven
#: characters at 7 pt, which the formatter's power limits below keep them to
Y_LABEL_AT = 0.64
#: where the x label's centre sits below the lowest axes, in inches: under the tick labels
X_LABEL_AT = 0.33
#: zlib level of the tiled PNGs: level 6 takes 2-3x as long for files 20 % smaller
PNG_COMPRESSION = 1
#: pixel rows compressed at a time: the image is never copied whole
PNG_ROWS = 256
DPI = 150


class PanelTemplate:
    """A stack of axes of ``heights`` inches on a figure ``width`` inches wide, over the frequency
    range ``xlim``; with ``xlabel``, the lowest axes carry the frequency tick labels and label
    (without, only its ticks); ``title_lines`` lines of panel title above.

    ``axes = template.fresh()``, draw the panel into ``axes``, then ``template.render()``."""

    def __init__(self, heights: Sequence[float], width: float, xlim: tuple[float, float], xlabel: str | None,
                 title_lines: int = 1):
        top = TOP + TITLE_LINE * title_lines
        height = top + sum(heights) + GAP * (len(heights) - 1) + (BOTTOM if xlabel else TICKS_ONLY)
        self.figure = Figure(figsize=(width, height), dpi=DPI)
        FigureCanvasAgg(self.figure)
        self.axes = []
        y = height - top
        for i, h in enumerate(heights):
            y -= h
            ax = self.figure.add_axes((LEFT / width, y / height, (width - LEFT - RIGHT) / width, h / height))
            ax.tick_params(labelsize=7, labelbottom=bool(xlabel) and i == len(heights) - 1)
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
        if xlabel:
            self.axes[-1].set_xlabel(xlabel, fontsize=8)
        self.shape = self.figure.canvas.get_width_height()[::-1]
        self._pasted = []
        # what the panels share, drawn once: the frequency axes (the y axes differ from panel to panel)
        for ax in self.axes:
            ax.yaxis.set_visible(False)
        self.figure.canvas.draw()
        self._shared = self.figure.canvas.copy_from_bbox(self.figure.bbox)
        for ax in self.axes:
            ax.yaxis.set_visible(True)

    def fresh(self) -> list:
        """The axes without the previous panel's data, titles, legends and y limits."""
        self._pasted = []
        for ax in self.axes:
            for artist in [*ax.images, *ax.lines, *ax.collections, *ax.patches, *ax.texts]:
                artist.remove()
            if ax.get_legend() is not None:
                ax.get_legend().remove()
            ax.set_title("")
            ax.relim()
            ax.set_autoscaley_on(True)
        return self.axes

    def paste(self, ax, x_edges: np.ndarray, y_edges: np.ndarray, rgba: np.ndarray) -> None:
        """An image of bins (``rgba[i, j]``: x bin ``i``, y bin ``j``, each opaque or transparent)
        filling the limits of ``ax``, which it sets: drawn by :meth:`render` as pixels, each the
        colour of the bin under its centre, under the axes' artists. An image drawn by matplotlib is
        resampled through floats, 11 ms for a panel, most of a panel's drawing."""
        ax.set_xlim(x_edges[0], x_edges[-1])
        ax.set_ylim(y_edges[0], y_edges[-1])
        self._pasted.append((ax, x_edges, y_edges, rgba))

    def _paint_pasted(self, pixels: np.ndarray) -> None:
        height = pixels.shape[0]
        for ax, x_edges, y_edges, rgba in self._pasted:
            (x0, y0), (x1, y1) = ax.bbox.get_points()
            columns = np.arange(math.ceil(x0), math.floor(x1))
            rows = np.arange(math.ceil(height - y1), math.floor(height - y0))  # from the top, as stored
            x = x_edges[0] + (columns + 0.5 - x0) / (x1 - x0) * (x_edges[-1] - x_edges[0])
            y = y_edges[0] + (height - rows - 0.5 - y0) / (y1 - y0) * (y_edges[-1] - y_edges[0])
            i = np.clip(np.searchsorted(x_edges, x, side="right") - 1, 0, rgba.shape[0] - 1)
            j = np.clip(np.searchsorted(y_edges, y, side="right") - 1, 0, rgba.shape[1] - 1)
            bins = rgba[i[None, :], j[:, None]]
            region = pixels[rows[0]:rows[-1] + 1, columns[0]:columns[-1] + 1]
            opaque = bins[..., 3] > 0
            region[opaque] = bins[opaque]

    def render(self) -> np.ndarray:
        """The panel's RGBA pixels: its own artists drawn over what the panels share (a view of the
        canvas, valid until the next render)."""
        canvas = self.figure.canvas
        canvas.restore_region(self._shared)
        self._paint_pasted(np.asarray(canvas.buffer_rgba()))
        renderer = canvas.get_renderer()
        for ax in self.axes:
            ax.get_ylim()  # settles the autoscaled limits, which drawing the axes would have done
            for artist in sorted(ax.get_children(), key=lambda a: a.get_zorder()):
                if artist is not ax.patch and artist is not ax.xaxis:
                    artist.draw(renderer)
        return np.asarray(canvas.buffer_rgba())


class TiledImage:
    """The RGBA pixels of ``n_panels`` tiles in ``cols`` columns, row by row, each tile the parts
    of ``part_shapes`` (pixel rows, columns) stacked. In memory, or in ``file`` (made by
    ``create=True``, else opened) for several processes to fill, each with its own tiles."""

    def __init__(self, n_panels: int, cols: int, part_shapes: Sequence[tuple[int, int]], file: Path | None = None,
                 create: bool = True):
        self.cols, self.rows = cols, math.ceil(n_panels / cols)
        self.tile_height, self.tile_width = sum(h for h, _ in part_shapes), part_shapes[0][1]
        # RGBA as the canvas draws it: copying whole pixels is a copy of rows, dropping alpha is not
        shape = (self.rows * self.tile_height, cols * self.tile_width, 4)
        self.file = file
        if file is None:
            self.pixels = np.empty(shape, dtype=np.uint8)
        else:
            self.pixels = np.memmap(file, dtype=np.uint8, mode="w+" if create else "r+", shape=shape)
        if create:  # the tiles cover the rest
            for i in range(n_panels, self.rows * cols):
                self.place(i, np.full((self.tile_height, self.tile_width, 4), 255, dtype=np.uint8))

    def discard(self) -> None:
        """Remove the pixel file (once the figure is written)."""
        if self.file is not None:
            self.file.unlink(missing_ok=True)

    def place(self, i: int, *parts: np.ndarray) -> None:
        """Tile ``i`` made of ``parts``, top to bottom."""
        row, col = divmod(i, self.cols)
        top = row * self.tile_height
        for part in parts:
            self.pixels[top:top + part.shape[0], col * self.tile_width:(col + 1) * self.tile_width] = part
            top += part.shape[0]

    def save(self, path: Path, title: str, handles: list = ()) -> Path:
        """The tiles under ``title`` (wrapped to the image's width), over a legend of ``handles``,
        written as one PNG in one rename."""
        width = self.pixels.shape[1] / DPI
        lines = textwrap.fill(title, width=int(11 * width))
        parts = [_strip(width, 0.12 + 0.2 * (lines.count("\n") + 1),
                        lambda fig: fig.text(0.5, 0.5, lines, ha="center", va="center", fontsize=10)), self.pixels]
        if handles:
            parts.append(_strip(width, 0.4, lambda fig: fig.legend(
                handles=list(handles), loc="center", ncol=min(len(handles), 5), fontsize=7, frameon=False)))
        with replacing(path) as temporary:
            write_png(temporary, [p[:, :self.pixels.shape[1]] for p in parts])
        return path


def _strip(width: float, height: float, draw) -> np.ndarray:
    """The RGBA pixels of a ``width`` x ``height`` inch figure with what ``draw(figure)`` puts on it,
    a pixel wider (cut to ``width`` by the caller: a figure's size in pixels is rounded down)."""
    fig = Figure(figsize=(width + 1 / DPI, height), dpi=DPI)
    FigureCanvasAgg(fig)
    draw(fig)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())


def write_png(path: Path, blocks: Sequence[np.ndarray], dpi: int = DPI) -> None:
    """An RGBA PNG of the pixel ``blocks`` stacked top to bottom (equal widths), each row "Up"
    filtered (its difference from the row above) and compressed in runs of rows. PIL's encoder
    tries every filter on every row, which took 1.8 s for a 48-megapixel figure whatever the
    compression level; this takes a third of that for a file of about the same size (an opaque
    alpha channel filters to zeros, and dropping it would cost a copy of every pixel)."""
    height, width = sum(b.shape[0] for b in blocks), blocks[0].shape[1]

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    compressor = zlib.compressobj(PNG_COMPRESSION)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)))
        per_metre = round(dpi / 0.0254)
        f.write(chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)))
        above = np.zeros((1, width * 4), dtype=np.uint8)  # the row above the first: zeros, as the filter defines
        for block in blocks:
            rows = block.reshape(block.shape[0], width * 4)
            for start in range(0, rows.shape[0], PNG_ROWS):
                run = rows[start:start + PNG_ROWS]
                filtered = np.empty((run.shape[0], width * 4 + 1), dtype=np.uint8)
                filtered[:, 0] = 2
                np.subtract(run, np.concatenate([above, run[:-1]]), out=filtered[:, 1:])
                above = run[-1:]
                f.write(chunk(b"IDAT", compressor.compress(filtered.tobytes())))
        f.write(chunk(b"IDAT", compressor.flush()))
        f.write(chunk(b"IEND", b""))
