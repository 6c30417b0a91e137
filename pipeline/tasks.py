"""The unit of distributed work: integrate one chunk of the grid and write its region."""

from __future__ import annotations

import errno
import hashlib
import socket
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gearmodels import detect_period, series_outputs
from gearmodels.analysis.classify import MotionRule, classify_lanes
from gearmodels.integrate import STATUS_OK
from gearmodels.analysis.lyapunov import LyapunovSettings, lyapunov_spectrum
from gearmodels.analysis.control import control_lanes
from gearmodels.analysis.flash import flash_results
from gearmodels.analysis.metrics import contact_metrics
from gearmodels.analysis.transient import amplitude_spectrum, contact_events, contact_sides, window_maxima
from gearmodels.thermal import settle_bulk_temperature
from gearmodels.models.base import LIST_REDUCTIONS
from pipeline.plan import StudyPlan, coupling, solver_settings, spectrum_start
from pipeline.control import control_law_of
from pipeline.fingerprint import code_fingerprint
from pipeline.store import is_done, write_chunk


class CodeMismatch(RuntimeError):
    """A worker runs other physics or numerics code than the client that planned the run."""


def task_key(plan: StudyPlan, store: Path, chunk_id: int) -> str:
    """Deterministic Dask key: the same chunk of the same config into the same store is always
    the same task. The store is part of it: on a shared scheduler two studies of one config (or
    one study under two results roots) must never be merged into one task."""
    identity = hashlib.sha256(f"{Path(store).resolve()}\n{plan.config_hash}".encode()).hexdigest()
    return f"chunk-{identity[:16]}-{chunk_id}"


def compute_chunk(plan: StudyPlan, chunk_id: int) -> tuple[dict[str, np.ndarray], dict[str, dict[int, np.ndarray]]]:
    """Integrate every point of one chunk; return gridded outputs shaped like its region and, per
    series variable (``series``, and ``series_output`` when the model has outputs), the values of
    the study's series points that fall in it (keyed by series slot)."""
    grid = plan.grid
    chunk = grid.chunk(chunk_id)
    values, solver_values = grid.lane_values(chunk.region)
    # solver-setting axes have chunk size 1, so a chunk holds a single value of each
    solver = plan.solver_for({k: v[0].item() for k, v in solver_values.items()})
    lanes_of_series = {}
    for slot, point in enumerate(plan.series_points):
        local = tuple(i - s.start for i, s in zip(point, chunk.region))
        if all(0 <= i < n for i, n in zip(local, chunk.shape)):
            lanes_of_series[slot] = int(np.ravel_multi_index(local, chunk.shape))
    params = plan.model.with_lanes({**plan.params, **values}, int(np.prod(chunk.shape)))
    # fresh points are one step of every lane; a continued sweep walks whole lines of the chunk
    integrator, settings = solver_settings(solver, plan.metrics, plan.flash)
    initial = grid.initial_states(chunk.region, plan.initial_state, plan.model.state_names)
    if not grid.starts_given:
        initial = plan.model.starting_states(params, initial)
    if plan.coupled:
        # each point's delta_T settled first, then the point integrated from where that ended
        settled = settle_bulk_temperature(plan.model, params, solver.steps_per_period, initial,
                                          coupling(plan.thermal), start=plan.params["delta_T"])
        params = {**params, "delta_T": np.nan_to_num(settled.delta_T)}
        initial = np.where(np.isfinite(settled.delta_T), settled.state, initial)
    if plan.control.parameter:
        out, controlled = control_lanes(plan.model, params, settings, initial, control_law_of(plan),
                                        plan.control.parameter, plan.control.hold_periods,
                                        series_lanes=list(lanes_of_series.values()))
    else:
        out = integrator.integrate_lines(plan.model, params, settings, initial,
                                         grid.sweep_order(chunk.region), series_lanes=list(lanes_of_series.values()))
    obs = plan.model.observable
    period = detect_period(out.poincare[:, :, obs], out.x_max, out.x_min, solver.max_period,
                           rtol=solver.period_rtol, atol=solver.period_atol)
    shape = chunk.shape
    data = {
        "poincare": out.poincare.reshape(shape + out.poincare.shape[1:]),
        "x_max": out.x_max.reshape(shape + out.x_max.shape[1:]),
        "x_min": out.x_min.reshape(shape + out.x_min.shape[1:]),
        "period": period.reshape(shape),
        "status": out.status.reshape(shape),
    }
    if solver.local_maxima_per_period:
        data["local_maxima"] = out.local_maxima.reshape(shape + out.local_maxima.shape[1:])
    records = out.records
    for record in plan.model.records:
        if record.reduction not in LIST_REDUCTIONS or solver.local_maxima_per_period:
            data[record.name] = records[record.name].reshape(shape + records[record.name].shape[1:])
    if plan.metrics:
        metrics = contact_metrics(plan.model, records, plan.model.lane_arrays(params))
        data.update({name: v.reshape(shape + v.shape[1:]) for name, v in metrics.items()})
    if plan.flash:
        flash = flash_results(plan.model, records, plan.model.lane_arrays(params))
        data.update({name: v.reshape(shape + v.shape[1:]) for name, v in flash.items()})
    if plan.coupled:
        data["bulk_temperature_rise"] = settled.delta_T.reshape(shape)
        data["bulk_temperature_settled"] = settled.settled.astype(np.int8).reshape(shape)
        data["coupling_iterations"] = settled.iterations.reshape(shape)
    if plan.control.parameter:
        data.update({f"control_{name}": v.reshape(shape) for name, v in controlled.summary.items()})
        data["control_perturbation"] = controlled.perturbation.T.reshape(shape + (-1,))
        data["control_distance"] = controlled.distance[:-1].T.reshape(shape + (-1,))
        data["control_section"] = controlled.states[:-1].transpose(2, 0, 1).reshape(shape + (-1, out.poincare.shape[2]))
    if plan.analysis.lyapunov:
        analysed = analyse_lanes(plan, params, solver, out, period)
        data.update({name: v.reshape(shape + v.shape[1:]) for name, v in analysed.items()})
    series = {"series": {slot: out.series[i] for i, slot in enumerate(lanes_of_series)}}
    if plan.model.outputs and lanes_of_series:
        lanes = list(lanes_of_series.values())
        outputs = series_outputs(plan.model, {**plan.params, **{k: v[lanes] for k, v in values.items()}},
                                 out.series, solver.steps_per_period)
        series["series_output"] = {slot: outputs[i] for i, slot in enumerate(lanes_of_series)}
        if plan.transient.outputs:
            records = transient_records(plan, {**plan.params, **{k: v[lanes] for k, v in values.items()}},
                                        out.series, outputs)
            series.update({name: dict(zip(lanes_of_series, per_point)) for name, per_point in records.items()})
    return data, series


