"""OGY chaos control: an unstable periodic orbit (UPO) inside a chaotic attractor stabilised by
small once-per-period perturbations of one model parameter.

Ott, Grebogi and Yorke (1990), "Controlling chaos", Phys. Rev. Lett. 64, 1196, linearise the
Poincare map at the UPO and choose each period's perturbation so that the next state lands on the
orbit's stable manifold; Romeiras, Grebogi, Ott and Dayawansa (1992), "Controlling chaotic
dynamical systems", Physica D 58, 165, write the same law as pole placement for maps with any
number of unstable directions. With the map linearised at the orbit point ``x*`` and the nominal
parameter ``p0``,

    x_{k+1} - x* = A (x_k - x*) + B dp_k,        A = dP/dx,  B = dP/dp,

the law is ``dp_k = -K^T (x_k - x*)``, applied only while ``|x_k - x*| <= capture_radius`` and
``|dp_k| <= dp_max`` (otherwise ``dp_k = 0``: the trajectory wanders on the attractor, ergodically,
until it comes close enough). ``K`` places the unstable eigenvalues of ``A - B K^T`` at the chosen
poles (0 by default: the next state then lies on the stable manifold, OGY's choice) and leaves the
stable ones where they are. It is found on the unstable left-invariant subspace: with the real
Schur form of ``A^T`` ordered unstable first, ``W A = A_u W`` for the rows ``W`` of its leading
Schur vectors; Ackermann's formula on ``(A_u, W B)`` gives ``k_u`` and ``K^T = k_u^T W``, which
vanishes on the right eigenvectors of the stable multipliers. One unstable multiplier reproduces
OGY's ``K^T = lambda_u f_u^T / (f_u^T B)`` (``f_u`` its left eigenvector).

A period-``n`` orbit is controlled on the ``n``-fold map: the perturbation acts during the forcing
period that starts near the orbit's first point and is zero in the other ``n - 1``, so
``A = J_{n-1} ... J_0`` and ``B = J_{n-1} ... J_1 b_0`` from the one-period Jacobians ``J_k`` and
sensitivity ``b_0``.

On a gear model the map is the RK4 lane kernel's own stroboscopic map (:func:`lane_orbit`): the
orbit is its fixed point, found by Newton with central-difference Jacobians that one many-lane call
evaluates, so that the controlled lanes (:func:`control_lanes`, through
:func:`gearmodels.updates.integrate_with_updates`) settle on it to the Newton tolerance rather than
to the ~1e-6 by which the event-located flow's orbit differs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from gearmodels.analysis.orbits import floquet_multipliers
from gearmodels.integrate import STATUS_OK, RK4Settings, integrate_lanes
from gearmodels.updates import integrate_with_updates

#: smallest singular value of the unstable subsystem's controllability matrix, relative to
#: ``|B| max(1, |A_u|)^(m-1)``, below which the parameter is taken not to control the orbit (the
#: gain would amplify rounding by the inverse)
CONTROLLABILITY_LIMIT = 1e-10


class ControlError(ValueError):
    """The orbit cannot be controlled (no unstable multiplier, or the parameter does not reach an
    unstable direction), or no orbit was found."""


def placement_gain(A: np.ndarray, B: np.ndarray, poles=None) -> np.ndarray:
    """``K`` with the unstable eigenvalues of ``A - B K^T`` at ``poles`` (default all 0, as many as
    ``A`` has multipliers of modulus > 1; complex ones in conjugate pairs) and the stable ones kept."""
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float).ravel()
    T, Z, m = scipy.linalg.schur(A.T, output="real", sort=lambda re, im: np.hypot(re, im) > 1.0)
    if m == 0:
        raise ControlError("the orbit is stable (every |multiplier| <= 1): nothing to control")
    poles = np.zeros(m) if poles is None else np.asarray(poles, dtype=complex)
    if poles.size != m:
        raise ControlError(f"{poles.size} poles given for {m} unstable multipliers: allowed exactly {m}")
    if np.any(np.abs(poles) >= 1.0):
        raise ControlError(f"poles {poles.tolist()} must lie inside the unit circle")
    W = Z[:, :m].T
    A_u, b_u = T[:m, :m].T, W @ B
    controllability = np.column_stack([np.linalg.matrix_power(A_u, j) @ b_u for j in range(m)])
    reach = np.linalg.svd(controllability, compute_uv=False)[-1] / (
        np.linalg.norm(B) * max(1.0, np.linalg.norm(A_u, 2)) ** (m - 1))
    if not reach > CONTROLLABILITY_LIMIT:
        raise ControlError(f"the parameter does not reach every unstable direction (relative controllability "
                           f"{reach:.3g} < {CONTROLLABILITY_LIMIT:.0e})")
    desired = np.real_if_close(np.poly(poles), tol=1e6)
    if np.iscomplexobj(desired):
        raise ControlError(f"poles {poles.tolist()} are not closed under conjugation")
    phi = sum(c * np.linalg.matrix_power(A_u, m - j) for j, c in enumerate(desired))
    k_u = np.linalg.solve(controllability.T, np.eye(m)[-1]) @ phi
    return k_u @ W


@dataclass(frozen=True)
class ControlLaw:
    """The pole-placement law at a period-``n`` orbit: ``orbit`` its ``n`` section points (the law
    acts at ``orbit[0]``), ``A`` and ``B`` the ``n``-fold map's linearisation there, ``gain`` ``K``."""

    orbit: np.ndarray  # (n, n_state)
    A: np.ndarray
    B: np.ndarray
    gain: np.ndarray
    capture_radius: float
    dp_max: float

    @property
    def multipliers(self) -> np.ndarray:
        return floquet_multipliers(self.A)

    @property
    def closed_loop(self) -> np.ndarray:
        return self.A - np.outer(self.B, self.gain)

    def distance(self, states: np.ndarray) -> np.ndarray:
        """Euclidean distance of ``states`` ``(n_state, L)`` from the nearest orbit point."""
        return np.sqrt(((states[None, :, :] - self.orbit[:, :, None]) ** 2).sum(axis=1)).min(axis=0)

    def perturbation(self, states: np.ndarray) -> np.ndarray:
        """``dp`` per lane for ``states`` ``(n_state, L)`` at a period's start (0 where the law is off
        or the lane has diverged)."""
        offset = states - self.orbit[0][:, None]
        dp = -self.gain @ np.nan_to_num(offset)
        on = (np.sqrt((offset ** 2).sum(axis=0)) <= self.capture_radius) & (np.abs(dp) <= self.dp_max)
        return np.where(on, dp, 0.0)


