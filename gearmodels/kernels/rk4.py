"""The RK4 lane kernel: fixed steps of many parameter points ("lanes") at once.

A plain-Python body, compiled per model by :func:`gearmodels.kernels.model_kernels` with the model's
right-hand side inlined (see :mod:`gearmodels.kernels.slots` for the names it binds). Speed comes
from LLVM vectorising the loop over lanes (4 lanes per AVX2 instruction): lanes are innermost, each
lane's whole RK4 step is straight-line scalar code on tuples, and the kernel works on tile-local
copies whose widths are compile-time constants. See :mod:`gearmodels.integrate` for the step grid.
"""

from __future__ import annotations

import numba
import numpy as np

from gearmodels.kernels.body import kernel_body
from gearmodels.kernels.crossing import memory_step
from gearmodels.kernels.slots import (_HAS_MEMORY, _N_CONSTANTS, _N_STATE, _N_TABLES, _TILE, _axpy, _load_constants, _load_state,
                                      _load_tables, _quantity, _store_rk4, _subject, rhs)

_inline_jit = numba.njit(cache=True, nogil=True, inline="always")

#: lanes per tile: its tables and step buffer stay in L2 (16: no faster, 64: slower)
TILE = 32


@kernel_body()
def advance(y, P, tv, dt, n_transient, n_kept, bound, series_slot, uniform_index, groups,
            poincare, records, peaks, series, status):
    M = dt.shape[0]
    # Tile-local copies, always _TILE lanes wide: with compile-time strides and trip count LLVM
    # vectorises the lane loop (with a runtime width it runs about half as fast). Allocated once
    # per call: per tile, allocator behaviour (e.g. a Dask worker's MALLOC_TRIM_THRESHOLD_) showed
    # up as a 15 % slow-down.
    ybuf = np.empty((M + 1, _N_STATE, _TILE))
    Pt = np.empty((_N_CONSTANTS, _TILE))
    tvt = np.empty((M, 3, _N_TABLES, _TILE))
    # full and sixth step and its inverse: a vector division per lane-step costs more than an rhs call
    h = np.empty((3, M, _TILE))
    active = np.zeros(_TILE, dtype=np.bool_)
    acc, qd = _record_scratch()
    crossing = np.empty(_N_STATE)
    for t0 in range(0, y.shape[1], _TILE):
        _advance_tile(t0, y, P, tv, dt, n_transient, n_kept, bound, series_slot, uniform_index, groups,
                      poincare, records, peaks, series, status, ybuf, Pt, tvt, h, active, acc, qd, crossing)


@kernel_body(inline=True)
def _advance_tile(t0, y, P, tv, dt, n_transient, n_kept, bound, series_slot, uniform_index, groups,
                  poincare, records, peaks, series, status, ybuf, Pt, tvt, h, active, acc, qd, crossing):
    M = dt.shape[0]
    L = _load_tile(t0, y, P, tv, dt, status, ybuf, M, Pt, tvt, h, active)
    for p in range(n_transient + n_kept):
        ybuf[0] = ybuf[M]
        for m in range(M):
            for lane in range(_TILE):
                step = h[0, m, lane]
                half = 0.5 * step
                par = _load_constants(Pt, lane)
                y0 = _load_state(ybuf, m, lane)
                k1 = rhs(y0, par, _load_tables(tvt, m, 0, lane))
                mid = _load_tables(tvt, m, 1, lane)
                k2 = rhs(_axpy(y0, half, k1), par, mid)
                k3 = rhs(_axpy(y0, half, k2), par, mid)
                k4 = rhs(_axpy(y0, step, k3), par, _load_tables(tvt, m, 2, lane))
                _store_rk4(ybuf, m + 1, lane, y0, h[1, m, lane], k1, k2, k3, k4)
            if _HAS_MEMORY:
                memory_step(ybuf, m, m + 1, Pt, tvt, h, m, crossing)
        _close_period(t0, L, p - n_transient, ybuf, M, tvt, Pt, h, active, bound, series_slot, uniform_index,
                      groups, poincare, records, peaks, series, status, acc, qd)
    _unload_tile(t0, L, y, ybuf, M)


