"""Periodic orbits of the gear models: event-located integration with the variational equations,
saltation matrices, shooting on the stroboscopic map and Floquet multipliers.

One trajectory at a time, for one parameter point (the lane kernel's many-lane layout buys nothing
here). The step grid of one forcing period is the lane kernel's (``steps_per_period`` uniform steps
plus the model's time switches as nodes, :func:`gearmodels.integrate.step_nodes`), and the model's
time-varying coefficients are tabulated on it once. A compiled loop takes fixed RK4 steps of the
state ``y`` and of the variational matrix ``Phi`` (``Phi' = J(y, tau) Phi`` with the model's
``jacobian``: RK4 on the combined system, so ``Phi`` is the exact derivative of the discrete map
between events) and stops before a step at whose end a switching function ``g_k`` (the model's
``switching``) has changed sign. That step is then redone here: the crossing is the root of
``g_k(y(sigma), tau_a + sigma)`` over the step's own dense output, ``y(sigma)`` a partial RK4 step
of length ``sigma`` from the step's start (so the located point is as accurate as a step node),
refined by Brent's method to 1e-15 in ``sigma``; the integration stops there, applies the
saltation matrix to ``Phi`` if the model's vector field jumps (``field_jumps``)

    S = I + (f+ - f-) n^T / (n . f- + dg/dtau),    n = grad_y g_k,

and restarts on the other side for the rest of the step. Without a jump ``S = I`` and only the
Jacobian changes, which the one-sided Jacobians of the two partial steps account for.
"""

from __future__ import annotations

import hashlib
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
from scipy.optimize import brentq

from gearmodels.integrate import step_nodes

#: Brent tolerances of the event time within a step (dimensionless time)
_EVENT_XTOL, _EVENT_RTOL = 1e-15, 4.0 * np.finfo(float).eps
#: relative distance from a switching surface at which the field of either side is read
_SIDE_NUDGE = 1e-12
#: relative distance onto its own side at which a step's stage on (or across) a surface is read
_SIDE_OFFSET = 1e-14
#: relative |g| below which a step's start counts as lying on the surface
_ON_SURFACE = 1e-13
#: steps (cycles, state units) of the central differences of a switching function
_TIME_DELTA, _STATE_DELTA = 1e-6, 1e-4

_SOURCE = """
@_nb.njit(cache=True, nogil=True)
def _orbit_on_sides_TAG(y, par, ct, sides):
    # y moved onto the given side of every switching surface it lies on or across: the stages of
    # a step that ends or starts on a surface then read the field and Jacobian of their own side
    # (the distance is O(h^3) at the end of a step to an event, rounding at its restart)
    z = y
    g = switching(_orbit_state(z), par, ct)
    for k in range(len(g)):
        if g[k] * sides[k] <= 0.0:
            g0 = switching(_orbit_state(z), par, ct)[k]
            grad = _np.empty(z.shape[0])
            for j in range(z.shape[0]):
                e = z.copy()
                e[j] += 1.0  # exact for the affine switching functions of the models
                grad[j] = switching(_orbit_state(e), par, ct)[k] - g0
            target = sides[k] * _SIDE_OFFSET * (1.0 + _np.abs(z).max())
            z = z + (target - g0) * grad / (grad @ grad)
    return z


@_nb.njit(cache=True, nogil=True)
def _orbit_deriv_TAG(y, Phi, P, c, sides, dy, dPhi):
    par, ct = _orbit_constants(P), _orbit_tables(c)
    yt = _orbit_state(_orbit_on_sides_TAG(y, par, ct, sides))
    f = rhs(yt, par, ct)
    J = jacobian(yt, par, ct)
{deriv}


@_nb.njit(cache=True, nogil=True)
def orbit_step_TAG(y, Phi, P, c, h, sides, y_out, Phi_out):
    k1, k2, k3, k4 = _np.empty_like(y), _np.empty_like(y), _np.empty_like(y), _np.empty_like(y)
    K1, K2, K3, K4 = (_np.empty_like(Phi), _np.empty_like(Phi), _np.empty_like(Phi),
                      _np.empty_like(Phi))
    _orbit_deriv_TAG(y, Phi, P, c[0], sides, k1, K1)
    _orbit_deriv_TAG(y + 0.5 * h * k1, Phi + 0.5 * h * K1, P, c[1], sides, k2, K2)
    _orbit_deriv_TAG(y + 0.5 * h * k2, Phi + 0.5 * h * K2, P, c[1], sides, k3, K3)
    _orbit_deriv_TAG(y + h * k3, Phi + h * K3, P, c[2], sides, k4, K4)
    y_out[:] = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    Phi_out[:] = Phi + (h / 6.0) * (K1 + 2.0 * (K2 + K3) + K4)


@_nb.njit(cache=True, nogil=True)
def orbit_run_TAG(y, Phi, P, tv, dt, m_start, sides, bound):
    # in place over steps m_start.. of one period; returns the first step at whose end a
    # switching function left its side (y, Phi then at that step's start), -1 at the period's
    # end, -2 when the state left the divergence bound
    y1, Phi1 = _np.empty_like(y), _np.empty_like(Phi)
    for m in range(m_start, dt.shape[0]):
        orbit_step_TAG(y, Phi, P, tv[m], dt[m], sides, y1, Phi1)
        g = switching(_orbit_state(y1), _orbit_constants(P), _orbit_tables(tv[m, 2]))
        for k in range(len(g)):
            if g[k] * sides[k] < 0.0:
                return m
        y[:] = y1
        Phi[:] = Phi1
        if not _np.all(_np.abs(y) <= bound):
            return -2
    return -1


@_nb.njit(cache=True, nogil=True)
def orbit_switching_TAG(y, P, c):
    g = switching(_orbit_state(y), _orbit_constants(P), _orbit_tables(c))
    out = _np.empty(len(g))
    for k in range(len(g)):
        out[k] = g[k]
    return out


@_nb.njit(cache=True, nogil=True)
def orbit_rhs_TAG(y, P, c):
    f = rhs(_orbit_state(y), _orbit_constants(P), _orbit_tables(c))
    out = _np.empty(len(f))
    for i in range(len(f)):
        out[i] = f[i]
    return out
"""


