"""The contact metrics (``study.metrics``) drawn: DLC and DC1 against the bifurcation axis, under
the bifurcation diagram (:class:`pipeline.figures.bifurcation.BifurcationFigures` calls
:func:`metric_panels`), and the tooth-surface-impact class over the period map's two axes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.patches import Patch

from pipeline.config import PlotConfig
from pipeline.figures.maps import categorical_panels, map_axes
from pipeline.figures.panels import save
from pipeline.plan import StudyPlan
from pipeline.views import TSI_LABELS, grid_panels, metric_contacts

#: the tooth-surface-impact classes' colours, by code: the harder the teeth hit, the warmer
TSI_COLOURS = {0: "#c6dbef", 1: "tab:orange", 2: "tab:red"}
#: the lines of the contacts other than the gear mesh in the DC1 panels
_OTHER_CONTACTS = ("tab:blue", "tab:green", "tab:purple", "tab:brown")


class MetricArrays:
    """The store's DLC and DC1 of every contact, read once for all the panels (one value per point
    and contact: small next to the Poincare samples, and each panel read apart would decompress
    every chunk again)."""

    def __init__(self, ds: xr.Dataset):
        self.contacts = metric_contacts(ds)
        self.dlc = ds["dlc"].load() if self.contacts else None
        self.dc1 = ds["dc1"].load() if self.contacts else None


def metric_panels(dlc_ax, dc1_ax, metrics: MetricArrays, selection: dict, fdim: str, freq: np.ndarray,
                  pooled: tuple[str, ...] = (), legend: bool = False) -> None:
    """The gear mesh's DLC (``dlc_ax``) and the DC1 of every contact (``dc1_ax``, the mesh in black)
    against the bifurcation axis at ``selection``; one line per point of the ``pooled`` axes."""
    order = np.argsort(freq)
    mesh, others = metrics.contacts[0], metrics.contacts[1:]

    def lines(values: xr.DataArray, contact: str) -> np.ndarray:
        one = values.isel(selection).sel(contact=contact).transpose(fdim, *pooled).values
        return one.reshape(freq.size, -1)[order]

    dlc = lines(metrics.dlc, mesh)
    dlc_ax.plot(freq[order], dlc, color="black", lw=0.6)
    if np.isfinite(dlc).any():
        # a span of at least a tenth of the DLC: a constant load (teeth always in mesh) is drawn flat,
        # not as its rounding noise magnified
        lo, hi = np.nanmin(dlc), np.nanmax(dlc)
        pad = max(0.05 * (hi - lo), 0.05 * abs(hi), 1e-12)
        dlc_ax.set_ylim(lo - pad, hi + pad)
    dlc_ax.ticklabel_format(axis="y", useOffset=False)
    dlc_ax.set_ylabel("DLC", fontsize=8)
    dc1_ax.plot(freq[order], lines(metrics.dc1, mesh), color="black", lw=0.6, label=mesh)
    for contact, colour in zip(others, _OTHER_CONTACTS):
        dc1_ax.plot(freq[order], lines(metrics.dc1, contact), color=colour, lw=0.6, ls="--", label=contact)
    dc1_ax.set_ylim(-0.05, 1.05)
    dc1_ax.set_yticks([0.0, 0.5, 1.0])
    dc1_ax.set_ylabel("DC1", fontsize=8)
    if legend and others:
        # one pooled line per contact is enough to name it
        handles, labels = dc1_ax.get_legend_handles_labels()
        named = dict(zip(labels, handles))
        dc1_ax.legend(named.values(), named.keys(), fontsize=6, frameon=False, loc="best")
    # few ticks on the small panels: each costs layout and drawing time, in every panel
    dlc_ax.locator_params(axis="y", nbins=3)
    for ax in (dlc_ax, dc1_ax):
        ax.tick_params(labelsize=7)


def tsi_map_figure(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> Path | None:
    """The gear mesh's tooth-surface-impact class over the period map's two axes, panel for panel
    as in period_map.png (the same grid of panels, sizes and axes), to be read beside it."""
    contacts = metric_contacts(ds)
    axes_pair = map_axes(plan, plots)
    if not contacts or axes_pair is None:
        return None
    xa, ya = axes_pair
    dims, panels = grid_panels(ds, plan, (xa.name, ya.name))
    codes = sorted(TSI_LABELS)
    cmap = ListedColormap([TSI_COLOURS[c] for c in codes])
    norm = BoundaryNorm(np.arange(-0.5, len(codes)), cmap.N)
    tsi = ds["tsi"].sel(contact=contacts[0]).load()
    fig, _, _ = categorical_panels(ds, plan, dims, panels, (xa, ya), cmap, norm,
                                   lambda index: tsi.isel(dict(zip(dims, index))).transpose(ya.name, xa.name).values)
    fig.legend(handles=[Patch(color=TSI_COLOURS[c], label=f"TSI = {c}: {TSI_LABELS[c]}") for c in codes],
               loc="outside lower center", ncol=len(codes), fontsize=7, frameon=False)
    fig.suptitle(f"{plan.study}: tooth-surface-impact class (TSI) of the {contacts[0]}", fontsize=10)
    return save(fig, out / "tsi_map.png", dpi=150, tight=False)