@kernel_body(inline=True)
def _close_period(t0, L, kept, ybuf, M, tvt, Pt, h, active, bound, series_slot, uniform_index, groups,
                  poincare, records, peaks, series, status, acc, qd):
    # After every period of a tile, whatever the solver that stepped it: freeze the lanes that left
    # the bound, then (kept periods) the records, the Poincare sample and the series samples.
    N = uniform_index.shape[0]
    for lane in range(L):
        if not active[lane]:
            continue
        finite = True
        for i in range(_N_STATE):
            if not np.abs(ybuf[M, i, lane]) <= bound:
                finite = False
        if not finite:
            status[t0 + lane] = 1
            active[lane] = False
            ybuf[M, :, lane] = 0.0
            h[:, :, lane] = 0.0
    if kept < 0:
        return
    _period_records(ybuf, tvt, Pt, h[0], h[2], active, t0, kept, groups, records, peaks, acc, qd)
    for lane in range(L):
        if not active[lane]:
            continue
        out = t0 + lane
        for i in range(_N_STATE):
            poincare[out, kept, i] = ybuf[M, i, lane]
        slot = series_slot[out]
        if slot >= 0:
            for j in range(N):
                for i in range(_N_STATE):
                    series[slot, kept * N + j, i] = ybuf[uniform_index[j, out], i, lane]


@kernel_body(inline=True)
def _unload_tile(t0, L, y, ybuf, M):
    for lane in range(L):
        for i in range(_N_STATE):
            y[i, t0 + lane] = ybuf[M, i, lane]


@kernel_body(inline=True)
def _load_tile(t0, y, P, tv, dt, status, ybuf, row, Pt, tvt, h, active):
    # Copy one tile's lanes into the kernel's tile buffers (the state into ybuf[row]) and return
    # how many real lanes it has. Lane innermost: contiguous reads of the caller's arrays; padding
    # lanes repeat the tile's last lane and, like lanes that diverged before, stay frozen: they
    # take zero-length steps, so the hot loop needs no branch.
    L = min(_TILE, y.shape[1] - t0)
    for lane in range(_TILE):
        active[lane] = lane < L and status[t0 + min(lane, L - 1)] == 0
    for lane in range(_TILE):
        src = t0 + min(lane, L - 1)
        for i in range(_N_STATE):
            ybuf[row, i, lane] = y[i, src]
        for i in range(_N_CONSTANTS):
            Pt[i, lane] = P[i, src]
    for m in range(dt.shape[0]):
        for s in range(3):
            for i in range(_N_TABLES):
                for lane in range(_TILE):
                    tvt[m, s, i, lane] = tv[m, s, i, t0 + min(lane, L - 1)]
        for lane in range(_TILE):
            step = dt[m, t0 + min(lane, L - 1)] if active[lane] else 0.0
            h[0, m, lane] = step
            h[1, m, lane] = step / 6.0
            h[2, m, lane] = 1.0 / step if step > 0.0 else 0.0
    return L


@_inline_jit
def _hermite_extremum(x0, v0, x1, v1, h):
    """Extremum of the cubic Hermite interpolant on one step where the rate changes sign.

    With ``s`` in [0, 1] the derivative ``dp/ds = a s^2 + b s + c`` has exactly one root there.
    """
    a = 6.0 * (x0 - x1) + 3.0 * h * (v0 + v1)
    b = 6.0 * (x1 - x0) - h * (4.0 * v0 + 2.0 * v1)
    c = h * v0
    if abs(a) <= 1e-14 * (abs(b) + abs(c)):
        s = -c / b
    else:
        disc = max(b * b - 4.0 * a * c, 0.0)
        q = -0.5 * (b + np.copysign(np.sqrt(disc), b))
        s = q / a
        if not (0.0 <= s <= 1.0) and q != 0.0:
            s = c / q
    s = min(max(s, 0.0), 1.0)
    s2 = s * s
    s3 = s2 * s
    return ((2.0 * s3 - 3.0 * s2 + 1.0) * x0 + (s3 - 2.0 * s2 + s) * h * v0
            + (3.0 * s2 - 2.0 * s3) * x1 + (s3 - s2) * h * v1)


#: columns of a record group (one per subject): the subject, how the kernel reads it (its kind),
#: the state, rate state, sign and clearance row it is read from, then the output column of each
#: reduction (-1: not recorded) and the local-maxima record index
SUBJECT, KIND, STATE, RATE, SIGN, ROW, MAX, MIN, FRACTION, ONSETS, SIGN_CHANGES, INTEGRAL, ONSET_RATE, PEAKS = range(14)
GROUP_COLUMNS = 14
#: the group column of each reduction of gearmodels.models.base.Record
REDUCTION_COLUMNS = {"max": MAX, "min": MIN, "local_maxima": PEAKS, "fraction": FRACTION, "onsets": ONSETS,
                     "sign_changes": SIGN_CHANGES, "integral": INTEGRAL, "onset_rate": ONSET_RATE}