def _tuple_source(name: str, n: int) -> str:
    items = "".join(f"a[{i}], " for i in range(n))
    return f"\n@_inline\ndef {name}(a):\n    return ({items})\n"


@dataclass(frozen=True)
class _Compiled:
    step: object
    run: object
    switching: object
    rhs: object


_COMPILED: dict[str, _Compiled] = {}


def _compiled(model, n_constants: int, n_tables: int) -> _Compiled:
    """The orbit integrator's compiled functions, built into the model module's namespace (as the
    lane kernel is) so that ``rhs``, ``jacobian`` and ``switching`` inline and numba caches them."""
    if model.name in _COMPILED:
        return _COMPILED[model.name]
    if model.jacobian is None or model.switching is None:
        raise ValueError(f"model {model.name!r} declares no jacobian or no switching functions: "
                         "periodic orbits need both")
    namespace = sys.modules[model.switching.__module__].__dict__
    n = len(model.states)
    deriv = "\n".join([f"    dy[{i}] = f[{i}]" for i in range(n)]
                      + [f"    dPhi[{i}] = " + " + ".join(f"J[{i * n + j}] * Phi[{j}]" for j in range(n))
                         for i in range(n)])
    tag = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]
    source = (_tuple_source("_orbit_state", n) + _tuple_source("_orbit_constants", n_constants)
              + _tuple_source("_orbit_tables", n_tables)
              + _SOURCE.replace("{deriv}", deriv).replace("_TAG", "_" + tag))
    namespace.update(_nb=numba, _np=np, _inline=numba.njit(cache=True, nogil=True, inline="always"),
                     _SIDE_OFFSET=_SIDE_OFFSET)
    exec(compile(source, namespace["__file__"], "exec"), namespace)
    compiled = _Compiled(*(namespace[f"orbit_{kind}_{tag}"] for kind in ("step", "run", "switching", "rhs")))
    _COMPILED[model.name] = compiled
    return compiled


@dataclass(frozen=True)
class Event:
    """A crossing of switching surface(s) ``surfaces`` at ``phase`` (cycles from the start of the
    flow) in state ``state`` (just before the crossing), with the saltation matrix applied."""

    phase: float
    surfaces: tuple[int, ...]
    state: np.ndarray
    saltation: np.ndarray


@dataclass
class FlowResult:
    """The end state, the monodromy (variational) matrix over the flow, the state at the end of
    every forcing period and the events on the way."""

    state: np.ndarray
    monodromy: np.ndarray
    period_ends: np.ndarray  # (n_periods, n_state)
    events: list[Event] = field(default_factory=list)


