"""Lyapunov exponents: Benettin's method with QR re-orthonormalisation on the tangent dynamics,
and Benettin's original two-trajectory method as a Jacobian-free cross-check.

The tangent kernel is the state kernel of :mod:`gearmodels.integrate` extended by ``n_state``
tangent vectors: every RK4 stage also evaluates the model's ``jacobian`` at the stage state and
advances the tangent vectors ``W`` by ``W' = J(y, tau) W`` with the same RK4 stage combination, on
the same step nodes, tables and lane tiles. This makes ``W`` the derivative of the discrete RK4 map
wherever the field is smooth over a step (for an explicit Runge-Kutta method the variational
scheme and the derivative of the scheme coincide). Every ``renormalize_every`` forcing periods the
columns of ``W`` are re-orthonormalised by modified Gram-Schmidt (``W = Q R``, ``W <- Q``) and,
after the transient, ``log R_ii`` is accumulated; the exponents are these sums over the averaging
time. Where the vector field itself jumps on a switching surface (``Model.field_jumps``, e.g.
damping only in contact) the tangent vectors also cross the surface through the saltation matrix
(see :func:`build_tangent_kernel`).

Exponents are per unit of dimensionless time tau; times the forcing period ``2 pi / Omega`` they
are per forcing period. Equations, settings and validation: docs/models.md, "Lyapunov exponents".
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from pathlib import Path

import numba
import numpy as np

from gearmodels import integrate
from gearmodels.integrate import RK4Settings, advance_lanes, prepare_lanes

_inline_jit = numba.njit(cache=True, nogil=True, inline="always")


@dataclass(frozen=True)
class LyapunovSettings:
    """Fixed-step RK4 and averaging settings of one Lyapunov computation (all lanes alike).

    The exponents average over ``averaging_periods`` forcing periods after ``transient_periods``;
    the tangent vectors (or the two trajectories' separation) are renormalised every
    ``renormalize_every`` periods, which must divide ``averaging_periods``.
    """

    steps_per_period: int = 256
    transient_periods: int = 300
    averaging_periods: int = 1000
    renormalize_every: int = 1
    divergence_bound: float = 1e6

    def __post_init__(self):
        if self.renormalize_every < 1:
            raise ValueError(f"renormalize_every = {self.renormalize_every}: allowed >= 1")
        if self.averaging_periods < 1 or self.averaging_periods % self.renormalize_every:
            raise ValueError(f"averaging_periods = {self.averaging_periods}: allowed a positive multiple "
                             f"of renormalize_every = {self.renormalize_every}")
        if self.transient_periods < 0:
            raise ValueError(f"transient_periods = {self.transient_periods}: allowed >= 0")


@dataclass
class LyapunovResult:
    """Per-lane Lyapunov exponents (lanes on the first axis), descending.

    ``spread`` is ``|exponent over the first half - exponent over the second half|`` of the
    averaging time, a convergence indicator. Lanes that diverged (``status`` 1) have NaN exponents.
    """

    exponents: np.ndarray  # (L, n) per unit tau
    per_period: np.ndarray  # (L, n) per forcing period: exponents * 2 pi / Omega
    spread: np.ndarray  # (L, n) per unit tau
    averaging_time: np.ndarray  # (L,) tau
    status: np.ndarray  # (L,) int8, integrate.STATUS_OK or STATUS_DIVERGED
    final_state: np.ndarray  # (L, n_state), at the end of the averaging


_TANGENT_SOURCE = """
@_nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def tangent_TAG(y, P, tv, dt, n_transient, n_averaging, every, bound, log_growth, status):
    M = dt.shape[0]
    # row 0: the state; row 1: the state at the start of the current step (crossing detection)
    ybuf = _np.empty((2, _N_STATE, _TILE))
    wbuf = _np.empty((_N_STATE * _N_STATE, _TILE))
    rlog = _np.empty((_N_STATE, _TILE))
    scratch = _np.empty(_TILE)
    Pt = _np.empty((_N_CONSTANTS, _TILE))
    tvt = _np.empty((M, 3, _N_TABLES, _TILE))
    h = _np.empty((2, M, _TILE))
    active = _np.zeros(_TILE, dtype=_np.bool_)
    for t0 in range(0, y.shape[1], _TILE):
        _tangent_tile_TAG(t0, y, P, tv, dt, n_transient, n_averaging, every, bound, log_growth,
                          status, ybuf, wbuf, rlog, scratch, Pt, tvt, h, active)


@_nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, inline="always")
def _tangent_tile_TAG(t0, y, P, tv, dt, n_transient, n_averaging, every, bound, log_growth,
                      status, ybuf, wbuf, rlog, scratch, Pt, tvt, h, active):
    M = dt.shape[0]
    L = _load_tile(t0, y, P, tv, dt, status, ybuf, 0, Pt, tvt, h, active)
    for k in range(_N_STATE * _N_STATE):
        for lane in range(_TILE):
            wbuf[k, lane] = 1.0 if k % (_N_STATE + 1) == 0 else 0.0
    for p in range(n_transient + n_averaging):
        for m in range(M):
            _STEP_START
            for lane in range(_TILE):
                step = h[0, m, lane]
                half = 0.5 * step
                par = _load_constants(Pt, lane)
                y0 = _load_state(ybuf, 0, lane)
                w0 = _load_tangent(wbuf, lane)
                start = _load_tables(tvt, m, 0, lane)
                mid = _load_tables(tvt, m, 1, lane)
                end = _load_tables(tvt, m, 2, lane)
                k1 = rhs(y0, par, start)
                K1 = _matmul(jacobian(y0, par, start), w0)
                y2 = _axpy(y0, half, k1)
                w2 = _axpy_tangent(w0, half, K1)
                k2 = rhs(y2, par, mid)
                K2 = _matmul(jacobian(y2, par, mid), w2)
                y3 = _axpy(y0, half, k2)
                w3 = _axpy_tangent(w0, half, K2)
                k3 = rhs(y3, par, mid)
                K3 = _matmul(jacobian(y3, par, mid), w3)
                y4 = _axpy(y0, step, k3)
                w4 = _axpy_tangent(w0, step, K3)
                k4 = rhs(y4, par, end)
                K4 = _matmul(jacobian(y4, par, end), w4)
                _store_rk4(ybuf, 0, lane, y0, h[1, m, lane], k1, k2, k3, k4)
                _store_tangent(wbuf, lane, w0, h[1, m, lane], K1, K2, K3, K4)
            _SALTATION_CALL
        for lane in range(L):
            if not active[lane]:
                continue
            finite = True
            for i in range(_N_STATE):
                if not _np.abs(ybuf[0, i, lane]) <= bound:
                    finite = False
            if not finite:
                status[t0 + lane] = 1
                active[lane] = False
                ybuf[:, :, lane] = 0.0
                h[:, :, lane] = 0.0
        since = p + 1 - n_transient
        if since == 0 or (p + 1) % every == 0 and since < 0 or since > 0 and since % every == 0:
            _orthonormalise(wbuf, rlog, scratch)
            if since > 0:
                part = 0 if 2 * since <= n_averaging else 1
                for lane in range(L):
                    if not active[lane]:
                        continue
                    for i in range(_N_STATE):
                        log_growth[t0 + lane, part, i] += rlog[i, lane]
    for lane in range(L):
        for i in range(_N_STATE):
            y[i, t0 + lane] = ybuf[0, i, lane]
