"""Pseudo-arclength continuation of periodic orbits in any scalar model parameter, with fold,
period-doubling and Neimark-Sacker detection and branch switching at period doubling.

A branch of period-``n`` orbits is the solution curve of ``R(y, lam) = P^n(y; lam) - y = 0`` in
``u = (y, lam)``, ``P`` the stroboscopic map of :class:`gearmodels.analysis.orbits.Flow`. From a point
``u_k`` with unit tangent ``t_k`` (the null vector of ``[M - I, R_lam]``, oriented by
``t_k . t_{k-1} > 0``) the predictor is ``u_k + ds t_k``; the corrector is Newton on
``R = 0, t_k . (u - u_k) = ds`` with Jacobian ``[[M - I, R_lam], [t_k^T]]`` (``M`` the monodromy
matrix with saltation, ``R_lam`` by central differences). The step grows by 1.3 after a corrector
that needed at most 3 iterations and halves after a failure.

Test functions, evaluated at every point from the Floquet multipliers ``mu_i``:

* fold (a multiplier crossing +1): ``prod (mu_i - 1) = det(M - I)``;
* period doubling (-1): ``prod (mu_i + 1) = det(M + I)``;
* Neimark-Sacker (a complex pair crossing the unit circle): ``prod_{i<j} (mu_i mu_j - 1)``, kept
  only where the located point has a complex pair on the unit circle (not a neutral saddle).

A sign change between two points is located by the Illinois (regula falsi) method on the
arclength from the earlier point, each trial a corrected point. A change of the event sequence
(an impact appearing or disappearing: grazing) makes the multipliers jump; a sign change across
such a jump is reported as ``grazing``, not as a smooth bifurcation. At a period doubling the
period-``2n`` branch starts from the doubled orbit: predictor ``y* + ds v``, ``v`` the eigenvector
of the multiplier -1, tangent ``(v, 0)``, so the corrector lands on the new branch rather than on
the old one (which also solves the doubled problem).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gearmodels.analysis.orbits import Flow, ShootingError, floquet_multipliers
from gearmodels.settings import STEPS_PER_PERIOD, check_settings

KINDS = ("fold", "period_doubling", "neimark_sacker", "grazing")


@dataclass(frozen=True)
class ContinuationSettings:
    """Step control and stopping rules of :func:`continue_orbits`."""

    step: float = 0.01
    min_step: float = 1e-5
    max_step: float = 0.05
    max_points: int = 400
    max_period: int = 8
    steps_per_period: int = STEPS_PER_PERIOD.default
    tol: float = 1e-10
    max_newton: int = 8
    parameter_delta: float = 1e-6
    locate_tol: float = 1e-9

    def __post_init__(self):
        check_settings({"steps_per_period": self.steps_per_period})


@dataclass
class OrbitPoint:
    """A periodic orbit on a branch: the parameter value, the state at phase 0, the ``period``
    Poincare points, the Floquet multipliers and the number of switching events per orbit."""

    parameter: float
    state: np.ndarray
    poincare: np.ndarray
    multipliers: np.ndarray
    n_events: int
    bifurcation: str = ""
    #: the method's own unknowns (the state at phase 0 for shooting, the Fourier coefficients for
    #: harmonic balance), from which a branch switch starts
    unknowns: np.ndarray | None = field(default=None, repr=False)

    @property
    def stable(self) -> bool:
        return bool(np.all(np.abs(self.multipliers) < 1.0))


@dataclass
class Bifurcation:
    kind: str
    period: int
    branch: int
    point: OrbitPoint


@dataclass
class Branch:
    """The orbits of one period along one solution curve, in continuation order; ``parent`` is
    the branch it was switched from (None for the first) and ``end`` why it stopped."""

    period: int
    points: list[OrbitPoint] = field(default_factory=list)
    parent: int | None = None
    end: str = ""


def bifurcation_tests(mu: np.ndarray) -> np.ndarray:
    """(fold, period doubling, Neimark-Sacker) test functions of the multipliers ``mu``."""
    pairs = [mu[i] * mu[j] - 1.0 for i in range(mu.size) for j in range(i + 1, mu.size)]
    return np.array([np.prod(mu - 1.0).real, np.prod(mu + 1.0).real, np.prod(pairs).real])


@dataclass
class Corrected:
    """A corrected point ``u = (x, lam)`` of a branch: ``jac = dR/dx``, ``r_lam = dR/dlam``, the
    orbit and the corrector's iteration count."""

    u: np.ndarray
    jac: np.ndarray
    r_lam: np.ndarray
    point: OrbitPoint
    iterations: int