def transient_records(plan: StudyPlan, params: dict, states: np.ndarray, outputs: np.ndarray) -> dict[str, list]:
    """study.transient's records of the series lanes from their states ``(n, n_samples, n_state)`` and
    outputs ``(n, n_samples, n_output)`` (gearmodels/analysis/transient.py), per store variable a list
    over the lanes."""
    transient, model, steps = plan.transient, plan.model, plan.solver.steps_per_period
    n_series, n_samples, _ = states.shape
    lanes = model.lane_arrays(model.with_lanes(params, n_series))
    spacing = 2 * np.pi / lanes[model.frequency] / steps
    phase = np.broadcast_to((np.arange(n_samples) % steps / steps)[:, None], (n_samples, n_series))
    sides = contact_sides(model, lanes, states.transpose(2, 1, 0), phase)
    names = [o.name for o in model.outputs]
    columns = [names.index(name) for name in transient.outputs]
    records: dict[str, list] = {"transient_max": [], "tooth_separations": [], "back_contacts": [],
                                "first_separation_time": []}
    for lane in range(n_series):
        records["transient_max"].append(window_maxima(outputs[lane][:, columns], transient.periods * steps))
        events = contact_events(sides[:, lane], np.arange(n_samples) * spacing[lane])
        records["tooth_separations"].append(np.int64(events.separations))
        records["back_contacts"].append(np.int64(events.back_contacts))
        records["first_separation_time"].append(np.float64(events.first_separation))
    if transient.spectrum:
        starts = spectrum_start(transient, plan.solver, lanes[model.frequency])
        bins = plan.spectrum_bins
        for name in ("spectrum_amplitude", "spectrum_frequency", "spectrum_peak_frequency", "spectrum_peak_amplitude"):
            records[name] = []
        for lane in range(n_series):
            spectra = [amplitude_spectrum(outputs[lane][starts[lane]:, names.index(name)], spacing[lane])
                       for name in transient.spectrum]
            amplitude = np.full((len(spectra), bins), np.nan)
            frequency = np.full(bins, np.nan)
            for row, spectrum in enumerate(spectra):
                amplitude[row, :spectrum.amplitude.size] = spectrum.amplitude
            frequency[:spectra[0].frequency.size] = spectra[0].frequency
            records["spectrum_amplitude"].append(amplitude)
            records["spectrum_frequency"].append(frequency)
            records["spectrum_peak_frequency"].append(np.array([s.peak_frequency for s in spectra]))
            records["spectrum_peak_amplitude"].append(np.array([s.peak_amplitude for s in spectra]))
    return records