"""

# Field jumps: after each step, lanes where a switching function changed sign get their tangent
# vectors multiplied by the saltation matrix of that crossing (a vectorised test, then a scalar
# pass only when some lane crossed).
_SALTATION_SOURCE = """
@_nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, inline="always")
def _saltation_TAG(ybuf, wbuf, Pt, tvt, h, m):
    crossings = 0
    for lane in range(_TILE):
        par = _load_constants(Pt, lane)
        before = switching(_load_state(ybuf, 1, lane), par, _load_tables(tvt, m, 0, lane))
        after = switching(_load_state(ybuf, 0, lane), par, _load_tables(tvt, m, 2, lane))
        for k in range(len(before)):
            crossings += (h[0, m, lane] > 0.0) & ((before[k] > 0.0) != (after[k] > 0.0))
    if crossings == 0:
        return
    for lane in range(_TILE):
        step = h[0, m, lane]
        if step == 0.0:
            continue
        par = _load_constants(Pt, lane)
        ya = _load_state(ybuf, 1, lane)
        yb = _load_state(ybuf, 0, lane)
        tables = (_load_tables(tvt, m, 0, lane), _load_tables(tvt, m, 1, lane),
                  _load_tables(tvt, m, 2, lane))
        before = switching(ya, par, tables[0])
        after = switching(yb, par, tables[2])
        for k in range(len(before)):
            if (before[k] > 0.0) != (after[k] > 0.0):
                S = _saltation_matrix(ya, yb, before[k] / (before[k] - after[k]), k, step, par, tables)
                W = _np.empty((_N_STATE, _N_STATE))
                for i in range(_N_STATE):
                    for j in range(_N_STATE):
                        W[i, j] = wbuf[i * _N_STATE + j, lane]
                for i in range(_N_STATE):
                    for j in range(_N_STATE):
                        total = 0.0
                        for q in range(_N_STATE):
                            total += S[i, q] * W[q, j]
                        wbuf[i * _N_STATE + j, lane] = total