def composite_map(jacobians, sensitivity=None) -> tuple[np.ndarray, np.ndarray | None]:
    """``A = J_{n-1} ... J_0`` of the one-period Jacobians along an orbit and, given the sensitivity
    ``b_0`` of the first period, ``B = J_{n-1} ... J_1 b_0``."""
    A = jacobians[0]
    B = None if sensitivity is None else np.asarray(sensitivity, dtype=float)
    for J in jacobians[1:]:
        A = J @ A
        B = None if B is None else J @ B
    return A, B


def control_law(orbit, jacobians, sensitivity, capture_radius: float, dp_max: float, poles=None) -> ControlLaw:
    """The law at the orbit whose one-period Jacobians are ``jacobians[k]`` (at ``orbit[k]``) and
    whose sensitivity to the parameter over the period from ``orbit[0]`` is ``sensitivity``."""
    if not (np.isfinite(capture_radius) and capture_radius > 0):
        raise ControlError(f"capture_radius = {capture_radius} is out of range: allowed a finite number > 0")
    if not (np.isfinite(dp_max) and dp_max > 0):
        raise ControlError(f"dp_max = {dp_max} is out of range: allowed a finite number > 0")
    A, B = composite_map(jacobians, sensitivity)
    return ControlLaw(np.asarray(orbit, dtype=float), A, B, placement_gain(A, B, poles), capture_radius, dp_max)


@dataclass(frozen=True)
class ControlRun:
    """Per lane: the states at every period's start ``(n_periods + 1, n_state, L)`` (the last the
    final state), the perturbation used in every period ``(n_periods, L)``, the distance of each
    state from the orbit ``(n_periods + 1, L)`` and the summary of :func:`summarise`."""

    states: np.ndarray
    perturbation: np.ndarray
    distance: np.ndarray
    summary: dict[str, np.ndarray]

    @classmethod
    def of(cls, law: ControlLaw, states: np.ndarray, perturbation: np.ndarray, hold_periods: int) -> "ControlRun":
        distance = np.stack([law.distance(s) for s in states])
        return cls(states, perturbation, distance, summarise(law, distance, perturbation, hold_periods))


