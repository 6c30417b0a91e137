"""Fixed-step RK4 over many parameter points ("lanes") at once, in compiled code.

Every lane takes the same number of steps per forcing period, so a step index names the same mesh
phase in every lane whatever its frequency. Time-varying coefficients (stiffness, forcing) are
therefore tabulated once per step and stage in NumPy, and the compiled loop does arithmetic only.

Step nodes are the uniform grid ``j / N`` plus every switching phase of the model's time-varying
coefficients (e.g. the rectangular stiffness wave's contact-ratio instant), so no RK4 step straddles
a jump in time. Lanes with fewer switching phases than others pad with zero-length steps, which
leave the state unchanged; this keeps the step count uniform across lanes.

The compiled kernel is generic over the model. numba neither inlines nor caches a right-hand side
passed as an argument (the dispatcher's type differs per process), so :func:`build_kernel` compiles
the kernel source into the model module's own namespace, where ``rhs`` is a plain global: the call
is inlined and numba's on-disk cache is keyed on the model's file.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

_inline_jit = numba.njit(cache=True, nogil=True, inline="always")

#: status codes stored per lane
STATUS_OK = 0
STATUS_DIVERGED = 1

_TILE = 64  # lanes per cache tile of the compiled kernel

_KERNEL_SOURCE = '''
@_nb.njit(cache=True, nogil=True, error_model="numpy")
def advance(y, P, tv, dt, n_transient, n_kept, bound, obs, rate,
            series_slot, uniform_index, poincare, x_max, x_min, local_maxima, series, status):
    # tiles of lanes small enough that the stage arrays stay in L1 cache
    n_lanes = y.shape[1]
    for t0 in range(0, n_lanes, _TILE):
        t1 = min(t0 + _TILE, n_lanes)
        y_tile = _np.ascontiguousarray(y[:, t0:t1])
        _advance_tile(y_tile, _np.ascontiguousarray(P[:, t0:t1]),
                      _np.ascontiguousarray(tv[:, :, :, t0:t1]), _np.ascontiguousarray(dt[:, t0:t1]),
                      n_transient, n_kept, bound, obs, rate, series_slot[t0:t1],
                      _np.ascontiguousarray(uniform_index[:, t0:t1]), poincare[t0:t1],
                      x_max[t0:t1], x_min[t0:t1], local_maxima[t0:t1], series, status[t0:t1])
        y[:, t0:t1] = y_tile


@_nb.njit(cache=True, nogil=True, error_model="numpy")
def _advance_tile(y, P, tv, dt, n_transient, n_kept, bound, obs, rate,
                  series_slot, uniform_index, poincare, x_max, x_min, local_maxima, series, status):
    n, L = y.shape
    M = dt.shape[0]
    N = uniform_index.shape[0]
    max_peaks = local_maxima.shape[2]
    ybuf = _np.empty((M + 1, n, L))
    k1 = _np.empty((n, L))
    k2 = _np.empty((n, L))
    k3 = _np.empty((n, L))
    k4 = _np.empty((n, L))
    yt = _np.empty((n, L))
    yt2 = _np.empty((n, L))
    # a frozen lane takes zero-length steps: no branch in the hot loop
    active = _np.ones(L)
    for lane in range(L):
        if status[lane] != 0:
            active[lane] = 0.0
    for p in range(n_transient + n_kept):
        ybuf[0] = y
        for m in range(M):
            tv0 = tv[m, 0]
            tv1 = tv[m, 1]
            tv2 = tv[m, 2]
            h = dt[m]
            # one fused pass per stage; the state size is a compile-time constant, so the
            # inner loops unroll and the lane loop vectorises
            for lane in range(L):
                rhs(y, lane, P, tv0, k1)
                hh = 0.5 * active[lane] * h[lane]
                for i in range(_N_STATE):
                    yt[i, lane] = y[i, lane] + hh * k1[i, lane]
            for lane in range(L):
                rhs(yt, lane, P, tv1, k2)
                hh = 0.5 * active[lane] * h[lane]
                for i in range(_N_STATE):
                    yt2[i, lane] = y[i, lane] + hh * k2[i, lane]
            for lane in range(L):
                rhs(yt2, lane, P, tv1, k3)
                hh = active[lane] * h[lane]
                for i in range(_N_STATE):
                    yt[i, lane] = y[i, lane] + hh * k3[i, lane]
            for lane in range(L):
                rhs(yt, lane, P, tv2, k4)
                h6 = active[lane] * h[lane] / 6.0
                for i in range(_N_STATE):
                    y[i, lane] += h6 * (k1[i, lane] + 2.0 * (k2[i, lane] + k3[i, lane]) + k4[i, lane])
                    ybuf[m + 1, i, lane] = y[i, lane]
        kept = p - n_transient
        for lane in range(L):
            if active[lane] == 0.0:
                continue
            finite = True
            for i in range(n):
                if not _np.abs(y[i, lane]) <= bound:
                    finite = False
            if not finite:
                status[lane] = 1
                active[lane] = 0.0
                for i in range(n):
                    y[i, lane] = 0.0
                continue
            if kept < 0:
                continue
            for i in range(n):
                poincare[lane, kept, i] = y[i, lane]
            _period_extremes(ybuf, dt, lane, obs, rate, kept, x_max, x_min, local_maxima, max_peaks)
            slot = series_slot[lane]
            if slot >= 0:
                for j in range(N):
                    for i in range(n):
                        series[slot, kept * N + j, i] = ybuf[uniform_index[j, lane], i, lane]
'''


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


@_inline_jit
def _period_extremes(ybuf, dt, lane, obs, rate, kept, x_max, x_min, local_maxima, max_peaks):
    """Per-period max/min of the observable and its local maxima, refined between step nodes."""
    hi = ybuf[0, obs, lane]
    lo = hi
    found = 0
    for m in range(dt.shape[0]):
        x1 = ybuf[m + 1, obs, lane]
        hi = max(hi, x1)
        lo = min(lo, x1)
        v0 = ybuf[m, rate, lane]
        v1 = ybuf[m + 1, rate, lane]
        h = dt[m, lane]
        if h > 0.0 and (v0 > 0.0) != (v1 > 0.0):
            xe = _hermite_extremum(ybuf[m, obs, lane], v0, x1, v1, h)
            if v0 > 0.0:
                hi = max(hi, xe)
                if found < max_peaks:
                    local_maxima[lane, kept, found] = xe
                    found += 1
            else:
                lo = min(lo, xe)
    x_max[lane, kept] = hi
    x_min[lane, kept] = lo


def build_kernel(namespace: dict, n_state: int):
    """Compile the RK4 lane kernel into a model module's namespace and return it.

    ``namespace`` must be the module's ``globals()`` and define ``rhs(y, lane, P, tv, dy)``,
    a numba function writing ``dy[:, lane]`` from state ``y[:, lane]``, constant parameters
    ``P[:, lane]`` and tabulated time-varying values ``tv[:, lane]`` at the current stage.
    """
    namespace.update(_nb=numba, _np=np, _period_extremes=_period_extremes, _TILE=_TILE,
                     _N_STATE=n_state)
    exec(compile(_KERNEL_SOURCE, namespace["__file__"], "exec"), namespace)
    return namespace["advance"]


@dataclass(frozen=True)
class RK4Settings:
    """Fixed-step RK4 settings shared by every lane of one call."""

    steps_per_period: int = 256
    transient_periods: int = 300
    kept_periods: int = 100
    divergence_bound: float = 1e6
    max_local_maxima: int = 0


@dataclass
class Response:
    """Per-lane results of :func:`integrate_lanes` (lanes on the first axis).

    ``series`` holds the full state at the ``steps_per_period`` uniform samples of every kept
    period for the requested lanes only, at ``tau = (period + j / N) 2 pi / Omega`` counted from
    the end of the transient.
    """

    poincare: np.ndarray  # (L, kept, n_state)
    x_max: np.ndarray  # (L, kept)
    x_min: np.ndarray  # (L, kept)
    local_maxima: np.ndarray  # (L, kept, max_local_maxima), NaN-padded
    series: np.ndarray  # (n_series, kept * steps_per_period, n_state)
    status: np.ndarray  # (L,) int8


def step_nodes(steps_per_period: int, switch_phases: np.ndarray):
    """Step nodes in cycles, shape ``(M + 1, L)``, and the node index of each uniform sample.

    ``switch_phases`` has shape ``(S, L)``, NaN where a lane has fewer switches. Switches that
    fall on a uniform node, and NaN padding, become zero-length steps.
    """
    n_switch, n_lanes = switch_phases.shape
    uniform = np.arange(steps_per_period + 1, dtype=float) / steps_per_period
    padded = np.where(np.isfinite(switch_phases), np.clip(switch_phases, 0.0, 1.0), 1.0)
    nodes = np.sort(np.concatenate([np.repeat(uniform[:, None], n_lanes, axis=1), padded]), axis=0)
    sample = uniform[:-1]
    before = (padded[None, :, :] < sample[:, None, None]).sum(axis=1)
    uniform_index = (np.arange(steps_per_period)[:, None] + before).astype(np.int64)
    return nodes, uniform_index


def integrate_lanes(model, params: dict, settings: RK4Settings, initial_state: np.ndarray,
                    series_lanes=()) -> Response:
    """Integrate ``model`` for every lane of ``params`` and collect its per-period records.

    ``params`` maps every model parameter to a scalar, a list (harmonics) or an array over lanes
    (validated and resolved beforehand, see ``Model.resolve``). ``initial_state`` has shape
    ``(n_state,)`` or ``(n_state, L)``. ``series_lanes`` lists the lanes whose full time series
    is kept.
    """
    lanes = model.lane_arrays(params)
    n_lanes = lanes[model.frequency].shape[0]
    n_state = len(model.states)
    nodes, uniform_index = step_nodes(settings.steps_per_period, model.switching_phases(lanes))
    start, end = nodes[:-1], nodes[1:]
    dt = (end - start) * (2.0 * np.pi / lanes[model.frequency])
    stages = np.stack([start, 0.5 * (start + end), end], axis=1)  # (M, 3, L)
    tv = np.ascontiguousarray(model.tables(lanes, stages, start, end))
    P = np.ascontiguousarray(model.constants(lanes), dtype=float)

    y = np.array(np.broadcast_to(np.asarray(initial_state, dtype=float).reshape(n_state, -1),
                                 (n_state, n_lanes)))
    kept = settings.kept_periods
    series_slot = np.full(n_lanes, -1, dtype=np.int64)
    series_slot[np.asarray(series_lanes, dtype=np.int64)] = np.arange(len(series_lanes))
    out = Response(
        poincare=np.full((n_lanes, kept, n_state), np.nan),
        x_max=np.full((n_lanes, kept), np.nan),
        x_min=np.full((n_lanes, kept), np.nan),
        local_maxima=np.full((n_lanes, kept, settings.max_local_maxima), np.nan),
        series=np.full((len(series_lanes), kept * settings.steps_per_period, n_state), np.nan),
        status=np.zeros(n_lanes, dtype=np.int8),
    )
    model.kernel(y, P, tv, np.ascontiguousarray(dt), settings.transient_periods, kept,
                 float(settings.divergence_bound), model.observable, model.rate, series_slot,
                 np.ascontiguousarray(uniform_index), out.poincare, out.x_max, out.x_min,
                 out.local_maxima, out.series, out.status)
    return out