#: subject kinds: a position (its rate the velocity state ``RATE``), a clearance gap
#: ``SIGN * y[STATE] - clearance`` of a position with the clearance a table or a constant row
#: ``ROW``, a model quantity and any other state (both read through the model's functions)
POSITION, TABLE_GAP, CONSTANT_GAP, QUANTITY, EVALUATED = range(5)


@_inline_jit
def _hermite_slope(q0, d0, q1, d1, h, s):
    """The rate (per unit tau) of the cubic Hermite interpolant of a step of length ``h`` at ``s``."""
    s2 = s * s
    return ((6.0 * s2 - 6.0 * s) * q0 + (3.0 * s2 - 4.0 * s + 1.0) * h * d0
            + (6.0 * s - 6.0 * s2) * q1 + (3.0 * s2 - 2.0 * s) * h * d1) / h


@_inline_jit
def _hermite_root(q0, d0, q1, d1, h):
    """The zero of the cubic Hermite interpolant on a step where ``q`` changes sign: the secant's,
    refined by two Newton steps on the cubic (kept inside the step)."""
    s = q0 / (q0 - q1)
    for _ in range(2):
        s2 = s * s
        s3 = s2 * s
        value = ((2.0 * s3 - 3.0 * s2 + 1.0) * q0 + (s3 - 2.0 * s2 + s) * h * d0
                 + (3.0 * s2 - 2.0 * s3) * q1 + (s3 - s2) * h * d1)
        slope = h * _hermite_slope(q0, d0, q1, d1, h, s)
        if slope != 0.0:
            s = min(max(s - value / slope, 0.0), 1.0)
    return s


#: rows of the per-lane record accumulators and of a step's subject values (one array each, so that
#: the vectoriser sees one written base pointer per loop: with one array per accumulator its
#: run-time alias checks between them exceed its budget and the lane loops stay scalar)
ACC_HI, ACC_LO, ACC_HI_AT, ACC_LO_AT, ACC_POSITIVE, ACC_ONSETS, ACC_ONSET_RATE, ACC_CHANGES, ACC_AREA, ACC_PERIOD = range(10)
Q0, D0, Q1, D1 = range(4)


@kernel_body(inline=True)
def _record_scratch():
    """The record accumulators ``(10, _TILE)`` and a step's subject values ``(4, _TILE)``."""
    return np.empty((10, _TILE)), np.empty((4, _TILE))


