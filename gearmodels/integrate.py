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
is inlined and numba's on-disk cache is keyed on the model's file. numba would not notice an edit
of this module there, so the kernel's function names carry a hash of this file's source.

Speed comes from LLVM vectorising the loop over lanes (4 lanes per AVX2 instruction): lanes are
innermost, each lane's whole RK4 step is straight-line scalar code on tuples, and the kernel works
on tile-local copies whose widths are compile-time constants. The kernel is compiled with
``fastmath={"contract"}`` only, which fuses multiply-adds (results differ from unfused arithmetic
in the last bits; chaotic lanes amplify that like any rounding change) but keeps NaN and infinity
semantics, on which the divergence test relies.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from gearmodels.params import ParameterError

_inline_jit = numba.njit(cache=True, nogil=True, inline="always")

#: status codes stored per lane
STATUS_OK = 0
STATUS_DIVERGED = 1

_CHUNK = 256  # lanes per call of the kernel
_TILE = 32  # lanes per tile, its tables and step buffer stay in L2 (16: no faster, 64: slower)

_KERNEL_SOURCE = """
@_nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def advance_TAG(y, P, tv, dt, n_transient, n_kept, bound, obs, rate,
                series_slot, uniform_index, poincare, x_max, x_min, local_maxima, series, status):
    M = dt.shape[0]
    # Tile-local copies, always _TILE lanes wide: with compile-time strides and trip count LLVM
    # vectorises the lane loop (with a runtime width it runs about half as fast). Allocated once
    # per call: per tile, allocator behaviour (e.g. a Dask worker's MALLOC_TRIM_THRESHOLD_) showed
    # up as a 15 % slow-down.
    ybuf = _np.empty((M + 1, _N_STATE, _TILE))
    Pt = _np.empty((_N_CONSTANTS, _TILE))
    tvt = _np.empty((M, 3, _N_TABLES, _TILE))
    # full and sixth step: a vector division per lane-step costs more than an rhs call
    h = _np.empty((2, M, _TILE))
    active = _np.zeros(_TILE, dtype=_np.bool_)
    for t0 in range(0, y.shape[1], _TILE):
        _advance_tile_TAG(t0, y, P, tv, dt, n_transient, n_kept, bound, obs, rate, series_slot,
                          uniform_index, poincare, x_max, x_min, local_maxima, series, status,
                          ybuf, Pt, tvt, h, active)


@_nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, inline="always")
def _advance_tile_TAG(t0, y, P, tv, dt, n_transient, n_kept, bound, obs, rate, series_slot,
                      uniform_index, poincare, x_max, x_min, local_maxima, series, status,
                      ybuf, Pt, tvt, h, active):
    M = dt.shape[0]
    N = uniform_index.shape[0]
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
        kept = p - n_transient
        for lane in range(L):
            if not active[lane]:
                continue
            finite = True
            for i in range(_N_STATE):
                if not _np.abs(ybuf[M, i, lane]) <= bound:
                    finite = False
            if not finite:
                status[t0 + lane] = 1
                active[lane] = False
                ybuf[M, :, lane] = 0.0
                h[:, :, lane] = 0.0
        if kept < 0:
            continue
        _period_extremes(ybuf, h[0], active, t0, obs, rate, kept, x_max, x_min, local_maxima)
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
    for lane in range(L):
        for i in range(_N_STATE):
            y[i, t0 + lane] = ybuf[M, i, lane]
"""