@_nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _saltation_matrix(ya, yb, s, k, step, par, tables):
    # S = I + (f+ - f-) grad(g)^T / (grad(g) . f- + dg/dtau) at the crossing, located at the
    # fraction s of the step by a secant on g; the state there on the chord, the tables on the
    # quadratic through their three stage values
    n = _N_STATE
    yc = _np.empty(n)
    for i in range(n):
        yc[i] = ya[i] + s * (yb[i] - ya[i])
    crossing = _state_tuple(yc)
    c = _lagrange_tables(tables[0], tables[1], tables[2], s)
    g = switching(crossing, par, c)[k]
    grad = _np.empty(n)
    for j in range(n):
        d = 1e-6 * (1.0 + abs(yc[j]))
        grad[j] = (switching(_nudged(crossing, j, d), par, c)[k]
                   - switching(_nudged(crossing, j, -d), par, c)[k]) / (2.0 * d)
    ds = 1e-3
    dg_dtau = (switching(crossing, par, _lagrange_tables(tables[0], tables[1], tables[2], s + ds))[k]
               - switching(crossing, par, _lagrange_tables(tables[0], tables[1], tables[2], s - ds))[k]
               ) / (2.0 * ds * step)
    # the field on either side: at states just off the surface along its normal
    grad_sq = 0.0
    for j in range(n):
        grad_sq += grad[j] * grad[j]
    offset = 1e-9 * (1.0 + _np.abs(yc).max())
    side = 1.0 if switching(ya, par, tables[0])[k] > 0.0 else -1.0
    y_minus = yc + (side * offset - g) / grad_sq * grad
    y_plus = yc - (side * offset + g) / grad_sq * grad
    f_minus = _np.array(rhs(_state_tuple(y_minus), par, c))
    f_plus = _np.array(rhs(_state_tuple(y_plus), par, c))
    denominator = (grad * f_minus).sum() + dg_dtau
    S = _np.eye(n)
    for i in range(n):
        for j in range(n):
            S[i, j] += (f_plus[i] - f_minus[i]) * grad[j] / denominator
    # carried to the step end to first order, S_end = Phi S Phi^-1 ~ S + t (J S - S J), with the
    # Jacobian of the far side and t the rest of the step
    J = jacobian(yb, par, tables[2])
    rest = (1.0 - s) * step
    carried = S.copy()
    for i in range(n):
        for j in range(n):
            for q in range(n):
                carried[i, j] += rest * (J[i * n + q] * S[q, j] - S[i, q] * J[q * n + j])
    return carried
"""


def _tangent_helpers(n_state: int, n_tables: int) -> str:
    """Source of the tangent kernel's per-lane tuple helpers for ``n_state * n_state`` tangent
    entries (row-major, the columns are the tangent vectors), unrolled per component."""
    n, nn = n_state, n_state * n_state

    def tup(terms):
        return "(" + "".join(t + ", " for t in terms) + ")"

    product = [" + ".join(f"J[{i * n + q}] * W[{q * n + j}]" for q in range(n))
               for i in range(n) for j in range(n)]
    store = "\n".join(f"    a[{k}, lane] = w[{k}] + h6 * (k1[{k}] + 2.0 * (k2[{k}] + k3[{k}]) + k4[{k}])"
                      for k in range(nn))
    lagrange = [f"(1.0 - s) * (1.0 - 2.0 * s) * a[{i}] + 4.0 * s * (1.0 - s) * b[{i}]"
                f" + s * (2.0 * s - 1.0) * c[{i}]" for i in range(n_tables)]
    return f"""
@_inline
def _load_tangent(a, lane):
    return {tup(f"a[{k}, lane]" for k in range(nn))}


@_inline
def _matmul(J, W):
    return {tup(product)}


@_inline
def _axpy_tangent(w, a, k):
    return {tup(f"w[{k}] + a * k[{k}]" for k in range(nn))}


@_inline
def _store_tangent(a, lane, w, h6, k1, k2, k3, k4):
{store}


@_inline
def _state_tuple(a):
    return {tup(f"a[{i}]" for i in range(n))}


@_inline
def _nudged(y, j, d):
    return {tup(f"y[{i}] + (d if j == {i} else 0.0)" for i in range(n))}