@kernel_body(inline=True)
def _period_records(ybuf, tvt, Pt, dt, per_step, active, t0, kept, groups, records, peaks, acc, qd):
    """Every declared per-period record of one tile's active lanes (output lane ``t0 + lane``), from
    the states at the period's step nodes: per subject (a state, a model quantity or a clearance
    gap, with its rate) its maximum and minimum and local maxima (refined by the cubic Hermite
    extremum where the rate changes sign), the fraction of the period it is positive, its upward
    zero crossings, its largest rate at them and its sign changes (crossing times from the Hermite
    root) and its integral (Hermite quadrature).

    Positions and gaps are read straight from the step buffer, with their rates. A quantity's rate
    costs a right-hand side and two more evaluations of the quantity, so unless an integral or local
    maxima need it at every node it is taken only where a step is refined: on the steps with a
    crossing, and on the three steps around the period's node extremes.
    Lanes are innermost so that the step buffer streams through the cache once; the scalar pass
    over a step runs only when some lane's subject or rate changes sign on it.
    """
    M = dt.shape[0]
    n_peaks = peaks.shape[3]
    found = np.zeros(_TILE, dtype=np.int64)
    for g in range(groups.shape[0]):
        kind = groups[g, KIND]
        extremes = groups[g, MAX] >= 0 or groups[g, MIN] >= 0 or groups[g, PEAKS] >= 0
        crossings = (groups[g, FRACTION] >= 0 or groups[g, ONSETS] >= 0 or groups[g, SIGN_CHANGES] >= 0
                     or groups[g, ONSET_RATE] >= 0)
        peak_record = groups[g, PEAKS]
        rated = kind != QUANTITY or groups[g, INTEGRAL] >= 0 or peak_record >= 0
        rated_extremes = extremes and rated
        for lane in range(_TILE):
            acc[ACC_HI, lane], acc[ACC_LO, lane] = -np.inf, np.inf
            found[lane] = 0
        acc[ACC_HI_AT:, :] = 0.0
        for m in range(M):
            _read_subject(ybuf, tvt, Pt, per_step, m, groups[g], rated, qd)
            # every accumulator, needed or not, updated without a branch: the loop vectorises
            turns = 0
            for lane in range(_TILE):
                step = dt[m, lane]
                q0, d0, q1, d1 = qd[Q0, lane], qd[D0, lane], qd[Q1, lane], qd[D1, lane]
                top, bottom = max(q0, q1), min(q0, q1)
                acc[ACC_HI_AT, lane] = m if top > acc[ACC_HI, lane] else acc[ACC_HI_AT, lane]
                acc[ACC_LO_AT, lane] = m if bottom < acc[ACC_LO, lane] else acc[ACC_LO_AT, lane]
                acc[ACC_HI, lane] = max(acc[ACC_HI, lane], top)
                acc[ACC_LO, lane] = min(acc[ACC_LO, lane], bottom)
                acc[ACC_POSITIVE, lane] += step if (q0 > 0.0) & (q1 > 0.0) else 0.0
                acc[ACC_AREA, lane] += step * (0.5 * (q0 + q1) + step * (d0 - d1) / 12.0)
                acc[ACC_PERIOD, lane] += step
                turns += (step > 0.0) & ((crossings & ((q0 > 0.0) != (q1 > 0.0)))
                                         | (rated_extremes & ((d0 > 0.0) != (d1 > 0.0))))
            if turns == 0:
                continue
            for lane in range(_TILE):
                step = dt[m, lane]
                if step <= 0.0:
                    continue
                q0, d0, q1, d1 = qd[Q0, lane], qd[D0, lane], qd[Q1, lane], qd[D1, lane]
                if rated_extremes and (d0 > 0.0) != (d1 > 0.0):
                    turning = _hermite_extremum(q0, d0, q1, d1, step)
                    if d0 > 0.0:
                        acc[ACC_HI, lane] = max(acc[ACC_HI, lane], turning)
                        if peak_record >= 0 and found[lane] < n_peaks:
                            peaks[t0 + lane, kept, peak_record, found[lane]] = turning
                            found[lane] += 1
                    else:
                        acc[ACC_LO, lane] = min(acc[ACC_LO, lane], turning)
                if crossings and (q0 > 0.0) != (q1 > 0.0):
                    if not rated:
                        q0, d0, q1, d1 = _evaluated_step(ybuf, Pt, tvt, m, lane, step, groups[g, SUBJECT])
                    s = _hermite_root(q0, d0, q1, d1, step)
                    acc[ACC_POSITIVE, lane] += step * (s if q0 > 0.0 else 1.0 - s)
                    acc[ACC_CHANGES, lane] += 1.0
                    if q0 <= 0.0:
                        acc[ACC_ONSETS, lane] += 1.0
                        acc[ACC_ONSET_RATE, lane] = max(acc[ACC_ONSET_RATE, lane], _hermite_slope(q0, d0, q1, d1, step, s))
        if extremes and not rated:
            for lane in range(_TILE):
                _refine_node_extremes(ybuf, Pt, tvt, dt, lane, groups[g, SUBJECT], acc)
        for lane in range(_TILE):
            if not active[lane]:
                continue
            out = t0 + lane
            for column, value in ((groups[g, MAX], acc[ACC_HI, lane]), (groups[g, MIN], acc[ACC_LO, lane]),
                                  (groups[g, FRACTION], acc[ACC_POSITIVE, lane] / acc[ACC_PERIOD, lane]),
                                  (groups[g, ONSETS], acc[ACC_ONSETS, lane]), (groups[g, SIGN_CHANGES], acc[ACC_CHANGES, lane]),
                                  (groups[g, INTEGRAL], acc[ACC_AREA, lane]), (groups[g, ONSET_RATE], acc[ACC_ONSET_RATE, lane])):
                if column >= 0:
                    records[out, kept, column] = value


