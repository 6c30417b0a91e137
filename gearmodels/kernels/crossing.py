"""Crossings of switching surfaces inside a lane step: where they are, and the memory states'
reset there.

A crossing of ``g_k`` inside a step from ``ya`` to ``yb`` (length ``h``) is located on the step's
cubic Hermite interpolant ``y(s)`` (from the states and their derivatives at both ends: O(h^4), as
RK4's local error) with the tables on the quadratic through their stage values, by the Illinois
variant of regula falsi on ``G(s) = g_k(y(s), c(s))`` from the bracket ``[0, 1]``. At the crossing
the model's ``memory(y, p, c, k, rising)`` gives the new values of its memory states (``rising``:
``g_k`` goes from <= 0 to > 0); the other states keep the step's end values.
"""

from __future__ import annotations


from gearmodels.kernels.body import kernel_body
from gearmodels.kernels.slots import (_IS_MEMORY, _N_STATE, _TILE, _lagrange_tables, _load_constants, _load_state,
                                      _load_tables, _state_tuple, memory, rhs, switching)

#: regula-falsi iterations on a crossing: the Illinois variant converges superlinearly, and the
#: switching functions of the gear models are affine in the state (a cubic root in s)
LOCATE_ITERATIONS = 12


@kernel_body(inline=True, fastmath=False)
def hermite_state(ya, fa, yb, fb, h, s, out):
    """The cubic Hermite interpolant of a step at the fraction ``s``, into the array ``out``."""
    s2 = s * s
    s3 = s2 * s
    h00, h10, h01, h11 = 2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, 3.0 * s2 - 2.0 * s3, s3 - s2
    for i in range(_N_STATE):
        out[i] = h00 * ya[i] + h10 * h * fa[i] + h01 * yb[i] + h11 * h * fb[i]


@kernel_body(inline=True, fastmath=False)
def locate_crossing(ya, yb, k, step, par, tables, yc):
    """The fraction ``s`` of the step where ``g_k`` changes sign; the state there into ``yc``."""
    fa = rhs(ya, par, tables[0])
    fb = rhs(yb, par, tables[2])
    lo, hi = 0.0, 1.0
    g_lo = switching(ya, par, tables[0])[k]
    g_hi = switching(yb, par, tables[2])[k]
    kept_side = 0
    s = g_lo / (g_lo - g_hi)
    for _ in range(LOCATE_ITERATIONS):
        s = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        hermite_state(ya, fa, yb, fb, step, s, yc)
        g = switching(_state_tuple(yc), par, _lagrange_tables(tables[0], tables[1], tables[2], s))[k]
        if g == 0.0 or hi - lo < 1e-15:
            return s
        if (g > 0.0) == (g_hi > 0.0):
            hi, g_hi = s, g
            if kept_side == 1:
                g_lo *= 0.5
            kept_side = 1
        else:
            lo, g_lo = s, g
            if kept_side == -1:
                g_hi *= 0.5
            kept_side = -1
    return s


@kernel_body(inline=True, fastmath=False)
def reset_memory(ybuf, row, lane, yc, par, c, k, rising):
    """The memory states of ``ybuf[row, :, lane]`` set by the model's ``memory`` at the crossing ``yc``."""
    new = memory(_state_tuple(yc), par, c, k, rising)
    for i in range(_N_STATE):
        if _IS_MEMORY[i]:
            ybuf[row, i, lane] = new[i]


@kernel_body(inline=True)
def crossings_in_step(ybuf, start_row, end_row, Pt, tvt, h, m):
    """How many (lane, surface) pairs change sign over step ``m`` from ``ybuf[start_row]`` to
    ``ybuf[end_row]``: a vectorised test, so that the scalar pass after it runs only when needed."""
    crossings = 0
    for lane in range(_TILE):
        par = _load_constants(Pt, lane)
        before = switching(_load_state(ybuf, start_row, lane), par, _load_tables(tvt, m, 0, lane))
        after = switching(_load_state(ybuf, end_row, lane), par, _load_tables(tvt, m, 2, lane))
        for k in range(len(before)):
            crossings += (h[0, m, lane] > 0.0) & ((before[k] > 0.0) != (after[k] > 0.0))
    return crossings


@kernel_body(inline=True)
def memory_step(ybuf, start_row, end_row, Pt, tvt, h, m, yc):
    """Reset the memory states of the lanes where a switching function changed sign over step
    ``m`` (from ``ybuf[start_row]`` to ``ybuf[end_row]``). Two surfaces crossed in one step reset in
    the order of the surfaces (the step is then too long to order them)."""
    if crossings_in_step(ybuf, start_row, end_row, Pt, tvt, h, m) == 0:
        return
    for lane in range(_TILE):
        step = h[0, m, lane]
        if step == 0.0:
            continue
        par = _load_constants(Pt, lane)
        ya = _load_state(ybuf, start_row, lane)
        tables = (_load_tables(tvt, m, 0, lane), _load_tables(tvt, m, 1, lane), _load_tables(tvt, m, 2, lane))
        before = switching(ya, par, tables[0])
        after = switching(_load_state(ybuf, end_row, lane), par, tables[2])
        for k in range(len(before)):
            if (before[k] > 0.0) != (after[k] > 0.0):
                s = locate_crossing(ya, _load_state(ybuf, end_row, lane), k, step, par, tables, yc)
                reset_memory(ybuf, end_row, lane, yc, par, _lagrange_tables(tables[0], tables[1], tables[2], s), k,
                             before[k] <= 0.0)