@_inline
def _lagrange_tables(a, b, c, s):
    return {tup(lagrange)}
"""


@_inline_jit
def _orthonormalise(wbuf, rlog, scratch):
    """Modified Gram-Schmidt on the columns of every lane's tangent matrix (``wbuf[i * n + j]``
    row ``i``, column ``j``), in place: ``W = Q R``, ``W <- Q``, ``rlog[j] = log R_jj``."""
    n = rlog.shape[0]
    n_lanes = wbuf.shape[1]
    for j in range(n):
        for q in range(j):
            scratch[:] = 0.0
            for i in range(n):
                for lane in range(n_lanes):
                    scratch[lane] += wbuf[i * n + q, lane] * wbuf[i * n + j, lane]
            for i in range(n):
                for lane in range(n_lanes):
                    wbuf[i * n + j, lane] -= scratch[lane] * wbuf[i * n + q, lane]
        scratch[:] = 0.0
        for i in range(n):
            for lane in range(n_lanes):
                scratch[lane] += wbuf[i * n + j, lane] ** 2
        for lane in range(n_lanes):
            norm = np.sqrt(scratch[lane])
            rlog[j, lane] = np.log(norm)
            scratch[lane] = 1.0 / norm
        for i in range(n):
            for lane in range(n_lanes):
                wbuf[i * n + j, lane] *= scratch[lane]


_TANGENT_KERNELS: dict[str, object] = {}


def build_tangent_kernel(namespace: dict, field_jumps: bool = False):
    """Compile the tangent lane kernel into a model module's namespace and return it.

    ``namespace`` is the module's ``globals()``, after :func:`gearmodels.integrate.build_kernel`
    compiled the state kernel there (its tuple helpers and compile-time sizes are reused), with
    ``rhs`` and ``jacobian`` (and ``switching`` when ``field_jumps``) as plain globals, so numba
    inlines them and caches the kernel on the model's file, like the state kernel. The kernel's
    names carry a hash of this file and of the integrator's, which numba would not notice edits of.

    With ``field_jumps``, a step over which a switching function ``g`` changes sign multiplies the
    tangent vectors by the saltation matrix ``S = I + (f+ - f-) grad(g)^T / (grad(g) . f- +
    dg/dtau)`` at the crossing: located by a secant on ``g`` over the step, ``grad(g)`` and
    ``dg/dtau`` by central differences (the tables interpolated quadratically through their stage
    values), ``f-`` and ``f+`` the field just off the surface on either side, and carried to the
    step end as ``S + t (J S - S J)`` (``t`` the rest of the step), which keeps its error second
    order in the step.
    """
    n_state, n_tables = namespace["_N_STATE"], namespace["_N_TABLES"]
    tag = hashlib.sha256(Path(__file__).read_bytes() + Path(integrate.__file__).read_bytes()
                         + bytes([field_jumps])).hexdigest()[:16]
    namespace.update(_orthonormalise=_orthonormalise)
    source = _tangent_helpers(n_state, n_tables) + _TANGENT_SOURCE
    if field_jumps:
        source = source.replace("_STEP_START", "ybuf[1] = ybuf[0]").replace(
            "_SALTATION_CALL", "_saltation_TAG(ybuf, wbuf, Pt, tvt, h, m)")
    else:
        source = source.replace("_STEP_START", "pass").replace("_SALTATION_CALL", "pass")
    if field_jumps:
        source += _SALTATION_SOURCE
    source = source.replace("_TAG", "_" + tag)
    exec(compile(source, namespace["__file__"], "exec"), namespace)
    return namespace["tangent_" + tag]


def tangent_kernel(model):
    """The model's tangent kernel, compiled into its module on first use (see
    :func:`build_tangent_kernel`); the model must define ``jacobian`` (and ``switching`` if its
    field jumps)."""
    if model.jacobian is None:
        raise ValueError(f"model {model.name!r} defines no jacobian: no tangent dynamics")
    if model.field_jumps and model.switching is None:
        raise ValueError(f"model {model.name!r}: a field that jumps needs its switching functions")
    namespace = model.jacobian.py_func.__globals__
    key = f"{namespace['__name__']}:{model.field_jumps}"
    if key not in _TANGENT_KERNELS:
        _TANGENT_KERNELS[key] = build_tangent_kernel(namespace, model.field_jumps)
    return _TANGENT_KERNELS[key]


def _result(prepared, settings: LyapunovSettings, log_growth, status, final_state) -> LyapunovResult:
    """Exponents from the log growth summed over the two halves of the averaging, ``(L, 2, n)``."""
    period = 2.0 * np.pi / prepared.lanes[prepared.model.frequency]
    n_first = settings.averaging_periods // 2 // settings.renormalize_every * settings.renormalize_every
    n_second = settings.averaging_periods - n_first
    diverged = status != integrate.STATUS_OK
    total = np.where(diverged[:, None], np.nan, log_growth.sum(axis=1))
    order = np.argsort(-total, axis=1)
    exponents = np.take_along_axis(total, order, axis=1) / (settings.averaging_periods * period[:, None])
    halves = log_growth / (np.array([max(n_first, 1), n_second])[None, :, None] * period[:, None, None])
    spread = np.abs(halves[:, 0] - halves[:, 1]) if n_first else np.full(total.shape, np.nan)
    spread = np.where(diverged[:, None], np.nan, np.take_along_axis(spread, order, axis=1))
    return LyapunovResult(exponents=exponents, per_period=exponents * period[:, None], spread=spread,
                          averaging_time=settings.averaging_periods * period, status=status,
                          final_state=np.ascontiguousarray(final_state.T))


def lyapunov_spectrum(model, params: dict, settings: LyapunovSettings, initial_state) -> LyapunovResult:
    """The full Lyapunov spectrum of every lane by Benettin's method with QR re-orthonormalisation.

    ``params`` and ``initial_state`` (``(n_state,)`` or ``(n_state, L)``) as for
    :func:`gearmodels.integrate_lanes`. The tangent vectors start as the identity at the initial
    state; the transient also aligns them with the attractor's Lyapunov vectors.
    """
    kernel = tangent_kernel(model)
    prepared = prepare_lanes(model, params, settings.steps_per_period)
    y = prepared.initial_states(initial_state)
    n_state = y.shape[0]
    log_growth = np.zeros((prepared.n_lanes, 2, n_state))
    status = np.zeros(prepared.n_lanes, dtype=np.int8)
    for c in prepared.chunks:
        a, b = c.start, c.stop
        y_chunk = np.ascontiguousarray(y[:, a:b])
        kernel(y_chunk, c.constants, c.tables, c.dt, settings.transient_periods,
               settings.averaging_periods, settings.renormalize_every, float(settings.divergence_bound),
               log_growth[a:b], status[a:b])
        y[:, a:b] = y_chunk
    status[~np.isfinite(log_growth).all(axis=(1, 2))] = integrate.STATUS_DIVERGED
    return _result(prepared, settings, log_growth, status, y)


def largest_lyapunov_two_trajectory(model, params: dict, settings: LyapunovSettings, initial_state,
                                    separation: float = 1e-8) -> LyapunovResult:
    """The largest Lyapunov exponent of every lane from a reference and a perturbed trajectory
    (Benettin et al. 1976), without the Jacobian: the state kernel advances both, and every
    ``renormalize_every`` periods the separation is measured and scaled back to its initial size
    ``d0 = separation (1 + |y|)`` (``|y|`` the reference state's norm after the transient), along
    its current direction. The result has one exponent per lane (``exponents`` ``(L, 1)``).
    """
    prepared = prepare_lanes(model, params, settings.steps_per_period)
    reference = prepared.initial_states(initial_state)
    status = np.zeros(prepared.n_lanes, dtype=np.int8)
    status_perturbed = status.copy()
    stride = RK4Settings(steps_per_period=settings.steps_per_period, kept_periods=0,
                         transient_periods=settings.renormalize_every,
                         divergence_bound=settings.divergence_bound)
    advance_lanes(prepared, reference, replace(stride, transient_periods=settings.transient_periods),
                  status=status)
    d0 = separation * (1.0 + np.linalg.norm(reference, axis=0))
    direction = np.ones((reference.shape[0], 1)) / np.sqrt(reference.shape[0])
    perturbed = reference + direction * d0
    log_growth = np.zeros((prepared.n_lanes, 2, 1))
    n_blocks = settings.averaging_periods // settings.renormalize_every
    for block in range(n_blocks):
        advance_lanes(prepared, reference, stride, status=status)
        advance_lanes(prepared, perturbed, stride, status=status_perturbed)
        difference = perturbed - reference
        distance = np.linalg.norm(difference, axis=0)
        part = 0 if 2 * (block + 1) * settings.renormalize_every <= settings.averaging_periods else 1
        log_growth[:, part, 0] += np.log(distance / d0)
        perturbed = reference + difference * (d0 / distance)
    status = np.maximum(status, status_perturbed)
    status[~np.isfinite(log_growth).all(axis=(1, 2))] = integrate.STATUS_DIVERGED
    return _result(prepared, settings, log_growth, status, reference)
