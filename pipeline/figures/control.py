"""study.control's outputs: control.png (the Poincare section before and after capture, one
point's sequence, control signal and approach to the orbit, the capture-time distribution) and
control.csv / control.md (the orbit, its multipliers, the gain and the capture statistics)."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from pipeline.config import PlotConfig
from pipeline.figures.panels import save
from pipeline.plan import StudyPlan
from pipeline.tables import write_table


def _flat(ds: xr.Dataset, name: str, plan: StudyPlan) -> np.ndarray:
    """``name`` with the grid's dims flattened into the first axis."""
    da = ds[name].transpose(*plan.grid.dims, ...)
    return da.values.reshape((plan.grid.size,) + da.shape[len(plan.grid.dims):])


def _orbit(ds: xr.Dataset, plan: StudyPlan) -> np.ndarray:
    orbit = ds.attrs["control_orbit"]
    return np.asarray(json.loads(orbit) if isinstance(orbit, str) else orbit, dtype=float).reshape(
        plan.control.period, len(plan.model.states))


def control_outputs(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> list[Path]:
    if not plan.control.parameter or "control_captured" not in ds:
        return []
    c, model = plan.control, plan.model
    captured = _flat(ds, "control_captured", plan) == 1
    capture = _flat(ds, "control_capture_period", plan)
    dp = _flat(ds, "control_perturbation", plan)
    distance = _flat(ds, "control_distance", plan)
    section = _flat(ds, "control_section", plan)  # (points, periods, n_state) at the periods' starts
    orbit = _orbit(ds, plan)
    steps = np.arange(dp.shape[1])
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.4), layout="constrained")
    x, y = model.state_names[0], model.state_names[1]
    ax = axes[0, 0]
    before = steps[None, :] < np.where(capture >= 0, capture, steps.size)[:, None]
    ax.plot(section[..., 0][before], section[..., 1][before], ",", color="0.55", label="uncontrolled (before capture)")
    after = ~before & captured[:, None]
    ax.plot(section[..., 0][after], section[..., 1][after], ".", color="tab:blue", ms=3, label="controlled")
    ax.plot(orbit[:, 0], orbit[:, 1], "x", color="tab:red", ms=9, mew=2, label=f"UPO (period {c.period})")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title("Poincare section", fontsize=9)
    ax.legend(fontsize=7)
    example = _example(capture, captured)
    if example is not None:
        ax = axes[0, 1]
        ax.plot(steps, section[example, :, model.observable], ".", ms=2, color="k")
        ax.axvline(capture[example], color="tab:red", lw=0.8, label=f"captured at period {capture[example]}")
        ax.set_xlabel("forcing period")
        ax.set_ylabel(f"{model.state_names[model.observable]} at the section")
        ax.set_title(f"one point's Poincare sequence ({_point_label(ds, plan, example)})", fontsize=9)
        ax.legend(fontsize=7)
        ax = axes[0, 2]
        ax.step(steps, dp[example], where="post", color="tab:green", lw=0.8)
        ax.axhline(c.dp_max, color="0.5", ls="--", lw=0.7)
        ax.axhline(-c.dp_max, color="0.5", ls="--", lw=0.7, label=f"|d{c.parameter}| <= dp_max = {c.dp_max:g}")
        ax.set_xlabel("forcing period")
        ax.set_ylabel(f"d{c.parameter}")
        ax.set_title("control signal", fontsize=9)
        ax.legend(fontsize=7)
    ax = axes[1, 0]
    for point in _spread(capture, captured, 8):
        ax.semilogy(steps, np.maximum(distance[point], 1e-17), lw=0.7)
    ax.axhline(c.capture_radius, color="tab:red", ls="--", lw=0.8, label=f"capture radius {c.capture_radius:g}")
    ax.set_xlabel("forcing period")
    ax.set_ylabel("distance from the orbit")
    ax.set_title("approach to the orbit (8 captured points)", fontsize=9)
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    if captured.any():
        ax.hist(capture[captured], bins=min(40, max(5, int(captured.sum() // 4))), color="tab:blue")
    ax.set_xlabel("capture period")
    ax.set_ylabel("points")
    ax.set_title(f"capture times: {captured.sum()} of {captured.size} captured within {dp.shape[1]} periods",
                 fontsize=9)
    ax = axes[1, 2]
    if captured.any():
        ordered = np.sort(capture[captured])
        ax.step(ordered, np.arange(1, ordered.size + 1) / captured.size, where="post")
    ax.set_xlabel("forcing period")
    ax.set_ylabel("share captured")
    ax.set_ylim(0, 1.02)
    ax.set_title("cumulative capture", fontsize=9)
    for ax in axes.flat:
        ax.tick_params(labelsize=7)
    fig.suptitle(f"{plan.study}: OGY / pole-placement control of a period-{c.period} orbit by {c.parameter}", fontsize=10)
    return [save(fig, out / "control.png", dpi=130, tight=False), *control_table(ds, plan, out)]


def _example(capture: np.ndarray, captured: np.ndarray) -> int | None:
    """The captured point of median capture time."""
    points = np.flatnonzero(captured)
    if points.size == 0:
        return None
    return int(points[np.argsort(capture[points], kind="stable")[points.size // 2]])


def _spread(capture: np.ndarray, captured: np.ndarray, count: int) -> np.ndarray:
    points = np.flatnonzero(captured)
    ordered = points[np.argsort(capture[points], kind="stable")]
    return ordered[np.unique(np.linspace(0, ordered.size - 1, min(count, ordered.size)).astype(int))] if ordered.size else ordered


def _point_label(ds: xr.Dataset, plan: StudyPlan, point: int) -> str:
    index = np.unravel_index(point, plan.grid.shape)
    return ", ".join(f"{d} = {ds[d].values[i]:.4g}" for d, i in zip(plan.grid.dims, index))


def control_table(ds: xr.Dataset, plan: StudyPlan, out: Path) -> list[Path]:
    """control.csv / .md: one row per quantity of the orbit, the law and the capture statistics."""
    c = plan.control
    captured = _flat(ds, "control_captured", plan) == 1
    capture = _flat(ds, "control_capture_period", plan)[captured]
    final_distance = _flat(ds, "control_final_distance", plan)[captured]
    final_dp = _flat(ds, "control_final_perturbation", plan)[captured]
    mu = np.asarray(ds.attrs["control_multipliers_real"]) + 1j * np.asarray(ds.attrs["control_multipliers_imag"])

    def listed(values) -> str:
        return "; ".join(f"{v:.6g}" for v in np.ravel(values))

    rows = [["parameter", f"{c.parameter} = {ds.attrs['control_nominal']:g}, |d{c.parameter}| <= {c.dp_max:g}"],
            ["orbit period", c.period],
            ["orbit points (" + ", ".join(plan.model.state_names) + ")", listed(_orbit(ds, plan))],
            ["Floquet multipliers", "; ".join(f"{m.real:.6g}{m.imag:+.6g}j" if abs(m.imag) > 0 else f"{m.real:.6g}"
                                              for m in mu)],
            ["unstable multipliers", int((np.abs(mu) > 1).sum())],
            ["gain K", listed(ds.attrs["control_gain"])],
            ["closed-loop |multipliers|", listed(ds.attrs["control_closed_loop_abs"])],
            ["capture radius", c.capture_radius],
            ["points captured", f"{captured.sum()} of {captured.size}"]]
    if captured.any():
        rows += [["capture period 10 / 50 / 90 %", listed(np.percentile(capture, [10, 50, 90]))],
                 ["largest final distance (captured)", f"{final_distance.max():.3g}"],
                 ["largest final |perturbation| (captured)", f"{np.nanmax(final_dp):.3g}"]]
    rows.append(["largest |perturbation| used", f"{np.nanmax(_flat(ds, 'control_max_perturbation', plan)):.3g}"])
    return write_table(out, "control", ["quantity", "value"], rows)