def analyse_lanes(plan: StudyPlan, params: dict, solver, out, period: np.ndarray) -> dict[str, np.ndarray]:
    """The study's per-point analyses of one chunk's lanes: Lyapunov exponents and, when asked, the
    0-1 test and the motion type.

    The exponents start from each lane's last Poincare sample (a whole number of periods from
    tau = 0, so a valid state at phase 0): the attractor the records show, whatever initial state
    or continued sweep led there. Diverged lanes get NaN.
    """
    analysis, model = plan.analysis, plan.model
    ok = out.status == STATUS_OK
    final = np.where(ok, out.poincare[:, -1, :].T, 0.0)
    settings = LyapunovSettings(steps_per_period=solver.steps_per_period, transient_periods=analysis.transient_periods,
                                averaging_periods=analysis.averaging_periods,
                                renormalize_every=analysis.renormalize_every,
                                divergence_bound=solver.divergence_bound)
    spectrum = lyapunov_spectrum(model, params, settings, final)
    exponents = np.where(ok[:, None], spectrum.exponents, np.nan)
    result = {"lyapunov": exponents, "lyapunov_per_period": np.where(ok[:, None], spectrum.per_period, np.nan)}
    if analysis.classify:
        rule = MotionRule(lyapunov_tol=analysis.lyapunov_tol, k_threshold=analysis.zero_one_threshold,
                          n_c=analysis.zero_one_frequencies, seed=analysis.zero_one_seed)
        result["motion"], result["zero_one_K"] = classify_lanes(out.poincare[:, :, model.observable], out.x_max,
                                                                out.x_min, period, exponents[:, 0],
                                                                solver.max_period, rule)
    return result


@dataclass(frozen=True)
class ChunkOutcome:
    """What a task reports: where its time went, or why it did nothing."""

    integrating: float = 0.0
    writing: float = 0.0
    already_done: bool = False
    storage_error: str | None = None  # the store cannot take writes (disk full, read-only, quota)


#: errors of the store's file system that no retry can cure
_STORAGE_ERRNOS = {errno.ENOSPC, errno.EROFS, errno.EDQUOT}


def run_chunk(plan: StudyPlan, store: str, chunk_id: int, code_index: int = 0,
              expected_code: str | None = None) -> ChunkOutcome:
    """Dask task: compute one chunk, write its region and mark it done.

    A chunk already marked done returns at once: a task that the scheduler runs again (its worker
    died after the write, or a resumed run resubmits it) never recomputes finished work.
    ``expected_code`` is the client's code fingerprint; a worker with other code refuses.
    """
    path = Path(store)
    if is_done(path, chunk_id):
        return ChunkOutcome(already_done=True)
    mine = code_fingerprint()["fingerprint"]
    if expected_code is not None and mine != expected_code:
        raise CodeMismatch(f"worker {socket.gethostname()} runs code {mine}, the client {expected_code}: install "
                           "the same version of the project on every worker")
    start = time.perf_counter()
    data, series = compute_chunk(plan, chunk_id)
    computed = time.perf_counter()
    try:
        write_chunk(path, chunk_id, plan.grid.chunk(chunk_id).region, data, series, code_index)
    except OSError as exc:
        if exc.errno in _STORAGE_ERRNOS:
            return ChunkOutcome(storage_error=f"{exc.strerror} ({path})")
        raise
    return ChunkOutcome(computed - start, time.perf_counter() - computed)