def summarise(law: ControlLaw, distance: np.ndarray, perturbation: np.ndarray, hold_periods: int) -> dict[str, np.ndarray]:
    """Per lane, from the distances from the orbit at the periods' starts and the end
    ``(n_periods + 1, L)`` and the perturbations used ``(n_periods, L)``:

    * ``capture_period``: first period of the final uninterrupted stretch within the capture radius
      of the orbit (-1 when the final state is outside it);
    * ``captured``: that stretch lasts at least ``hold_periods`` periods;
    * ``max_perturbation``: the largest ``|dp|`` used; ``final_perturbation``: the last nonzero one
      of the captured stretch;
    * ``final_distance``: distance of the final state from the orbit.
    """
    outside = ~(distance <= law.capture_radius)
    n = outside.shape[0]
    last_outside = np.where(outside.any(axis=0), n - 1 - np.argmax(outside[::-1], axis=0), -1)
    capture = np.where(outside[-1], -1, last_outside + 1)
    captured = (capture >= 0) & (n - 1 - capture >= hold_periods)
    last = np.full(perturbation.shape[1], np.nan)
    for lane in np.flatnonzero(capture >= 0):
        used = np.flatnonzero(perturbation[capture[lane]:, lane])
        last[lane] = abs(perturbation[capture[lane] + used[-1], lane]) if used.size else 0.0
    return {"capture_period": capture.astype(np.int64), "captured": captured.astype(np.int8),
            "max_perturbation": np.abs(perturbation).max(axis=0), "final_perturbation": last,
            "final_distance": distance[-1]}


def control_map(step, law: ControlLaw, nominal: float, start: np.ndarray, n_periods: int,
                hold_periods: int = 10) -> ControlRun:
    """The controlled iteration ``x_{k+1} = step(x_k, nominal + dp_k)`` of a map given as a function
    of states ``(n_state, L)`` and parameter values ``(L,)``, from ``start`` ``(n_state, L)``."""
    states = np.empty((n_periods + 1,) + start.shape)
    states[0] = start
    dp = np.empty((n_periods, start.shape[1]))
    for k in range(n_periods):
        dp[k] = law.perturbation(states[k])
        states[k + 1] = step(states[k], nominal + dp[k])
    return ControlRun.of(law, states, dp, hold_periods)


@dataclass(frozen=True)
class LaneOrbit:
    """A periodic orbit of the lane kernel's stroboscopic map and its linearisation: ``orbit``
    ``(n, n_state)``, the one-period ``jacobians`` at its points, the ``sensitivity`` of the period
    from ``orbit[0]`` to ``parameter``, the Newton ``residual`` (max norm) and ``iterations``."""

    orbit: np.ndarray
    jacobians: np.ndarray
    sensitivity: np.ndarray
    parameter: str
    residual: float
    iterations: int

    @property
    def multipliers(self) -> np.ndarray:
        return floquet_multipliers(composite_map(self.jacobians)[0])