class BranchEquations:
    """The defining equations ``R(x, lam) = 0`` of a branch of period-``n`` orbits, ``x`` the
    method's unknowns: the corrector, the tangent and the continuation are the same for every
    method. A method provides ``evaluate`` (residual, ``dR/dx``, ``dR/dlam`` and what ``point``
    needs), ``point`` (the :class:`OrbitPoint` with its Floquet multipliers) and
    ``doubled_start``."""

    settings: ContinuationSettings

    def evaluate(self, u: np.ndarray, period: int):
        raise NotImplementedError

    def point(self, u: np.ndarray, context, period: int) -> OrbitPoint:
        raise NotImplementedError

    def doubled_start(self, bif: Bifurcation):
        """Predictor, tangent and period of the period-doubled branch at ``bif``."""
        raise NotImplementedError

    def correct(self, u_pred: np.ndarray, tangent: np.ndarray, period: int) -> Corrected | None:
        """Newton on ``R = 0``, ``tangent . (u - u_pred) = 0``; None when it fails."""
        u = u_pred.copy()
        for iteration in range(self.settings.max_newton + 1):
            try:
                residual, jac, r_lam, context = self.evaluate(u, period)
            except FloatingPointError:
                return None
            constraint = tangent @ (u - u_pred)
            if not np.all(np.isfinite(residual)):
                return None
            if max(np.abs(residual).max(), abs(constraint)) < self.settings.tol:
                try:
                    return Corrected(u, jac, r_lam, self.point(u, context, period), iteration)
                except FloatingPointError:
                    return None
            if iteration == self.settings.max_newton:
                return None
            try:
                u = u - np.linalg.solve(np.vstack([np.hstack([jac, r_lam[:, None]]), tangent]),
                                        np.append(residual, constraint))
            except np.linalg.LinAlgError:
                return None
        return None

    @staticmethod
    def tangent(at: Corrected, previous: np.ndarray) -> np.ndarray:
        """The unit null vector of ``[dR/dx, dR/dlam]`` on the side of ``previous``."""
        jac = np.vstack([np.hstack([at.jac, at.r_lam[:, None]]), previous])
        t = np.linalg.solve(jac, np.append(np.zeros(at.jac.shape[0]), 1.0))
        return t / np.linalg.norm(t)


class _Shooting(BranchEquations):
    """``R(y, lam) = P^n(y; lam) - y`` of the period-``n`` orbits of ``model`` in ``parameter``."""

    def __init__(self, model, params: dict, parameter: str, settings: ContinuationSettings):
        self.model, self.params, self.parameter, self.settings = model, dict(params), parameter, settings
        self.n_state = len(model.states)

    def flow(self, lam: float) -> Flow:
        return Flow(self.model, {**self.params, self.parameter: lam}, self.settings.steps_per_period)

    def evaluate(self, u: np.ndarray, period: int):
        """Residual, ``M - I``, ``dR/dlam`` and the run at ``u``."""
        y, lam = u[:-1], float(u[-1])
        run = self.flow(lam).run(y, period)
        delta = self.settings.parameter_delta * max(1.0, abs(lam))
        ahead = self.flow(lam + delta).run(y, period, variational=False).state
        behind = self.flow(lam - delta).run(y, period, variational=False).state
        return run.state - y, run.monodromy - np.eye(self.n_state), (ahead - behind) / (2.0 * delta), run

    def point(self, u: np.ndarray, run, period: int) -> OrbitPoint:
        return OrbitPoint(float(u[-1]), u[:-1].copy(), np.vstack([u[:-1], run.period_ends[:-1]]),
                          floquet_multipliers(run.monodromy), len(run.events), unknowns=u[:-1].copy())

    def doubled_start(self, bif: Bifurcation):
        """Predictor ``u* + ds t`` and tangent ``t = (v, 0)``, ``v`` the eigenvector of the
        multiplier -1; where the corrector from it lands on the old branch, ``t`` made orthogonal
        to the old branch's tangent, and smaller steps."""
        point, period = bif.point, 2 * bif.period
        u_star = np.append(point.state, point.parameter)
        _, jac, r_lam, run = self.evaluate(u_star, bif.period)
        mu, vectors = np.linalg.eig(run.monodromy)
        v = np.real(vectors[:, np.argmin(np.abs(mu + 1.0))])
        t = np.append(v / np.linalg.norm(v), 0.0)
        # the old branch, traversed twice, solves the doubled problem too and meets the constraint
        # t . (u - u_pred) = 0 a parameter ds / (t . its tangent) away: at multi_clearance's
        # P4 -> P8 doubling the corrector slid back onto it. Orthogonal to its tangent (regular at
        # a doubling: M - I is not singular) the constraint misses it to first order.
        old = self.tangent(Corrected(u_star, jac, r_lam, point, 0), np.append(np.zeros(v.size), 1.0))
        across = t - (t @ old) * old
        for direction in (t, across / np.linalg.norm(across)):
            for ds in self.settings.step * 0.5**np.arange(4):
                corrected = self.correct(u_star + ds * direction, direction, period)
                if corrected is not None and not _collapsed(corrected.point, period):
                    return u_star + ds * direction, direction, period
        return u_star + self.settings.step * t, t, period