def _tuple_helpers(n_state: int, n_constants: int, n_tables: int) -> str:
    """Source of the kernel's per-lane tuple loads, stores and RK4 combinations.

    Unrolled per component, so the lane loop body is straight-line scalar code.
    """
    def tup(fmt, n):
        return "(" + "".join(fmt.format(i=i) + ", " for i in range(n)) + ")"

    store = "\n".join(f"    a[m, {i}, lane] = y[{i}] + h6 * (k1[{i}] + 2.0 * (k2[{i}] + k3[{i}])"
                      f" + k4[{i}])" for i in range(n_state))
    return f"""
@_inline
def _load_state(a, m, lane):
    return {tup("a[m, {i}, lane]", n_state)}


@_inline
def _load_constants(a, lane):
    return {tup("a[{i}, lane]", n_constants)}


@_inline
def _load_tables(a, m, s, lane):
    return {tup("a[m, s, {i}, lane]", n_tables)}


@_inline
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
    return L


@_inline
def _axpy(y, a, k):
    return {tup("y[{i}] + a * k[{i}]", n_state)}


@_inline
def _store_rk4(a, m, lane, y, h6, k1, k2, k3, k4):
{store}
"""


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
def _period_extremes(ybuf, dt, active, t0, obs, rate, kept, x_max, x_min, local_maxima):
    """Per-period max/min of the observable and its local maxima, refined between step nodes,
    for the active lanes of one tile (output lane ``t0 + lane``).

    Lanes are innermost so that the step buffer streams through the cache once.
    """
    n_lanes = active.shape[0]
    max_peaks = local_maxima.shape[2]
    hi = ybuf[0, obs].copy()
    lo = hi.copy()
    found = np.zeros(n_lanes, dtype=np.int64)
    for m in range(dt.shape[0]):
        # a vectorised pass over the tile, and a scalar one only where some rate changes sign;
        # frozen lanes take zero-length steps, so the rate test skips them
        turns = 0
        for lane in range(n_lanes):
            x1 = ybuf[m + 1, obs, lane]
            hi[lane] = max(hi[lane], x1)
            lo[lane] = min(lo[lane], x1)
            v0 = ybuf[m, rate, lane]
            v1 = ybuf[m + 1, rate, lane]
            turns += (dt[m, lane] > 0.0) & ((v0 > 0.0) != (v1 > 0.0))
        if turns == 0:
            continue
        for lane in range(n_lanes):
            v0 = ybuf[m, rate, lane]
            v1 = ybuf[m + 1, rate, lane]
            h = dt[m, lane]
            if h > 0.0 and (v0 > 0.0) != (v1 > 0.0):
                xe = _hermite_extremum(ybuf[m, obs, lane], v0, ybuf[m + 1, obs, lane], v1, h)
                if v0 > 0.0:
                    hi[lane] = max(hi[lane], xe)
                    if found[lane] < max_peaks:
                        local_maxima[t0 + lane, kept, found[lane]] = xe
                        found[lane] += 1
                else:
                    lo[lane] = min(lo[lane], xe)
    for lane in range(n_lanes):
        if active[lane]:
            x_max[t0 + lane, kept] = hi[lane]
            x_min[t0 + lane, kept] = lo[lane]


def build_kernel(namespace: dict, n_state: int, n_constants: int, n_tables: int):
    """Compile the RK4 lane kernel into a model module's namespace and return it.

    ``namespace`` must be the module's ``globals()`` and define ``rhs(y, p, c) -> dy``, a numba
    function of one lane on tuples of floats whose lengths are these compile-time constants:
    the state ``y`` (``n_state``), the lane's constant parameters ``p`` (``n_constants``, the
    rows of the model's ``constants``) and its time-varying values ``c`` (``n_tables``, the rows
    of the model's ``tables`` at the current RK4 stage). It returns the ``n_state`` derivatives
    as a tuple. Declare it ``inline="always"``, unpack or index the tuples with constants, and
    keep it branch-free (min/max and simple conditional expressions become selects): the
    kernel's lane loop only vectorises if the inlined ``rhs`` is straight-line code.
    """
    namespace.update(_nb=numba, _np=np, _inline=_inline_jit, _period_extremes=_period_extremes,
                     _TILE=_TILE, _N_STATE=n_state, _N_CONSTANTS=n_constants, _N_TABLES=n_tables)
    tag = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]
    source = (_tuple_helpers(n_state, n_constants, n_tables)
              + _KERNEL_SOURCE.replace("_TAG", "_" + tag))
    exec(compile(source, namespace["__file__"], "exec"), namespace)
    return namespace["advance_" + tag]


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

    @classmethod
    def empty(cls, n_lanes: int, n_state: int, settings: RK4Settings, n_series: int,
              status: np.ndarray | None = None) -> "Response":
        """NaN records (the value of periods never reached) for ``n_lanes`` lanes."""
        kept = settings.kept_periods
        return cls(
            poincare=np.full((n_lanes, kept, n_state), np.nan),
            x_max=np.full((n_lanes, kept), np.nan),
            x_min=np.full((n_lanes, kept), np.nan),
            local_maxima=np.full((n_lanes, kept, settings.max_local_maxima), np.nan),
            series=np.full((n_series, kept * settings.steps_per_period, n_state), np.nan),
            status=np.zeros(n_lanes, dtype=np.int8) if status is None else status,
        )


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


#: ``|lambda| h`` inside RK4's stability region in every direction of the left half-plane: the
#: boundary lies at 2.785 on the real axis and 2.828 on the imaginary one, but dips to 2.62 in
#: between (moderately damped modes), so the check uses the smallest radius
RK4_STABILITY_LIMIT = 2.6

