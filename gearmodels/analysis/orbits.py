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
saltation matrix to ``Phi`` if the model's vector field jumps (``field_jumps``) or its memory
states are reset there (:mod:`gearmodels.kernels.saltation`)

    S = R' + (f+ - R' f-) n^T / (n . f- + dg/dtau),    n = grad_y g_k,

resets the memory states (the model's ``memory``) and restarts on the other side for the rest of
the step. Without a jump or a reset ``S = I`` and only the Jacobian changes, which the one-sided
Jacobians of the two partial steps account for.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gearmodels.integrate import step_nodes
from gearmodels.settings import DIVERGENCE_BOUND, ORBIT_STEPS_PER_PERIOD, check_settings

#: Brent tolerances of the event time within a step (dimensionless time)
_EVENT_XTOL, _EVENT_RTOL = 1e-15, 4.0 * np.finfo(float).eps
#: relative |g| below which a step's start counts as lying on the surface
_ON_SURFACE = 1e-13
#: step (cycles) of the time difference of a switching function at a crossing
_TIME_DELTA = 1e-6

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

    def __init__(self, model, params: dict, steps_per_period: int = ORBIT_STEPS_PER_PERIOD.default,
                 saltation: bool = True, divergence_bound: float = DIVERGENCE_BOUND.default):
        check_settings({"steps_per_period": steps_per_period, "divergence_bound": divergence_bound})
        self.model = model
        self.params = dict(params)
        self.lanes = model.lane_arrays({k: (list(v) if isinstance(v, (list, tuple, np.ndarray)) else v)
                                        for k, v in params.items()})
        self.omega = float(self.lanes[model.frequency][0])
        self.period = 2.0 * np.pi / self.omega
        self.saltation = saltation and (model.field_jumps or model.has_memory)
        self.bound = float(divergence_bound)
        nodes, _ = step_nodes(steps_per_period, model.switching_phases(self.lanes))
        self.nodes = nodes[:, 0]
        start, end = nodes[:-1], nodes[1:]
        self.dt = np.ascontiguousarray((end - start)[:, 0] * self.period)
        self.tv = np.ascontiguousarray(model.step_tables(self.lanes, start, end)[..., 0])
        self.P = np.ascontiguousarray(model.kernel_constants(self.lanes)[:, 0])
        self.n_state = len(model.states)
        self._fn = model.kernels.orbit

    # --- pieces evaluated away from the step grid -------------------------------------------
    def _stage_tables(self, s0: float, s1: float) -> np.ndarray:
        """The coefficients at the three RK4 stages of a step from phase ``s0`` to ``s1`` (cycles)."""
        return np.ascontiguousarray(self.model.step_tables(self.lanes, np.array([[s0]]), np.array([[s1]]))[0, :, :, 0])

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
        def at(phase):
            return self._stage_tables(phase, phase)[0]
        return self._fn.saltation(y, self.P, at(s), at(s - _TIME_DELTA), at(s + _TIME_DELTA),
                                  2.0 * _TIME_DELTA * self.period, surface, old_side)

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

            # imported here: scipy.optimize adds 0.7 s to the start of every process that plans a study
            from scipy.optimize import brentq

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
            if self.model.has_memory:
                c_event = self._stage_tables(s_a, s_a)[0]
                for k in together:
                    y_a = self._fn.memory(y_a, self.P, c_event, k, bool(sides[k] < 0.0))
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