def _near_unit_pair(mu: np.ndarray, tol: float = 1e-3) -> bool:
    return bool(np.any((np.abs(mu.imag) > tol) & (np.abs(np.abs(mu) - 1.0) < tol)))


def _critical(mu: np.ndarray, k: int, tol: float = 1e-6) -> bool:
    """Whether ``mu`` holds the critical multiplier of test ``k``: +1, -1 or a complex pair on the
    unit circle."""
    if k == 2:
        return _near_unit_pair(mu, tol)
    return bool(np.abs(mu - (1.0 if k == 0 else -1.0)).min() < tol)


def _trace(problem: BranchEquations, u0: np.ndarray, t0: np.ndarray, period: int, bounds, branch_index: int,
           first=None, origin: OrbitPoint | None = None):
    """Continue one branch from the orbit ``u0`` along ``t0``; returns the branch and its
    bifurcations. ``first``: an already corrected first point; ``origin``: the bifurcation point
    the branch starts from (its first point)."""
    s = problem.settings
    branch = Branch(period, [] if origin is None else [origin])
    found: list[Bifurcation] = []
    corrected = first or problem.correct(u0, t0, period)
    if corrected is None:
        branch.end = "no orbit at the start"
        return branch, found
    u, t = corrected.u, problem.tangent(corrected, t0)
    branch.points.append(corrected.point)
    tests = bifurcation_tests(branch.points[-1].multipliers)
    ds = s.step
    while True:
        if len(branch.points) >= s.max_points:
            branch.end = "maximum number of points"
            break
        step = problem.correct(u + ds * t, t, period)
        if step is None:
            ds *= 0.5
            if ds < s.min_step:
                branch.end = "step below the minimum (no convergence)"
                break
            continue
        u_new, lam, point = step.u, step.u[-1], step.point
        if not bounds[0] <= lam <= bounds[1]:
            # kept, so that the branch spans the whole window up to the bound
            branch.points.append(point)
            branch.end = f"parameter bound {bounds[0] if lam < bounds[0] else bounds[1]:g}"
            break
        if period > 1 and _collapsed(point, period):
            branch.end = f"merged into the period-{period // 2} branch"
            break
        new_tests = bifurcation_tests(point.multipliers)
        between = []
        for k in np.flatnonzero(np.sign(new_tests) != np.sign(tests)):
            located = _locate(problem, u, t, ds, period, k, tests[k], new_tests[k])
            if located is None:
                continue
            arclength, located = located
            kind = KINDS[k]
            # an event count that changes inside the step is a grazing only when the test jumped
            # across zero there; a located point with its critical multiplier is a smooth
            # bifurcation whose step also held a grazing (multi_clearance: a bearing contact ends
            # just after a period doubling)
            if (located.n_events != branch.points[-1].n_events or located.n_events != point.n_events) \
                    and not _critical(located.multipliers, k):
                kind = "grazing"
            elif kind == "neimark_sacker" and not _near_unit_pair(located.multipliers):
                continue  # a neutral saddle: real multipliers with product 1
            located.bifurcation = kind
            between.append((arclength, located))
        for _, located in sorted(between, key=lambda item: item[0]):
            branch.points.append(located)
            found.append(Bifurcation(located.bifurcation, period, branch_index, located))
        branch.points.append(point)
        t = problem.tangent(step, t)
        u, tests = u_new, new_tests
        ds = min(ds * 1.3, s.max_step) if step.iterations <= 3 else ds
    return branch, found


