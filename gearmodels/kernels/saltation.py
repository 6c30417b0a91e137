"""The saltation matrix of a crossing of a switching surface, for the tangent kernel and the
event-located orbit integrator alike.

Where the vector field jumps on a surface ``g_k(y, tau) = 0`` (e.g. damping that acts only in
contact), or the state is reset there (a model's memory states, ``y+ = R(y-)``), the variational
matrix crosses it as ``Phi+ = S Phi-`` with

    S = R' + (f+ - R' f-) grad(g)^T / (grad(g) . f- + dg/dtau)

(Aizerman and Gantmacher 1958; Leine and Nijmeijer 2004, sec. 3.5, 7.1), ``f-`` the field on the
side the trajectory comes from, ``f+`` the field after the reset on the side it goes to, and ``R'``
the Jacobian of the reset (the identity without memory states; rows of the memory states by
central differences of the model's ``memory``). The ``f`` terms carry the shift of the crossing
time: a perturbed trajectory meets the surface earlier or later. ``grad(g)`` and ``dg/dtau`` are
central differences (exact for the affine switching functions of the gear models), the fields are
read just off the surface along its normal.
"""

from __future__ import annotations

import numpy as np

from gearmodels.kernels.body import kernel_body
from gearmodels.kernels.slots import (_HAS_MEMORY, _IS_MEMORY, _N_STATE, _lagrange_tables, _nudged, _state_tuple, jacobian,
                                      memory, rhs, switching)

#: relative state step of the central differences of a switching function
STATE_DELTA = 1e-4
#: step (fraction of the step) of the time difference of a switching function inside a lane step
_LANE_TIME_DELTA = 1e-3
#: relative distance from the surface at which the lane kernel reads the field of either side: a
#: crossing located by a secant lies up to O(h^2) off the surface
LANE_SIDE_OFFSET = 1e-9


@kernel_body(inline=True, fastmath=False)
def saltation_matrix(yc, par, c, c_before, c_after, dtau, k, side, offset):
    """``S`` of a crossing of surface ``k`` at the state ``yc`` (array) with the tables ``c``, coming
    from the side ``side`` (+1 / -1); ``c_before`` and ``c_after`` are the tables ``dtau`` apart
    around the crossing, ``offset`` the relative distance off the surface of the two fields."""
    n = _N_STATE
    crossing = _state_tuple(yc)
    g = switching(crossing, par, c)[k]
    grad = np.empty(n)
    for j in range(n):
        d = STATE_DELTA * (1.0 + abs(yc[j]))
        grad[j] = (switching(_nudged(crossing, j, d), par, c)[k]
                   - switching(_nudged(crossing, j, -d), par, c)[k]) / (2.0 * d)
    dg_dtau = (switching(crossing, par, c_after)[k] - switching(crossing, par, c_before)[k]) / dtau
    grad_sq = 0.0
    for j in range(n):
        grad_sq += grad[j] * grad[j]
    size = offset * (1.0 + np.abs(yc).max())
    # onto the surface (the located crossing may lie off it), then off it to either side
    y_minus = yc + (side * size - g) / grad_sq * grad
    y_plus = yc - (side * size + g) / grad_sq * grad
    f_minus = np.array(rhs(_state_tuple(y_minus), par, c))
    reset = np.eye(n)
    mapped = f_minus
    if _HAS_MEMORY:
        rising = side < 0.0
        for j in range(n):
            d = STATE_DELTA * (1.0 + abs(yc[j]))
            up = memory(_nudged(crossing, j, d), par, c, k, rising)
            down = memory(_nudged(crossing, j, -d), par, c, k, rising)
            for i in range(n):
                if _IS_MEMORY[i]:
                    reset[i, j] = (up[i] - down[i]) / (2.0 * d)
        after = memory(_state_tuple(y_plus), par, c, k, rising)
        for i in range(n):
            if _IS_MEMORY[i]:
                y_plus[i] = after[i]
        mapped = np.zeros(n)
        for i in range(n):
            for j in range(n):
                mapped[i] += reset[i, j] * f_minus[j]
    f_plus = np.array(rhs(_state_tuple(y_plus), par, c))
    denominator = (grad * f_minus).sum() + dg_dtau
    S = reset.copy()
    for i in range(n):
        for j in range(n):
            S[i, j] += (f_plus[i] - mapped[i]) * grad[j] / denominator
    return S


@kernel_body(inline=True, fastmath=False)
def carried_saltation(yc, yb, s, k, step, par, tables, side):
    """``S`` of a crossing at the state ``yc`` (array) and the fraction ``s`` of a lane step ending
    at ``yb`` (tables ``tables`` at its three stages; see ``gearmodels.kernels.crossing``), coming
    from ``side``, carried to the step's end.

    The tables at the crossing are on the quadratic through their stage values. Carried to the step
    end to first order, ``S_end = Phi S Phi^-1 ~ S + t (J S - S J)`` with the Jacobian of the far side
    and ``t`` the rest of the step, which keeps the error second order in the step.
    """
    n = _N_STATE
    S = saltation_matrix(yc, par, _lagrange_tables(tables[0], tables[1], tables[2], s),
                         _lagrange_tables(tables[0], tables[1], tables[2], s - _LANE_TIME_DELTA),
                         _lagrange_tables(tables[0], tables[1], tables[2], s + _LANE_TIME_DELTA),
                         2.0 * _LANE_TIME_DELTA * step, k, side, LANE_SIDE_OFFSET)
    J = jacobian(yb, par, tables[2])
    rest = (1.0 - s) * step
    carried = S.copy()
    for i in range(n):
        for j in range(n):
            for q in range(n):
                carried[i, j] += rest * (J[i * n + q] * S[q, j] - S[i, q] * J[q * n + j])
    return carried
