"""Every table a study writes, each as ``<stem>.csv`` and ``<stem>.md`` with the same rows: the
listed points, the motion summary, the contact metrics' summary, the flash-temperature table, the
basins of attraction, and the continuation's coexisting orbits and bifurcations.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import xarray as xr

from gearmodels.analysis.classify import PERIODIC, motion_name
from gearmodels.analysis.continuation import coexistence_windows
from gearmodels.analysis.sections import section_labels
from pipeline.config import ContinuationConfig, PlotConfig
from pipeline.outputs import write_text
from pipeline.plan import StudyPlan
from pipeline.views import (TSI_LABELS, MotionCategories, axis_weights, frequency_axis, grid_panels, metric_contacts,
                            period_label)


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
        return period_label(period)
    motion = int(ds["motion"].isel(selection).values)
    return f"period-{period}" if motion == PERIODIC else motion_name(motion)


#: the points table's contact metrics: (store variable, column), the column prefixed by the contact's
#: name for every contact but the gear mesh
_POINT_METRICS = (("dlc", "dlc"), ("dc1", "dc1"), ("tsi", "tsi"), ("drive_onsets", "drive onsets/period"),
                  ("back_onsets", "back onsets/period"), ("drive_impact_velocity", "drive impact velocity"),
                  ("back_impact_velocity", "back impact velocity"))


def _contact_column(contacts: list[str], contact: str, column: str) -> str:
    return column if contact == contacts[0] else f"{contact} {column}"


def _tsi_name(code: int) -> str:
    return TSI_LABELS.get(code, "not computed")


def points_table(ds: xr.Dataset, plan: StudyPlan, out: Path) -> list[Path]:
    """points.csv / points.md: at every ``study.plots.table_points`` entry the axis values, the motion
    type, the Lyapunov exponents (per unit tau and per forcing period), the 0-1 test's K, the
    extremes of x over the kept periods and the contact metrics (TSI by its class's name), from
    whatever of these the store holds."""
    if not plan.table_points:
        return []
    varying = [a for a in plan.grid.axes if len(a) > 1]
    n_exp = ds.sizes.get("exponent", 0) if "lyapunov" in ds else 0
    header = [a.name for a in varying] + ["motion"]
    header += [f"lambda_{i + 1} (1/tau)" for i in range(n_exp)] + [f"lambda_{i + 1} (1/period)" for i in range(n_exp)]
    header += ["K (0-1 test)"] * ("zero_one_K" in ds) + ["x_max", "x_min"]
    contacts = metric_contacts(ds)
    header += [_contact_column(contacts, c, column) for c in contacts for _, column in _POINT_METRICS]
    rows = []
    for index in plan.table_points:
        selection = dict(zip(plan.grid.dims, index))
        row = [ds[a.name].values[selection[a.name]] for a in varying] + [_motion_name(ds, selection)]
        if n_exp:
            row += list(ds["lyapunov"].isel(selection).values) + list(ds["lyapunov_per_period"].isel(selection).values)
        if "zero_one_K" in ds:
            row.append(float(ds["zero_one_K"].isel(selection).values))
        row += [float(ds["x_max"].isel(selection).max().values), float(ds["x_min"].isel(selection).min().values)]
        for contact in contacts:
            at = ds[[name for name, _ in _POINT_METRICS]].isel(selection).sel(contact=contact)
            row += [_tsi_name(int(at[name])) if name == "tsi" else float(at[name]) for name, _ in _POINT_METRICS]
        rows.append(row)
    return write_table(out, "points", header, rows)


def motion_summary(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> list[Path]:
    """motion_summary.csv / .md: per combination of the other axes, the share of every motion type
    along the bifurcation axis and the range of its chaotic values."""
    faxis = frequency_axis(plan, plots)
    if "motion" not in ds or faxis is None:
        return []
    dims, panels = grid_panels(ds, plan, (faxis.name,))
    categories = MotionCategories(ds, plan.solver.max_period)
    freq = ds[faxis.name].values.astype(float)
    chaotic_code = len(categories.labels) - 1
    per_panel = [categories.codes(dict(zip(dims, index))) for index in panels]
    present = sorted(set(np.concatenate(per_panel).tolist()) - {-1})
    header = list(dims) + [f"share {categories.labels[c]}" for c in present] + [f"chaotic {faxis.name} range"]
    rows = []
    for index, codes in zip(panels, per_panel):
        weights = axis_weights(ds, dict(zip(dims, index)), faxis.name)
        rows.append([ds[d].values[i] for d, i in zip(dims, index)]
                    + [_share(codes == c, weights) for c in present] + [_span(freq[codes == chaotic_code])])
    return write_table(out, "motion_summary", header, rows)


def _share(where: np.ndarray, weights: np.ndarray) -> float:
    """The share of the bifurcation axis where ``where`` (values along it, then any pooled axes) holds,
    each value weighted by the span it stands for (views.axis_weights)."""
    where = where.reshape(weights.size, -1)
    return float((weights[:, None] * where).sum() / where.shape[1])


def _span(values: np.ndarray) -> str:
    """The min-max range of ``values`` (a swept axis's values where something occurs), or "none"."""
    return f"{values.min():.4g}-{values.max():.4g}" if values.size else "none"


def _extremes(values: np.ndarray) -> list[float]:
    finite = values[np.isfinite(values)]
    return [float(finite.min()), float(finite.max())] if finite.size else [np.nan, np.nan]


def metrics_summary(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> list[Path]:
    """metrics.csv / .md: per combination of the axes other than the bifurcation axis and per contact,
    the DLC and DC1 ranges, the tooth-surface-impact classes present and, for every class, its
    share of the points and the range of the bifurcation axis where it occurs (NaN ranges: every
    point diverged)."""
    faxis = frequency_axis(plan, plots)
    contacts = metric_contacts(ds)
    if not contacts or faxis is None:
        return []
    dims, panels = grid_panels(ds, plan, (faxis.name,))
    metrics = ds[["dlc", "dc1", "tsi"]].load()
    freq = ds[faxis.name].values.astype(float)
    classes = sorted(TSI_LABELS)
    header = list(dims) + ["contact", "DLC min", "DLC max", "DC1 min", "DC1 max", "TSI classes"]
    header += [f"share {TSI_LABELS[c]}" for c in classes] + [f"{faxis.name} range {TSI_LABELS[c]}" for c in classes]
    rows = []
    for index in panels:
        for contact in contacts:
            at = metrics.isel(dict(zip(dims, index))).sel(contact=contact).transpose(faxis.name, ...)
            dlc, dc1, tsi = at["dlc"].values, at["dc1"].values, at["tsi"].values
            # with other axes left in the panel (none but pooled initial states, as in the bifurcation
            # diagram), a class occurs at a swept value if any of them has it
            tsi = tsi.reshape(freq.size, -1)
            rows.append([ds[d].values[i] for d, i in zip(dims, index)] + [contact] + _extremes(dlc) + _extremes(dc1)
                        + [", ".join(TSI_LABELS[c] for c in classes if (tsi == c).any()) or "none"]
                        + [_share(tsi == c, axis_weights(ds, dict(zip(dims, index)), faxis.name)) for c in classes]
                        + [_span(freq[(tsi == c).any(axis=1)]) for c in classes])
    return write_table(out, "metrics", header, rows)


def _labels(ds: xr.Dataset, plan: StudyPlan, selection: dict) -> np.ndarray:
    """The section labels (:func:`section_labels`) of the points of ``selection``, flattened."""
    period = ds["period"].isel(selection).values
    counts = [ds[s.count].isel(selection).values.reshape(period.size, -1) for s in plan.model.sections]
    motion = ds["motion"].isel(selection).values.reshape(-1) if "motion" in ds else None
    return section_labels(period.reshape(-1), counts, motion)


def sections_tables(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> list[Path]:
    """For a model with event sections: meshing_states.csv / .md, each table point's label
    ``n-p-q-...`` (:mod:`gearmodels.analysis.sections`), motion and mean crossings per period of every
    section; meshing_state_ranges.csv / .md, per combination of the other axes, the runs of one label
    along the bifurcation axis (where it starts and ends, how many points)."""
    sections = [s for s in plan.model.sections if s.count in ds]
    if not sections:
        return []
    symbols = "-".join(["n", *(s.symbol for s in sections)])
    made = []
    if plan.table_points:
        varying = [a for a in plan.grid.axes if len(a) > 1]
        header = [a.name for a in varying] + [f"label {symbols}", "motion"]
        header += [f"Sigma_{s.symbol} crossings/period" for s in sections]
        rows = []
        for index in plan.table_points:
            selection = dict(zip(plan.grid.dims, index))
            rows.append([ds[a.name].values[selection[a.name]] for a in varying]
                        + [_labels(ds, plan, selection)[0], _motion_name(ds, selection)]
                        + [float(ds[s.count].isel(selection).mean()) for s in sections])
        made += write_table(out, "meshing_states", header, rows)
    faxis = frequency_axis(plan, plots)
    if faxis is not None:
        dims, panels = grid_panels(ds, plan, (faxis.name,))
        freq = ds[faxis.name].values.astype(float)
        header = list(dims) + [f"label {symbols}", f"{faxis.name} from", f"{faxis.name} to", "points"]
        rows = []
        for index in panels:
            labels = _labels(ds, plan, dict(zip(dims, index)))
            starts = np.flatnonzero(np.r_[True, labels[1:] != labels[:-1]])
            for start, stop in zip(starts, np.r_[starts[1:], labels.size]):
                rows.append([ds[d].values[i] for d, i in zip(dims, index)]
                            + [labels[start], float(freq[start]), float(freq[stop - 1]), int(stop - start)])
        made += write_table(out, "meshing_state_ranges", header, rows)
    return made


def point_values(plan: StudyPlan, name: str) -> np.ndarray:
    """A model parameter at every grid point (its axis value where an axis sets it), over the grid's dims."""
    grid = plan.grid
    values, _ = grid.lane_values(tuple(slice(0, n) for n in grid.shape))
    value = values.get(name, plan.params[name])
    return np.broadcast_to(np.asarray(value, dtype=float), (grid.size,)).reshape(grid.shape)


def scuffing_safety(plan: StudyPlan, flash_max: np.ndarray, bulk_rise: np.ndarray) -> np.ndarray:
    """ISO/TS 6336-20's scuffing safety factor ``S_B = (theta_S - theta_oil) / (theta_B,max - theta_oil)``
    at every grid point, the contact temperature ``theta_B,max`` the bulk temperature ``theta_oil +
    bulk_rise`` plus the largest flash temperature ``flash_max`` (over the grid's dims)."""
    rise = bulk_rise + flash_max
    margin = point_values(plan, "scuffing_temperature") - point_values(plan, "oil_temperature")
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(rise > 0.0, margin / rise, np.inf)


def flash_temperature_table(ds: xr.Dataset, plan: StudyPlan, plots: PlotConfig, out: Path) -> list[Path]:
    """flash_temperature.csv / .md (seed 002's Table 4 layout): per combination of the axes other than
    the bifurcation axis (load case, damping, delta_T, ...) and per contact with a flash temperature,
    the DLC and DC1 ranges and TSI classes (with the metrics), the largest flash temperature, where
    on the path of contact it occurs (pinion roll angle) and the bifurcation-axis value, the smallest
    scuffing safety factor S_B, in the coupled thermal mode the settled bulk temperature rise's range
    and the share of points that settled, and the stability: the motion types' shares (period shares
    without a classification) and the largest Lyapunov exponent (with the analysis)."""
    faxis = frequency_axis(plan, plots)
    if "flash_max" not in ds or faxis is None:
        return []
    dims, panels = grid_panels(ds, plan, (faxis.name,))
    flash = ds[["flash_max", "flash_max_roll_angle"]].load()
    contacts = [str(c) for c in ds["contact"].values if np.isfinite(flash["flash_max"].sel(contact=c)).any()]
    freq = ds[faxis.name].values.astype(float)
    metrics = ds[["dlc", "dc1", "tsi"]].load() if "tsi" in ds else None
    categories = MotionCategories(ds, plan.solver.max_period)
    classes = sorted(TSI_LABELS)
    header = list(dims) + ["contact"]
    header += ["DLC min", "DLC max", "DC1 min", "DC1 max", "TSI classes"] if metrics is not None else []
    header += ["flash max (K)", "roll angle at max (deg)", f"{faxis.name} at max", "S_B min"]
    coupled = "bulk_temperature_rise" in ds
    header += ["settled delta_T min (K)", "settled delta_T max (K)", "share settled"] if coupled else []
    bulk = (ds["bulk_temperature_rise"].transpose(*plan.grid.dims).values if coupled
            else point_values(plan, "delta_T"))
    per_panel = [categories.codes(dict(zip(dims, index))) for index in panels]
    present = sorted(set(np.concatenate(per_panel).tolist()) - {-1})
    header += [f"share {categories.labels[c]}" for c in present]
    header += ["largest Lyapunov exponent"] if "lyapunov" in ds else []
    lyapunov = ds["lyapunov"].isel(exponent=0).load() if "lyapunov" in ds else None
    safety = {contact: xr.DataArray(scuffing_safety(plan, flash["flash_max"].sel(contact=contact)
                                                    .transpose(*plan.grid.dims).values, bulk), dims=plan.grid.dims)
              for contact in contacts}
    rows = []
    for index, codes in zip(panels, per_panel):
        selection = dict(zip(dims, index))
        for contact in contacts:
            row = [ds[d].values[i] for d, i in zip(dims, index)] + [contact]
            if metrics is not None:
                at = metrics.isel(selection).sel(contact=contact).transpose(faxis.name, ...)
                tsi = at["tsi"].values
                row += _extremes(at["dlc"].values) + _extremes(at["dc1"].values)
                row += [", ".join(TSI_LABELS[c] for c in classes if (tsi == c).any()) or "none"]
            hot = flash.isel(selection).sel(contact=contact).transpose(faxis.name, ...)
            peak = hot["flash_max"].values.reshape(freq.size, -1)
            if np.isfinite(peak).any():
                where = np.unravel_index(np.nanargmax(peak), peak.shape)
                roll = hot["flash_max_roll_angle"].values.reshape(freq.size, -1)[where]
                row += [float(peak[where]), float(roll), float(freq[where[0]]),
                        float(np.nanmin(safety[contact].isel(selection).values))]
            else:
                row += [np.nan] * 4
            if coupled:
                settled = ds["bulk_temperature_settled"].isel(selection).values
                row += _extremes(ds["bulk_temperature_rise"].isel(selection).values) + [float((settled == 1).mean())]
            row += [float((codes == c).mean()) for c in present]
            if lyapunov is not None:
                row += _extremes(lyapunov.isel(selection).values.ravel())[1:]
            rows.append(row)
    return write_table(out, "flash_temperature", header, rows)


def basins_table(ds: xr.Dataset, plan: StudyPlan, dims: tuple[str, ...], found: list, out: Path) -> list[Path]:
    """basins.csv / basins.md: per panel (``found``: its indices along ``dims``, its points'
    attractor indices and its attractors, :func:`pipeline.views.panel_attractors`), every
    attractor's label, period, basin size and fraction and the first point of its kept cycle."""
    state_names = list(plan.model.state_names)
    header = list(dims) + ["attractor", "period", "points", "fraction"] + [f"cycle {s}" for s in state_names]
    rows = []
    for index, labels, attractors in found:
        for a in attractors:
            first = list(a.cycle[0]) if a.cycle.size else [""] * len(state_names)
            rows.append([ds[d].values[i] for d, i in zip(dims, index)]
                        + [a.label, a.period, a.points, a.points / labels.size] + first)
    return write_table(out, "basins", header, rows)


def continuation_tables(result, c: ContinuationConfig, out: Path) -> list[Path]:
    """orbits.csv / .md: the coexisting orbits and their stability per parameter window (seed 002
    Table 2's layout, in the direction of the continuation); bifurcations.csv / .md: every
    bifurcation found with its Floquet multipliers."""
    windows = coexistence_windows(result, tuple(c.bounds))
    symbol = c.parameter
    rows = [[f"{w.end:.5f}-{w.start:.5f}" if c.direction == "down" else f"{w.start:.5f}-{w.end:.5f}",
             ", ".join(f"P{n}" + (f" (x{k})" if k > 1 else "") for n, k in w.orbits.items()),
             ", ".join(f"P{n}" for n in w.stable) + " stable" if w.stable else "none stable"]
            for w in (reversed(windows) if c.direction == "down" else windows)]
    written = write_table(out, "orbits", [symbol, "coexisting orbits", "stability"], rows)
    bif_rows = [[b.kind, f"P{b.period}", f"{b.point.parameter:.8f}",
                 " ".join(f"{m.real:+.6f}{m.imag:+.6f}i" for m in b.point.multipliers)] for b in result.bifurcations]
    return written + write_table(out, "bifurcations", ["kind", "orbit", symbol, "Floquet multipliers"], bif_rows)


def transient_table(ds: xr.Dataset, plan: StudyPlan, out: Path) -> list[Path]:
    """transient.csv / .md: per series point, study.transient's largest outputs in the transient and
    after it, the mesh's separations and back-side contacts, the first separation and each spectrum's
    dominant peak."""
    if "transient_max" not in ds:
        return []
    time_units = plan.model.time_units
    frequency = "kHz" if time_units == "ms" else f"1/{time_units}"
    outputs = list(ds["transient_output"].values)
    spectra = list(ds["spectrum_output"].values) if "spectrum_output" in ds else []
    header = ([a.name for a in plan.grid.axes] + [f"{name} max {window}" for name in outputs
                                                   for window in ("transient", "steady")]
              + ["tooth separations", "back-side contacts", f"first separation ({time_units})"]
              + [f"{name} peak ({frequency})" for name in spectra] + [f"{name} peak amplitude" for name in spectra])
    records = ds[[v for v in ("transient_max", "tooth_separations", "back_contacts", "first_separation_time",
                              "spectrum_peak_frequency", "spectrum_peak_amplitude") if v in ds]].load()
    rows = []
    for i in range(ds.sizes["series_point"]):
        at = records.isel(series_point=i)
        maxima = at["transient_max"].values  # (window, output)
        row = [ds[f"series_{a.name}"].values[i] for a in plan.grid.axes]
        row += [float(maxima[w, k]) for k in range(len(outputs)) for w in range(2)]
        row += [int(at["tooth_separations"]), int(at["back_contacts"]), float(at["first_separation_time"])]
        if spectra:
            row += [float(v) for v in at["spectrum_peak_frequency"].values]
            row += [float(v) for v in at["spectrum_peak_amplitude"].values]
        rows.append(row)
    return write_table(out, "transient", header, rows)