def _collapsed(point: OrbitPoint, period: int, tol: float = 1e-7) -> bool:
    half = point.poincare[period // 2]
    return bool(np.abs(half - point.state).max() < tol * (1.0 + np.abs(point.state).max()))


def _locate(problem: BranchEquations, u0, t0, ds, period, k, f_lo, f_hi):
    """``(arclength, point)`` between arclength 0 and ``ds`` from ``u0`` where test function ``k``
    vanishes (Illinois method, each trial a corrected point)."""
    a, b, fa, fb, side = 0.0, ds, f_lo, f_hi, 0
    best = None
    for _ in range(60):
        c = b - fb * (b - a) / (fb - fa)
        corrected = problem.correct(u0 + c * t0, t0, period)
        if corrected is None:
            return None
        best = corrected.point
        fc = bifurcation_tests(best.multipliers)[k]
        if abs(b - a) < problem.settings.locate_tol or fc == 0.0:
            break
        if np.sign(fc) == np.sign(fb):
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
        else:
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
        if abs(b - a) < problem.settings.locate_tol:
            break
    return c, best


@dataclass
class ContinuationResult:
    branches: list[Branch]
    bifurcations: list[Bifurcation]


def continue_orbits(model, params: dict, parameter: str, start: float, state, period: int = 1,
                    bounds=(-np.inf, np.inf), direction: float = 1.0,
                    settings: ContinuationSettings = ContinuationSettings()) -> ContinuationResult:
    """Continue the period-``period`` orbit through ``state`` (a guess at phase 0) at
    ``parameter = start`` in the direction of ``sign(direction)`` within ``bounds``, switching to
    the doubled branch at every period doubling up to ``settings.max_period``."""
    return continue_branches(_Shooting(model, params, parameter, settings), np.asarray(state, dtype=float), start,
                             period, bounds, direction, f"{parameter} = {start:g}")


def continue_branches(problem: BranchEquations, unknowns: np.ndarray, start: float, period: int, bounds,
                      direction: float, where: str) -> ContinuationResult:
    """The continuation of :func:`continue_orbits` for any method's ``problem``, from its
    ``unknowns`` (a guess) at ``start``; ``where`` names the start in the error of a failed one."""
    u0 = np.append(unknowns, float(start))
    along_parameter = np.append(np.zeros(unknowns.size), 1.0)
    # first point at fixed parameter (tangent (0, 1)), then the true tangent points the way asked
    first = problem.correct(u0, along_parameter, period)
    if first is None:
        raise ShootingError(f"no period-{period} orbit near the given state at {where}")
    t = problem.tangent(first, along_parameter)
    t = t if t[-1] * direction > 0 else -t
    branches, bifurcations = [], []
    queue = [(first.u, t, period, None, first, None)]
    while queue:
        u_start, t_start, n_period, parent, first_point, origin = queue.pop(0)
        index = len(branches)
        branch, found = _trace(problem, u_start, t_start, n_period, bounds, index, first_point, origin)
        branch.parent = parent
        branches.append(branch)
        bifurcations.extend(found)
        for bif in found:
            if bif.kind == "period_doubling" and 2 * n_period <= problem.settings.max_period:
                queue.append(problem.doubled_start(bif) + (index, None, _doubled(bif)))
    return ContinuationResult(branches, bifurcations)


def _doubled(bif: Bifurcation) -> OrbitPoint:
    """The period-doubling orbit as a member of the doubled branch (traversed twice)."""
    p = bif.point
    return OrbitPoint(p.parameter, p.state, np.vstack([p.poincare, p.poincare]), p.multipliers**2,
                      2 * p.n_events, bif.kind)


@dataclass(frozen=True)
class Window:
    """A parameter window with its coexisting orbits: ``orbits`` and ``stable`` count the
    branches' orbits present in it per period (e.g. ``{1: 1, 2: 1}``)."""

    start: float
    end: float
    orbits: dict
    stable: dict


def coexistence_windows(result: ContinuationResult, bounds) -> list[Window]:
    """The parameter windows between consecutive bifurcations, branch ends and stability changes,
    with the orbits present in each and which of them are stable (seed 002 Table 2's layout)."""
    edges = {float(bounds[0]), float(bounds[1])}
    for branch in result.branches:
        lam = [p.parameter for p in branch.points]
        if lam:
            edges.update((min(lam), max(lam)))
        for a, b in zip(branch.points[:-1], branch.points[1:]):
            if a.stable != b.stable and not (a.bifurcation or b.bifurcation):
                edges.add(0.5 * (a.parameter + b.parameter))  # a change the tests did not locate
    edges.update(b.point.parameter for b in result.bifurcations)
    edges = sorted(e for e in edges if bounds[0] <= e <= bounds[1])
    windows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        if hi - lo < 1e-12:
            continue
        mid = 0.5 * (lo + hi)
        orbits, stable = {}, {}
        for branch in result.branches:
            for a, b in zip(branch.points[:-1], branch.points[1:]):
                if min(a.parameter, b.parameter) <= mid < max(a.parameter, b.parameter):
                    orbits[branch.period] = orbits.get(branch.period, 0) + 1
                    # a bifurcation point is marginal: the other end tells the segment's stability
                    near = a if abs(a.parameter - mid) < abs(b.parameter - mid) else b
                    near = b if a.bifurcation else (a if b.bifurcation else near)
                    if near.stable:
                        stable[branch.period] = stable.get(branch.period, 0) + 1
        if orbits:
            windows.append(Window(lo, hi, dict(sorted(orbits.items())), dict(sorted(stable.items()))))
    return windows


__all__ = ["Bifurcation", "Branch", "BranchEquations", "ContinuationResult", "ContinuationSettings", "Corrected",
           "OrbitPoint", "Window", "coexistence_windows", "continue_branches", "continue_orbits", "bifurcation_tests"]