#: steps per period ``2 pi / |lambda|`` of the fastest mode that every lane must take: a stable
#: step can still be far too long. At ``n`` steps per period RK4 gives an undamped mode an
#: artificial damping ratio ``68 / n^5`` and lowers its frequency by ``(2 pi / n)^4 / 120``: at 6
#: that is 0.009 (5 % of the amplitude per period) and 1 %, where the stability limit (2.4 steps)
#: loses 70 % per period. Measured on the rectangular wave, whose jumps excite the mode every
#: cycle, the recorded maxima are within 0.4 % of the response span at 5-8 steps, 1.2 % at 4 and
#: 5 % at 3 (docs/models.md, "Step check"); a stricter limit would refuse low frequencies that are
#: accurate (seed003_frequency_damping at Omega = 0.05 gives its bearing mode 7.5 steps and agrees
#: with 8192 steps to 1e-7)
STEPS_PER_FASTEST_PERIOD = 6

#: the largest ``|lambda| h`` a study's step may have: the stricter of the two limits
ACCURACY_LIMIT = min(RK4_STABILITY_LIMIT, 2.0 * np.pi / STEPS_PER_FASTEST_PERIOD)


def steps_needed(model, lanes: dict, limit: float) -> tuple[np.ndarray, np.ndarray]:
    """Per lane, the smallest ``steps_per_period`` with ``|lambda| h <= limit`` on the model's fastest
    mode, and that mode's ``|lambda|`` (``model.fastest_rate``)."""
    rate = np.asarray(model.fastest_rate(lanes), dtype=float)
    # a forcing period lasts 2 pi / Omega in tau; the slack keeps an exact fit allowed despite rounding
    needed = np.ceil(2.0 * np.pi * rate / (limit * lanes[model.frequency]) * (1.0 - 1e-12))
    return needed.astype(np.int64), rate


def step_refusal(model, steps_per_period: int, needed: int, omega: float, rate: float, limit: float,
                 where: str = "", setting: str = "solver.steps_per_period") -> str:
    """The one-line refusal of a step count below ``needed`` at the frequency ``omega``; ``setting``
    names the step count where it was set."""
    reason = ("RK4's stability limit" if limit >= RK4_STABILITY_LIMIT else
              f"{STEPS_PER_FASTEST_PERIOD} steps per period 2 pi/|lambda| for accuracy; "
              f"RK4 is unstable beyond {RK4_STABILITY_LIMIT}")
    return (f"{setting} = {steps_per_period} is too small for model {model.name} at "
            f"{model.frequency} = {omega:g}{where}: its fastest mode (|lambda| = {rate:.4g}) needs "
            f"|lambda| h <= {limit:.3g} ({reason}): allowed steps_per_period >= {needed} "
            f"(or a higher {model.frequency})")


def check_step_size(model, lanes: dict, steps_per_period: int, limit: float = RK4_STABILITY_LIMIT,
                    setting: str = "solver.steps_per_period") -> None:
    """Refuse a step count beyond ``limit`` on the model's fastest mode in some lane (the refusal
    names the step count ``setting``).

    A stiff mode (a stiff support, a low forcing frequency with a fixed number of steps per
    forcing period) makes an explicit step blow up, or damp the mode away, long before the
    forced response looks under-resolved. Direct use of the integrator is held to the stability
    limit only; studies (``pipeline.plan``) to :data:`ACCURACY_LIMIT`.
    """
    needed, rate = steps_needed(model, lanes, limit)
    if np.any(needed > steps_per_period):
        lane = int(needed.argmax())
        raise ParameterError(step_refusal(model, steps_per_period, int(needed[lane]),
                                          float(lanes[model.frequency][lane]), float(rate[lane]), limit,
                                          setting=setting))


def series_outputs(model, params: dict, series: np.ndarray, steps_per_period: int) -> np.ndarray:
    """The model's outputs at every sample of a :attr:`Response.series`, ``(n_series, n_samples, n_output)``
    in the order of ``model.outputs``.

    ``params`` holds the parameters of the series lanes only, as :func:`integrate_lanes` takes them;
    sample ``k`` lies at the mesh phase ``(k mod N) / N`` (cycles), ``N = steps_per_period``.
    """
    n_series, n_samples, _ = series.shape
    lanes = model.lane_arrays(model.with_lanes(params, n_series))
    phase = np.broadcast_to((np.arange(n_samples) % steps_per_period / steps_per_period)[:, None],
                            (n_samples, n_series))
    values = model.output_values(lanes, series.transpose(2, 1, 0), phase)
    return np.stack([values[o.name] for o in model.outputs], axis=-1).transpose(1, 0, 2)


@dataclass
class LaneChunk:
    """The kernel's inputs for the lanes ``start:stop`` (see :func:`build_kernel`)."""

    start: int
    stop: int
    constants: np.ndarray  # (n_p, l)
    tables: np.ndarray  # (M, 3, n_tv, l)
    dt: np.ndarray  # (M, l), step lengths in tau
    uniform_index: np.ndarray  # (N, l), the node of each uniform sample