class Flow:
    """The event-located flow of ``model`` at one parameter point over whole forcing periods.

    ``params`` maps model parameters to scalars (or lists for harmonics), as ``Model.lane_arrays``
    takes them for a single lane. ``saltation=False`` leaves the saltation matrices out (for
    comparison only: the multipliers are then wrong where the field jumps).
    """

    def __init__(self, model, params: dict, steps_per_period: int = 512, saltation: bool = True,
                 divergence_bound: float = 1e6):
        self.model = model
        self.params = dict(params)
        self.lanes = model.lane_arrays({k: (list(v) if isinstance(v, (list, tuple, np.ndarray)) else v)
                                        for k, v in params.items()})
        self.omega = float(self.lanes[model.frequency][0])
        self.period = 2.0 * np.pi / self.omega
        self.saltation = saltation and model.field_jumps
        self.bound = float(divergence_bound)
        nodes, _ = step_nodes(steps_per_period, model.switching_phases(self.lanes))
        self.nodes = nodes[:, 0]
        start, end = nodes[:-1], nodes[1:]
        self.dt = np.ascontiguousarray((end - start)[:, 0] * self.period)
        stages = np.stack([start, 0.5 * (start + end), end], axis=1)
        self.tv = np.ascontiguousarray(model.tables(self.lanes, stages, start, end)[..., 0])
        self.P = np.ascontiguousarray(model.constants(self.lanes)[:, 0], dtype=float)
        self.n_state = len(model.states)
        self._fn = _compiled(model, self.P.size, self.tv.shape[-1])

    # --- pieces evaluated away from the step grid -------------------------------------------
    def _stage_tables(self, s0: float, s1: float) -> np.ndarray:
        """The coefficients at the three RK4 stages of a step from phase ``s0`` to ``s1`` (cycles)."""
        start, end = np.array([[s0]]), np.array([[s1]])
        stages = np.stack([start, 0.5 * (start + end), end], axis=1)
        return np.ascontiguousarray(self.model.tables(self.lanes, stages, start, end)[0, :, :, 0])

    def _partial_step(self, y, Phi, s0: float, sigma: float, sides):
        """RK4 step of length ``sigma`` (dimensionless time) from phase ``s0``, its stages read on
        ``sides``: the step's dense output."""
        y1, Phi1 = np.empty_like(y), np.empty_like(Phi)
        c = self._stage_tables(s0, s0 + sigma / self.period)
        self._fn.step(y, Phi, self.P, c, sigma, sides, y1, Phi1)
        return y1, Phi1, c

    def _g(self, y, c_row) -> np.ndarray:
        return self._fn.switching(y, self.P, np.ascontiguousarray(c_row))

    def _saltation(self, y, s: float, surface: int, old_side: float) -> np.ndarray:
        """The saltation matrix of a crossing of ``surface`` at phase ``s`` in state ``y``."""
        n_state = self.n_state
        c = self._stage_tables(s, s)[0]
        grad = np.empty(n_state)
        for j in range(n_state):
            e = np.zeros(n_state)
            e[j] = _STATE_DELTA
            grad[j] = (self._g(y + e, c)[surface] - self._g(y - e, c)[surface]) / (2.0 * _STATE_DELTA)
        g_tau = (self._g(y, self._stage_tables(s + _TIME_DELTA, s + _TIME_DELTA)[0])[surface]
                 - self._g(y, self._stage_tables(s - _TIME_DELTA, s - _TIME_DELTA)[0])[surface]) / (
                     2.0 * _TIME_DELTA * self.period)
        nudge = _SIDE_NUDGE * (1.0 + np.abs(y).max()) * grad / np.linalg.norm(grad)
        f_before = self._fn.rhs(y + old_side * nudge, self.P, c)
        f_after = self._fn.rhs(y - old_side * nudge, self.P, c)
        return np.eye(n_state) + np.outer(f_after - f_before, grad) / (grad @ f_before + g_tau)

    def _event_step(self, m: int, y, Phi, sides, phase0: float, events: list):
        """Step ``m`` through its crossings; ``y``, ``Phi`` and ``sides`` are updated in place."""
        s_a, s_b = self.nodes[m], self.nodes[m + 1]
        c = self.tv[m]
        y_a, Phi_a = y.copy(), Phi.copy()
        while True:
            h = (s_b - s_a) * self.period
            y1, Phi1 = np.empty_like(y), np.empty_like(Phi)
            self._fn.step(y_a, Phi_a, self.P, c, h, sides, y1, Phi1)
            crossed = np.flatnonzero(self._g(y1, c[2]) * sides < 0.0)
            # a step that starts on a surface (a trajectory lying in it, like x = 0 with b = 0)
            # leaves it to the side it ends on, without an event
            on_surface = np.abs(self._g(y_a, c[0])[crossed]) <= _ON_SURFACE * (1.0 + np.abs(y_a).max())
            sides[crossed[on_surface]] *= -1.0
            crossed = crossed[~on_surface]
            if crossed.size == 0:
                y[:], Phi[:] = y1, Phi1
                return

            def g_at(sigma, k):
                y_s, _, c_s = self._partial_step(y_a, Phi_a, s_a, sigma, sides)
                return self._g(y_s, c_s[2])[k]

            roots = np.array([brentq(g_at, 0.0, h, args=(k,), xtol=_EVENT_XTOL, rtol=_EVENT_RTOL)
                              for k in crossed])
            sigma = roots.min()
            # surfaces that coincide (b = 0: x - b and x + b) are crossed together
            together = tuple(int(k) for k in crossed[roots <= sigma + 4.0 * _EVENT_XTOL])
            y_a, Phi_a, _ = self._partial_step(y_a, Phi_a, s_a, sigma, sides)
            s_a = s_a + sigma / self.period
            jump = np.eye(self.n_state)
            if self.saltation:
                jump = self._saltation(y_a, s_a, together[0], sides[together[0]])
                Phi_a = jump @ Phi_a
            events.append(Event(phase0 + s_a, together, y_a.copy(), jump))
            sides[list(together)] *= -1.0
            c = self._stage_tables(s_a, s_b)

    def sides(self, y) -> np.ndarray:
        """The side (+1 / -1) of every switching surface at phase 0 (on a surface: +1)."""
        return np.where(self._g(np.asarray(y, dtype=float), self.tv[0, 0]) < 0.0, -1.0, 1.0)

    def run(self, y0, n_periods: int = 1, variational: bool = True) -> FlowResult:
        """Integrate ``n_periods`` forcing periods from ``y0`` at phase 0 (``variational=False``:
        the same integration, the matrix is then not meaningful and is not returned)."""
        y = np.array(y0, dtype=float)
        Phi = np.eye(self.n_state) if variational else np.zeros((self.n_state, 0))
        sides = self.sides(y)
        ends, events = np.empty((n_periods, self.n_state)), []
        for p in range(n_periods):
            m = 0
            while True:
                m_event = self._fn.run(y, Phi, self.P, self.tv, self.dt, m, sides, self.bound)
                if m_event == -2:
                    raise FloatingPointError(f"the orbit integration left |y| <= {self.bound:g}")
                if m_event < 0:
                    break
                self._event_step(m_event, y, Phi, sides, float(p), events)
                m = m_event + 1
            ends[p] = y
        return FlowResult(y, Phi if variational else None, ends, events)


