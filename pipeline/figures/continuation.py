"""The continuation's overlay figure: the continued branches over the brute-force diagram."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from gearmodels.analysis.continuation import KINDS
from pipeline.outputs import replacing
from pipeline.plan import StudyPlan

_PERIOD_COLOURS = {1: "tab:blue", 2: "tab:orange", 4: "tab:green", 8: "tab:red", 16: "tab:purple"}
_MARKERS = {"fold": "s", "period_doubling": "o", "neimark_sacker": "D", "grazing": "x"}


def continuation_figure(store: Path | None, plan: StudyPlan, branches: xr.Dataset, at: dict, out: Path) -> Path:
    """The continued branches' Poincare ``x`` (stable solid, unstable dashed, one colour per period,
    bifurcations marked) over the brute-force Poincare samples of the study's store at ``at``."""
    parameter = branches.attrs["parameter"]
    observable = plan.model.observable
    fig, ax = plt.subplots(figsize=(9, 5.5))
    if store is not None:
        with xr.open_dataset(store, engine="zarr", chunks=None, cache=False) as ds:
            x = ds.poincare.isel(state=observable)
            for axis in plan.grid.axes:
                if axis.name in at and axis.name in x.dims:
                    x = x.sel({axis.name: at[axis.name]}, **({} if axis.cases is not None else {"method": "nearest"}))
                elif axis.param != parameter and axis.name in x.dims and x.sizes[axis.name] == 1:
                    x = x.isel({axis.name: 0})
            sweep = next((a for a in plan.grid.axes if a.param == parameter and a.name in x.dims), None)
            if sweep is not None and x.ndim == 2:
                values = np.asarray(x.values)
                lam = np.broadcast_to(np.asarray(x[sweep.name].values, dtype=float)[:, None], values.shape)
                ax.plot(lam.ravel(), values.ravel(), ".", ms=1.5, color="0.55", rasterized=True,
                        label="brute force (Poincare samples)")
    lam_all = branches[parameter].values
    for b in np.unique(branches.branch.values):
        rows = np.flatnonzero(branches.branch.values == b)
        period = int(branches.period.values[rows[0]])
        colour = _PERIOD_COLOURS.get(period, "k")
        stable = branches.stable.values[rows].astype(bool)
        # a segment between two points takes the stability of its non-bifurcation end
        marginal = branches.bifurcation.values[rows] > 0
        for j in range(period):
            xs = branches.poincare.values[rows, j, observable]
            for k in range(rows.size - 1):
                ok = stable[k + 1] if marginal[k] else stable[k]
                ax.plot(lam_all[rows[k:k + 2]], xs[k:k + 2], "-" if ok else "--", color=colour, lw=1.2)
        ax.plot([], [], "-", color=colour, label=f"P{period}")
    codes = branches.bifurcation.values
    for code, kind in enumerate(KINDS, start=1):
        rows = np.flatnonzero(codes == code)
        if rows.size:
            ax.plot(lam_all[rows], branches.poincare.values[rows, 0, observable], _MARKERS[kind], mfc="none",
                    color="k", ms=6, label=kind.replace("_", " "))
    ax.plot([], [], "--", color="k", label="unstable")
    ax.set_xlim(*branches.attrs["bounds"])
    ax.set_xlabel(parameter)
    ax.set_ylabel(f"Poincare {plan.model.state_names[observable]}")
    ax.set_title(f"{plan.study}: continued periodic orbits over the brute-force diagram")
    ax.legend(loc="best", fontsize=8)
    path = out / "continuation.png"
    with replacing(path) as temporary:
        fig.savefig(temporary, dpi=150, bbox_inches="tight", format="png")
    plt.close(fig)
    return path