@dataclass
class PreparedLanes:
    """Lanes of one model with their step nodes and tables, built once by :func:`prepare_lanes` and
    advanced by any number of kernel calls (:func:`advance_lanes`, ``gearmodels.analysis.lyapunov``)."""

    model: object
    lanes: dict
    steps_per_period: int
    chunks: list

    @property
    def n_lanes(self) -> int:
        return self.lanes[self.model.frequency].shape[0]

    def initial_states(self, initial_state) -> np.ndarray:
        """``initial_state`` (``(n_state,)`` or ``(n_state, L)``) as a writable ``(n_state, L)`` array."""
        n_state = len(self.model.states)
        return np.array(np.broadcast_to(np.asarray(initial_state, dtype=float).reshape(n_state, -1),
                                        (n_state, self.n_lanes)))


def prepare_lanes(model, params: dict, steps_per_period: int) -> PreparedLanes:
    """Check the step against the model's fastest mode and tabulate every chunk of lanes.

    ``params`` maps every model parameter to a scalar, a list (harmonics) or an array over lanes
    (checked beforehand, see ``Model.validate``; ``Model.lane_arrays`` broadcasts them).
    """
    lanes = model.lane_arrays(params)
    check_step_size(model, lanes, steps_per_period)
    n_lanes = lanes[model.frequency].shape[0]
    chunks = []
    # chunks of lanes bound the tables' memory and keep their NumPy temporaries in cache
    for a in range(0, n_lanes, _CHUNK):
        b = min(a + _CHUNK, n_lanes)
        chunk = {name: value[..., a:b] for name, value in lanes.items()}
        nodes, uniform_index = step_nodes(steps_per_period, model.switching_phases(chunk))
        start, end = nodes[:-1], nodes[1:]
        dt = (end - start) * (2.0 * np.pi / chunk[model.frequency])
        stages = np.stack([start, 0.5 * (start + end), end], axis=1)  # (M, 3, L)
        chunks.append(LaneChunk(a, b, np.ascontiguousarray(model.constants(chunk), dtype=float),
                                np.ascontiguousarray(model.tables(chunk, stages, start, end)),
                                np.ascontiguousarray(dt), np.ascontiguousarray(uniform_index)))
    return PreparedLanes(model, lanes, steps_per_period, chunks)


def advance_lanes(prepared: PreparedLanes, y: np.ndarray, settings: RK4Settings, series_lanes=(),
                  status: np.ndarray | None = None) -> Response:
    """Integrate the prepared lanes from the states ``y`` ``(n_state, L)``, which end as the final
    states, and collect their per-period records.

    ``status`` (``(L,)`` int8, updated in place) carries divergence over successive calls: a lane
    that diverged before stays frozen. ``settings.steps_per_period`` must be the prepared one.
    """
    if settings.steps_per_period != prepared.steps_per_period:
        raise ValueError(f"steps_per_period {settings.steps_per_period} differs from the prepared "
                         f"{prepared.steps_per_period}")
    model = prepared.model
    n_lanes, n_state = prepared.n_lanes, len(model.states)
    kept = settings.kept_periods
    series_slot = np.full(n_lanes, -1, dtype=np.int64)
    series_slot[np.asarray(series_lanes, dtype=np.int64)] = np.arange(len(series_lanes))
    out = Response.empty(n_lanes, n_state, settings, len(series_lanes), status)
    for c in prepared.chunks:
        a, b = c.start, c.stop
        y_chunk = np.ascontiguousarray(y[:, a:b])
        model.kernel(y_chunk, c.constants, c.tables, c.dt,
                     settings.transient_periods, kept, float(settings.divergence_bound),
                     model.observable, model.rate, series_slot[a:b], c.uniform_index,
                     out.poincare[a:b], out.x_max[a:b], out.x_min[a:b], out.local_maxima[a:b],
                     out.series, out.status[a:b])
        y[:, a:b] = y_chunk
    return out


def integrate_lanes(model, params: dict, settings: RK4Settings, initial_state: np.ndarray,
                    series_lanes=()) -> Response:
    """Integrate ``model`` for every lane of ``params`` and collect its per-period records.

    ``params`` as :func:`prepare_lanes` takes them; ``initial_state`` has shape ``(n_state,)`` or
    ``(n_state, L)``. ``series_lanes`` lists the lanes whose full time series is kept.
    """
    prepared = prepare_lanes(model, params, settings.steps_per_period)
    return advance_lanes(prepared, prepared.initial_states(initial_state), settings, series_lanes)