@dataclass
class PeriodicOrbit:
    """A fixed point of the ``period``-fold stroboscopic map: ``state`` at phase 0, the states at
    the ends of its ``period`` forcing periods (the Poincare points), the monodromy matrix with
    saltation, its eigenvalues (Floquet multipliers), the Newton residual and iteration count."""

    state: np.ndarray
    period: int
    poincare: np.ndarray
    monodromy: np.ndarray
    multipliers: np.ndarray
    residual: float
    iterations: int
    events: list[Event]

    @property
    def stable(self) -> bool:
        return bool(np.all(np.abs(self.multipliers) < 1.0))


def floquet_multipliers(monodromy: np.ndarray) -> np.ndarray:
    """Eigenvalues of the monodromy matrix, largest modulus first."""
    mu = np.linalg.eigvals(monodromy)
    return mu[np.argsort(-np.abs(mu), kind="stable")]


class ShootingError(RuntimeError):
    """Newton on the stroboscopic map did not converge."""


def shoot(flow: Flow, y0, period: int = 1, tol: float = 1e-12, max_iter: int = 30) -> PeriodicOrbit:
    """Newton on ``P^period(y) - y = 0`` with Jacobian ``M - I`` (stable or unstable orbits).

    Converged when the max-norm residual at the returned state is below ``tol``.
    """
    y = np.array(y0, dtype=float)
    for iteration in range(max_iter + 1):
        result = flow.run(y, period)
        residual = result.state - y
        size = float(np.abs(residual).max())
        if size < tol:
            mono = result.monodromy
            return PeriodicOrbit(y, period, result.period_ends, mono, floquet_multipliers(mono), size,
                                 iteration, result.events)
        if not np.isfinite(size) or iteration == max_iter:
            break
        y = y - np.linalg.solve(result.monodromy - np.eye(flow.n_state), residual)
    raise ShootingError(f"shooting for a period-{period} orbit did not converge in {max_iter} "
                        f"Newton iterations (residual {size:.3g})")


__all__ = ["Event", "Flow", "FlowResult", "PeriodicOrbit", "ShootingError", "floquet_multipliers", "shoot"]