@kernel_body(inline=True)
def _refine_node_extremes(ybuf, Pt, tvt, dt, lane, subject, acc):
    """An evaluated subject's extremes refined where its rate turns on the three steps around the
    step of each node extreme (the true extreme lies on one of them)."""
    M = dt.shape[0]
    hi_at, lo_at = int(acc[ACC_HI_AT, lane]), int(acc[ACC_LO_AT, lane])
    for m in range(max(min(hi_at, lo_at) - 1, 0), min(max(hi_at, lo_at) + 2, M)):
        near_hi, near_lo = abs(m - hi_at) <= 1, abs(m - lo_at) <= 1
        step = dt[m, lane]
        if step <= 0.0 or not (near_hi or near_lo):
            continue
        q0, d0, q1, d1 = _evaluated_step(ybuf, Pt, tvt, m, lane, step, subject)
        if near_hi and d0 > 0.0 and d1 <= 0.0:
            acc[ACC_HI, lane] = max(acc[ACC_HI, lane], _hermite_extremum(q0, d0, q1, d1, step))
        if near_lo and d0 < 0.0 and d1 >= 0.0:
            acc[ACC_LO, lane] = min(acc[ACC_LO, lane], _hermite_extremum(q0, d0, q1, d1, step))


@kernel_body(inline=True)
def _read_subject(ybuf, tvt, Pt, per_step, m, group, rated, qd):
    """A record subject and its rate at both ends of step ``m`` into ``qd``, one lane loop per kind
    so that each stays branch-free (and vectorises)."""
    kind, state, rate, row = group[KIND], group[STATE], group[RATE], group[ROW]
    sign = float(group[SIGN])
    if kind == POSITION:
        for lane in range(_TILE):
            qd[Q0, lane], qd[D0, lane] = ybuf[m, state, lane], ybuf[m, rate, lane]
            qd[Q1, lane], qd[D1, lane] = ybuf[m + 1, state, lane], ybuf[m + 1, rate, lane]
    elif kind == TABLE_GAP:
        for lane in range(_TILE):
            # the clearance's rate from the quadratic through its three stage values
            a, b, c = tvt[m, 0, row, lane], tvt[m, 1, row, lane], tvt[m, 2, row, lane]
            qd[Q0, lane] = sign * ybuf[m, state, lane] - a
            qd[D0, lane] = sign * ybuf[m, rate, lane] - (4.0 * b - 3.0 * a - c) * per_step[m, lane]
            qd[Q1, lane] = sign * ybuf[m + 1, state, lane] - c
            qd[D1, lane] = sign * ybuf[m + 1, rate, lane] - (a - 4.0 * b + 3.0 * c) * per_step[m, lane]
    elif kind == CONSTANT_GAP:
        for lane in range(_TILE):
            qd[Q0, lane] = sign * ybuf[m, state, lane] - Pt[row, lane]
            qd[D0, lane] = sign * ybuf[m, rate, lane]
            qd[Q1, lane] = sign * ybuf[m + 1, state, lane] - Pt[row, lane]
            qd[D1, lane] = sign * ybuf[m + 1, rate, lane]
    elif kind == QUANTITY and not rated:
        for lane in range(_TILE):
            par = _load_constants(Pt, lane)
            qd[Q0, lane] = _quantity(_load_state(ybuf, m, lane), par, _load_tables(tvt, m, 0, lane), row)
            qd[Q1, lane] = _quantity(_load_state(ybuf, m + 1, lane), par, _load_tables(tvt, m, 2, lane), row)
            qd[D0, lane] = qd[D1, lane] = 0.0
    else:
        subject = group[SUBJECT]
        for lane in range(_TILE):
            step = 1.0 / per_step[m, lane] if per_step[m, lane] > 0.0 else 0.0
            par = _load_constants(Pt, lane)
            start, mid, end = _load_tables(tvt, m, 0, lane), _load_tables(tvt, m, 1, lane), _load_tables(
                tvt, m, 2, lane)
            qd[Q0, lane], qd[D0, lane] = _subject(_load_state(ybuf, m, lane), par, start, mid, end, 0.0, step,
                                                  subject, rated)
            qd[Q1, lane], qd[D1, lane] = _subject(_load_state(ybuf, m + 1, lane), par, start, mid, end, 1.0, step,
                                                  subject, rated)


@kernel_body(inline=True)
def _evaluated_step(ybuf, Pt, tvt, m, lane, step, subject):
    """An evaluated subject and its rate at both ends of step ``m`` of one lane: ``q0, d0, q1, d1``."""
    par = _load_constants(Pt, lane)
    start, mid, end = _load_tables(tvt, m, 0, lane), _load_tables(tvt, m, 1, lane), _load_tables(tvt, m, 2, lane)
    q0, d0 = _subject(_load_state(ybuf, m, lane), par, start, mid, end, 0.0, step, subject, True)
    q1, d1 = _subject(_load_state(ybuf, m + 1, lane), par, start, mid, end, 1.0, step, subject, True)
    return q0, d0, q1, d1