class LaneMap:
    """The stroboscopic map of the RK4 lane kernel (:func:`gearmodels.integrate.integrate_lanes`)
    at one parameter point, over many states and values of ``parameter`` at once."""

    def __init__(self, model, params: dict, parameter: str, steps_per_period: int, divergence_bound: float):
        if parameter not in model.params:
            raise ControlError(f"{parameter} is not a parameter of model {model.name!r}")
        self.model, self.params, self.parameter = model, dict(params), parameter
        self.nominal = float(np.asarray(params.get(parameter, model.params.defaults()[parameter])))
        self.steps_per_period, self.divergence_bound = steps_per_period, divergence_bound

    def __call__(self, states: np.ndarray, values=None, periods: int = 1) -> np.ndarray:
        """The states ``(periods, n_state, L)`` at the ends of ``periods`` forcing periods from
        ``states`` ``(n_state, L)`` at phase 0; NaN in lanes that diverged."""
        n_lanes = states.shape[1]
        values = np.full(n_lanes, self.nominal) if values is None else np.asarray(values, dtype=float)
        params = self.model.with_lanes({**self.params, self.parameter: values}, n_lanes)
        settings = RK4Settings(steps_per_period=self.steps_per_period, transient_periods=0, kept_periods=periods,
                               divergence_bound=self.divergence_bound)
        out = integrate_lanes(self.model, params, settings, states)
        ends = out.poincare.transpose(1, 2, 0)
        return np.where((out.status == STATUS_OK)[None, None, :], ends, np.nan)

    def linearise(self, points: np.ndarray, relative_step: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
        """Central-difference one-period Jacobians ``(n, n_state, n_state)`` at ``points`` ``(n, n_state)``
        and the sensitivity ``(n, n_state)`` to the parameter, from one call of ``2 n (n_state + 1)`` lanes."""
        n, n_state = points.shape
        h = relative_step * (1.0 + np.abs(points))  # (n, n_state)
        hp = relative_step * (1.0 + abs(self.nominal))
        shifts = np.concatenate([np.eye(n_state), -np.eye(n_state), np.zeros((2, n_state))])  # (2 n_state + 2, n_state)
        starts = points[:, None, :] + shifts[None, :, :] * h[:, None, :]
        values = np.tile(np.r_[np.full(2 * n_state, self.nominal), self.nominal + hp, self.nominal - hp], n)
        ends = self(starts.reshape(-1, n_state).T, values)[0].T.reshape(n, 2 * n_state + 2, n_state)
        jacobians = ((ends[:, :n_state] - ends[:, n_state:2 * n_state]) / (2.0 * h[:, :, None])).transpose(0, 2, 1)
        sensitivity = (ends[:, -2] - ends[:, -1]) / (2.0 * hp)
        return jacobians, sensitivity


def lane_orbit(lane_map: LaneMap, guess, period: int = 1, tol: float = 1e-11, max_iter: int = 30) -> LaneOrbit:
    """Newton on ``P^period(y) - y = 0`` of the lane kernel's map from ``guess`` (``(n_state,)``)."""
    y = np.array(guess, dtype=float)
    size = np.inf
    for iteration in range(max_iter + 1):
        ends = lane_map(y[:, None], periods=period)[:, :, 0]
        points, residual = np.vstack([y, ends[:-1]]), ends[-1] - y
        size = float(np.abs(residual).max())
        jacobians, sensitivity = lane_map.linearise(points)
        if size < tol:
            if period > 1 and np.abs(points[1:] - points[0]).max(axis=1).min() < 1e3 * tol:
                raise ControlError(f"Newton for a period-{period} orbit converged to one of a lower period")
            return LaneOrbit(points, jacobians, sensitivity[0], lane_map.parameter, size, iteration)
        if not np.isfinite(size) or iteration == max_iter:
            break
        y = y - np.linalg.solve(composite_map(jacobians)[0] - np.eye(y.size), residual)
    raise ControlError(f"Newton for a period-{period} orbit of the lane kernel's map did not converge in "
                       f"{max_iter} iterations (residual {size:.3g})")


def close_returns(sequence: np.ndarray, period: int, count: int) -> np.ndarray:
    """The ``count`` points of a Poincare ``sequence`` ``(n, n_state)`` that return closest to
    themselves after ``period`` iterations, no two within ``period`` steps of each other."""
    gaps = np.abs(sequence[period:] - sequence[:-period]).max(axis=1)
    chosen: list[int] = []
    for k in np.argsort(gaps, kind="stable"):
        if np.isfinite(gaps[k]) and all(abs(k - c) > period for c in chosen):
            chosen.append(int(k))
            if len(chosen) == count:
                break
    return sequence[chosen]


def find_orbit(lane_map: LaneMap, start, period: int, guess=None, search_periods: int = 2000,
               candidates: int = 20) -> LaneOrbit:
    """The period-``period`` UPO to control: Newton from ``guess``, or else from the closest returns
    of the attractor reached from ``start`` (after as many periods again to settle on it); the first
    converged orbit with an unstable multiplier."""
    if guess is not None:
        return lane_orbit(lane_map, guess, period)
    trajectory = lane_map(np.asarray(start, dtype=float)[:, None], periods=2 * search_periods)[search_periods:, :, 0]
    failures = []
    for point in close_returns(trajectory, period, candidates):
        try:
            orbit = lane_orbit(lane_map, point, period)
        except (ControlError, np.linalg.LinAlgError) as exc:
            failures.append(str(exc))
            continue
        if np.abs(orbit.multipliers[0]) > 1.0:
            return orbit
        failures.append("converged to a stable orbit")
    raise ControlError(f"no unstable period-{period} orbit found from {candidates} close returns of the attractor "
                       f"({failures[0] if failures else 'no finite returns'})")


def control_lanes(model, params: dict, settings: RK4Settings, initial_state, law: ControlLaw, parameter: str,
                  hold_periods: int, series_lanes=()):
    """Integrate the lanes of ``params`` from ``initial_state`` under ``law`` acting on ``parameter``
    once per forcing period; the response (records of the kept periods, as
    :func:`gearmodels.integrate.integrate_lanes` gives them) and the :class:`ControlRun`."""
    nominal = np.asarray(model.lane_arrays(params)[parameter], dtype=float)
    starts: list[np.ndarray] = []

    def update(period, state):
        starts.append(state.copy())
        return {parameter: nominal + law.perturbation(state)}

    out, used = integrate_with_updates(model, params, settings, initial_state, update=update,
                                       series_lanes=series_lanes)
    final = np.where(out.status == STATUS_OK, out.poincare[:, -1, :].T, np.nan)
    states = np.stack(starts + [final])
    perturbation = used[parameter] - nominal
    return out, ControlRun.of(law, states, perturbation, hold_periods)


__all__ = ["CONTROLLABILITY_LIMIT", "ControlError", "ControlLaw", "ControlRun", "LaneMap", "LaneOrbit",
           "close_returns", "composite_map", "control_lanes", "control_law", "control_map", "find_orbit", "lane_orbit",
           "placement_gain", "summarise"]
