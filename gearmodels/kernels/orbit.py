"""The event-located orbit integrator's compiled pieces: fixed RK4 steps of one trajectory and its
variational matrix ``Phi`` (``Phi' = J(y, tau) Phi``), stopping before a step at whose end a
switching function has left its side. Compiled per model by
:func:`gearmodels.kernels.model_kernels`; the event location itself is in
:mod:`gearmodels.analysis.orbits`.
"""

from __future__ import annotations

import numpy as np

from gearmodels.kernels.body import kernel_body
from gearmodels.kernels.saltation import saltation_matrix
from gearmodels.kernels.slots import _orbit_constants, _orbit_state, _orbit_tables, jacobian, memory, rhs, switching

#: relative distance onto its own side at which a step's stage on (or across) a surface is read
SIDE_OFFSET = 1e-14
#: relative distance from a switching surface at which the saltation matrix reads either field
SIDE_NUDGE = 1e-12

_ORBIT = dict(lanes=False)


@kernel_body(**_ORBIT)
def orbit_on_sides(y, par, ct, sides):
    # y moved onto the given side of every switching surface it lies on or across: the stages of
    # a step that ends or starts on a surface then read the field and Jacobian of their own side
    # (the distance is O(h^3) at the end of a step to an event, rounding at its restart)
    z = y
    g = switching(_orbit_state(z), par, ct)
    for k in range(len(g)):
        if g[k] * sides[k] <= 0.0:
            g0 = switching(_orbit_state(z), par, ct)[k]
            grad = np.empty(z.shape[0])
            for j in range(z.shape[0]):
                e = z.copy()
                e[j] += 1.0  # exact for the affine switching functions of the models
                grad[j] = switching(_orbit_state(e), par, ct)[k] - g0
            target = sides[k] * SIDE_OFFSET * (1.0 + np.abs(z).max())
            z = z + (target - g0) * grad / (grad @ grad)
    return z


@kernel_body(**_ORBIT)
def orbit_deriv(y, Phi, P, c, sides, dy, dPhi):
    par, ct = _orbit_constants(P), _orbit_tables(c)
    yt = _orbit_state(orbit_on_sides(y, par, ct, sides))
    f = rhs(yt, par, ct)
    J = jacobian(yt, par, ct)
    n = y.shape[0]
    for i in range(n):
        dy[i] = f[i]
    for i in range(n):
        dPhi[i] = J[i * n] * Phi[0]
        for j in range(1, n):
            dPhi[i] += J[i * n + j] * Phi[j]


@kernel_body(**_ORBIT)
def orbit_step(y, Phi, P, c, h, sides, y_out, Phi_out):
    k1, k2, k3, k4 = np.empty_like(y), np.empty_like(y), np.empty_like(y), np.empty_like(y)
    K1, K2, K3, K4 = np.empty_like(Phi), np.empty_like(Phi), np.empty_like(Phi), np.empty_like(Phi)
    orbit_deriv(y, Phi, P, c[0], sides, k1, K1)
    orbit_deriv(y + 0.5 * h * k1, Phi + 0.5 * h * K1, P, c[1], sides, k2, K2)
    orbit_deriv(y + 0.5 * h * k2, Phi + 0.5 * h * K2, P, c[1], sides, k3, K3)
    orbit_deriv(y + h * k3, Phi + h * K3, P, c[2], sides, k4, K4)
    y_out[:] = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    Phi_out[:] = Phi + (h / 6.0) * (K1 + 2.0 * (K2 + K3) + K4)


@kernel_body(**_ORBIT)
def orbit_run(y, Phi, P, tv, dt, m_start, sides, bound):
    # in place over steps m_start.. of one period; returns the first step at whose end a
    # switching function left its side (y, Phi then at that step's start), -1 at the period's
    # end, -2 when the state left the divergence bound
    y1, Phi1 = np.empty_like(y), np.empty_like(Phi)
    for m in range(m_start, dt.shape[0]):
        orbit_step(y, Phi, P, tv[m], dt[m], sides, y1, Phi1)
        g = switching(_orbit_state(y1), _orbit_constants(P), _orbit_tables(tv[m, 2]))
        for k in range(len(g)):
            if g[k] * sides[k] < 0.0:
                return m
        y[:] = y1
        Phi[:] = Phi1
        if not np.all(np.abs(y) <= bound):
            return -2
    return -1


@kernel_body(**_ORBIT)
def orbit_switching(y, P, c):
    return np.array(switching(_orbit_state(y), _orbit_constants(P), _orbit_tables(c)))


@kernel_body(**_ORBIT)
def orbit_rhs(y, P, c):
    return np.array(rhs(_orbit_state(y), _orbit_constants(P), _orbit_tables(c)))


@kernel_body(**_ORBIT)
def orbit_field(Y, P, C, F, J):
    """The field and the Jacobian at the samples ``Y[j]`` (tables ``C[j]``), into ``F[j]`` and
    ``J[j]`` (``(n, n)``): the time samples of harmonic balance's alternating frequency-time scheme."""
    par = _orbit_constants(P)
    n = Y.shape[1]
    for j in range(Y.shape[0]):
        yt, ct = _orbit_state(Y[j]), _orbit_tables(C[j])
        f = rhs(yt, par, ct)
        Jj = jacobian(yt, par, ct)
        for a in range(n):
            F[j, a] = f[a]
            for b in range(n):
                J[j, a, b] = Jj[a * n + b]


@kernel_body(**_ORBIT)
def orbit_jacobian(y, P, c):
    """The model's Jacobian (hand-written, or the finite-difference one) at ``y``, ``(n, n)``."""
    n = y.shape[0]
    return np.array(jacobian(_orbit_state(y), _orbit_constants(P), _orbit_tables(c))).reshape((n, n))


@kernel_body(**_ORBIT)
def orbit_saltation(y, P, c, c_before, c_after, dtau, k, side):
    """The saltation matrix of a crossing of surface ``k`` located at ``y`` (tables ``c``; the
    tables ``dtau`` apart around it ``c_before``, ``c_after``), coming from ``side``."""
    return saltation_matrix(y, _orbit_constants(P), _orbit_tables(c), _orbit_tables(c_before),
                            _orbit_tables(c_after), dtau, k, side, SIDE_NUDGE)


@kernel_body(**_ORBIT)
def orbit_memory(y, P, c, k, rising):
    """The state after the memory reset of a crossing of surface ``k`` located at ``y``."""
    return np.array(memory(_orbit_state(y), _orbit_constants(P), _orbit_tables(c), k, rising))
