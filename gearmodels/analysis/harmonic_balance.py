"""Harmonic balance with alternating frequency-time evaluation (HB-AFT): periodic orbits as truncated
Fourier series, their pseudo-arclength continuation in any scalar parameter, Floquet stability and
branch switching at period doubling: the second periodic-orbit method beside shooting
(:mod:`gearmodels.analysis.continuation`), with the same :class:`Branch` / :class:`Bifurcation` results.

A period-``n`` orbit of the first-order system ``y' = f(y, tau)`` (all states, so any model works
without per-model code: memory-free models whose field the kernels' ``rhs`` and ``jacobian``
evaluate) is written on the base frequency ``w = Omega / n`` as

    y(tau) = a_0 + sum_{k=1..H} (a_k cos(k w tau) + b_k sin(k w tau)),

its coefficients ``X`` the unknowns. The residual is ``R(X, lam) = w D X - P f(G X, tau_j)``:
``G`` synthesises the states at ``N`` samples ``tau_j = j T / N`` of the orbit's period (inverse
FFT), the model's field is evaluated there (:func:`gearmodels.kernels.orbit.orbit_field`, a
compiled loop), ``P`` projects it back onto the ``2H + 1`` basis functions (FFT, truncated) and
``D`` differentiates (``a_k -> k b_k``, ``b_k -> -k a_k``). The Jacobian is the AFT one,
``dR/dX = w D - P diag(J(y_j, tau_j)) G``, assembled from the discrete Fourier coefficients of the
sampled model Jacobian (a Toeplitz-plus-Hankel block per pair of states); it is the exact derivative
of the sampled residual wherever no sample sits on a switching surface. ``dR/dlam`` by central
differences. The non-smooth force (backlash, rectangular stiffness, contact-only damping) is only
sampled, so ``N`` should be well above ``2H + 1``; the truncation error then decays algebraically in
``H`` (the force's kinks), not exponentially.

Stability: the Floquet multipliers of the event-located flow's monodromy matrix (with saltation)
started from the balanced orbit's state at phase 0, not Hill's method: the flow resolves the
impacts and the field's jumps exactly, Hill's eigenvalues converge as slowly as the series and need
sorting out of ``n (2H + 1)`` spurious ones. Folds and period doublings are therefore found and
located by the same test functions on the multipliers as in shooting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gearmodels.analysis.continuation import (Bifurcation, BranchEquations, ContinuationResult, ContinuationSettings,
                                              Corrected, OrbitPoint, continue_branches)
from gearmodels.analysis.orbits import Flow, floquet_multipliers
from gearmodels.integrate import integrate_lanes
from gearmodels.settings import RK4Settings


def harmonics_needed(period: int) -> int:
    """The fewest harmonics of ``Omega / period`` a period-``period`` orbit needs: the forcing
    frequency ``Omega`` is harmonic ``period``."""
    return int(period)


def samples_needed(harmonics: int, period: int) -> int:
    """The fewest AFT samples per forcing period for ``harmonics`` harmonics of ``Omega / period``:
    ``N = period * samples >= 2 H + 1``."""
    return -(-(2 * int(harmonics) + 1) // int(period))


@dataclass(frozen=True)
class HarmonicBalanceSettings:
    """``harmonics``: ``H``, the harmonics of the base ``Omega / n`` of the start period ``n`` (a
    doubled branch of period ``m`` keeps ``H m / n`` harmonics of ``Omega / m``, the same highest
    frequency); ``samples``: AFT time samples per forcing period (``n samples`` per orbit)."""

    harmonics: int = 32
    samples: int = 512

    def check(self, period: int) -> None:
        """Refuse counts the period cannot be balanced with (a ValueError naming the setting)."""
        if isinstance(self.harmonics, bool) or not isinstance(self.harmonics, (int, np.integer)) \
                or self.harmonics < harmonics_needed(period):
            raise ValueError(f"harmonics = {self.harmonics!r} is below the period's need: allowed an integer "
                             f">= {harmonics_needed(period)} (the forcing frequency is harmonic {period} of "
                             f"Omega/{period})")
        need = samples_needed(self.harmonics, period)
        if isinstance(self.samples, bool) or not isinstance(self.samples, (int, np.integer)) or self.samples < need:
            raise ValueError(f"samples = {self.samples!r} is too few for {self.harmonics} harmonics: allowed an "
                             f"integer >= {need} (period x samples >= 2 harmonics + 1)")


def _to_complex(X: np.ndarray) -> np.ndarray:
    """``(n, 2H + 1)`` real coefficients -> ``(H + 1, n)`` one-sided complex ones ``c_k``."""
    c = np.empty((X.shape[0], (X.shape[1] + 1) // 2), dtype=complex)
    c[:, 0] = X[:, 0]
    c[:, 1:] = 0.5 * (X[:, 1::2] - 1j * X[:, 2::2])
    return c.T


def _real_rows(z: np.ndarray) -> np.ndarray:
    """One-sided complex coefficients (axis 0: ``k = 0..H``) -> real rows ``a_0, a_1, b_1, ...``."""
    out = np.empty((2 * z.shape[0] - 1,) + z.shape[1:])
    out[0] = z[0].real
    out[1::2] = 2.0 * z[1:].real
    out[2::2] = -2.0 * z[1:].imag
    return out


class _Basis:
    """The AFT transforms of ``H`` harmonics on ``N`` samples."""

    def __init__(self, harmonics: int, samples: int):
        self.H, self.N = harmonics, samples
        k = np.arange(harmonics + 1)
        l = np.arange(1, harmonics + 1)
        self.minus = (k[:, None] - l[None, :]) % samples
        self.plus = (k[:, None] + l[None, :]) % samples
        derivative = np.zeros((2 * harmonics + 1, 2 * harmonics + 1))
        derivative[2 * l - 1, 2 * l] = l
        derivative[2 * l, 2 * l - 1] = -l
        self.derivative = derivative

    def synthesis(self, X: np.ndarray) -> np.ndarray:
        """The states ``(N, n)`` at the samples of coefficients ``X`` ``(n, 2H + 1)``."""
        c = np.zeros((self.N // 2 + 1, X.shape[0]), dtype=complex)
        c[: self.H + 1] = _to_complex(X)
        return np.fft.irfft(c * self.N, n=self.N, axis=0)

    def analysis(self, F: np.ndarray) -> np.ndarray:
        """Real coefficients ``(n, 2H + 1)`` of samples ``F`` ``(N, n)``, truncated at ``H``."""
        return _real_rows(np.fft.rfft(F, axis=0)[: self.H + 1] / self.N).T

    def jacobian(self, J: np.ndarray) -> np.ndarray:
        """``P diag(J_ab(tau_j)) G`` for every pair of states, ``(n (2H + 1), n (2H + 1))``: the
        product's coefficient ``k`` is ``sum_l j_(k-l) c_l`` in complex form, ``j_m`` the discrete
        Fourier coefficients of the samples (indices mod N: exactly the sampled product)."""
        j = np.fft.fft(J, axis=0) / self.N  # (N, n, n)
        n, width = J.shape[1], 2 * self.H + 1
        columns = np.empty((self.H + 1, width, n, n), dtype=complex)
        columns[:, 0] = j[: self.H + 1]
        columns[:, 1::2] = 0.5 * (j[self.minus] + j[self.plus])
        columns[:, 2::2] = -0.5j * (j[self.minus] - j[self.plus])
        block = _real_rows(columns)  # (rows, columns, a, b)
        return block.transpose(2, 0, 3, 1).reshape(n * width, n * width)


class _Balance(BranchEquations):
    """``R(X, lam) = 0`` of the period-``n`` orbits of ``model`` in ``parameter`` by HB-AFT."""

    def __init__(self, model, params: dict, parameter: str, settings: ContinuationSettings,
                 balance: HarmonicBalanceSettings, period: int):
        balance.check(period)
        if model.has_memory:
            raise ValueError(f"model {model.name!r} has memory states, which harmonic balance cannot represent")
        self.model, self.params, self.parameter = model, dict(params), parameter
        self.settings, self.balance, self.base_period = settings, balance, int(period)
        self.n_state = len(model.states)
        self._field = model.kernels.orbit.field
        self._bases: dict[int, _Basis] = {}

    def basis(self, period: int) -> _Basis:
        if period not in self._bases:
            self._bases[period] = _Basis(self.balance.harmonics * period // self.base_period,
                                         self.balance.samples * period)
        return self._bases[period]

    def params_at(self, lam: float) -> dict:
        return {**self.params, self.parameter: lam}

    def _sampled(self, lam: float, period: int):
        """The kernel constants, the tables at the samples ``(N, n_tables)`` and ``w = Omega / n``."""
        lanes = self.model.lane_arrays({k: (list(v) if isinstance(v, (list, tuple, np.ndarray)) else v)
                                        for k, v in self.params_at(lam).items()})
        per_period = self.balance.samples
        # the forcing phase of sample j is j / samples cycles: the tables repeat every forcing period
        tables = self.model.coefficients(lanes, (np.arange(per_period) / per_period)[:, None])[..., 0].T
        constants = np.ascontiguousarray(self.model.kernel_constants(lanes)[:, 0])
        return constants, np.ascontiguousarray(np.tile(tables, (period, 1))), float(lanes[self.model.frequency][0]) / period

    def residual(self, X: np.ndarray, lam: float, period: int, jacobian: bool = True):
        """``R`` (flat), ``dR/dX`` (or None) and the states at the samples."""
        basis = self.basis(period)
        constants, tables, w = self._sampled(lam, period)
        Y = np.ascontiguousarray(basis.synthesis(X))
        F, J = np.empty_like(Y), np.empty((Y.shape[0], self.n_state, self.n_state))
        self._field(Y, constants, tables, F, J)
        if not (np.all(np.isfinite(F)) and np.abs(Y).max() <= 1e12):
            raise FloatingPointError("the balanced orbit left the finite range")
        R = (w * X @ basis.derivative.T - basis.analysis(F)).ravel()
        if not jacobian:
            return R, None, Y
        jac = np.kron(np.eye(self.n_state), w * basis.derivative) - basis.jacobian(J)
        return R, jac, Y

    def evaluate(self, u: np.ndarray, period: int):
        lam = float(u[-1])
        X = u[:-1].reshape(self.n_state, -1)
        R, jac, Y = self.residual(X, lam, period)
        delta = self.settings.parameter_delta * max(1.0, abs(lam))
        r_lam = (self.residual(X, lam + delta, period, False)[0]
                 - self.residual(X, lam - delta, period, False)[0]) / (2.0 * delta)
        return R, jac, r_lam, Y

    def point(self, u: np.ndarray, Y, period: int) -> OrbitPoint:
        lam = float(u[-1])
        poincare = Y[:: self.balance.samples][:period].copy()
        run = Flow(self.model, self.params_at(lam), self.settings.steps_per_period).run(poincare[0], period)
        return OrbitPoint(lam, poincare[0].copy(), poincare, floquet_multipliers(run.monodromy), len(run.events),
                          unknowns=u[:-1].copy())

    def doubled_start(self, bif: Bifurcation):
        """The orbit on the doubled base (harmonic ``k`` -> ``2k``), predictor ``X* + ds v`` and
        tangent ``(v, 0)``: ``v`` the null vector of the doubled Jacobian's odd-harmonic block (the
        doubled orbit has even harmonics only, so its Jacobian couples odd with odd: the block's
        null vector is the antiperiodic Floquet solution of the multiplier -1)."""
        period = 2 * bif.period
        X = bif.point.unknowns.reshape(self.n_state, -1)
        doubled = np.zeros((self.n_state, 2 * self.basis(period).H + 1))
        doubled[:, 0] = X[:, 0]
        doubled[:, 3::4], doubled[:, 4::4] = X[:, 1::2], X[:, 2::2]
        jac = self.residual(doubled, bif.point.parameter, period)[1]
        odd = np.zeros(doubled.shape, dtype=bool)
        odd[:, 1::4] = odd[:, 2::4] = True
        odd = odd.ravel()
        v = np.zeros(odd.size)
        v[odd] = np.linalg.svd(jac[np.ix_(odd, odd)])[2][-1]
        t = np.append(v, 0.0)
        return np.append(doubled.ravel(), bif.point.parameter) + self.settings.step * t, t, period


def _start_coefficients(model, params: dict, state, period: int, balance: HarmonicBalanceSettings) -> np.ndarray:
    """Coefficients of the trajectory from ``state`` at phase 0 over ``period`` forcing periods (the
    lane kernel's uniform samples): the Newton guess of an orbit given by a state, as shooting takes it."""
    settings = RK4Settings(steps_per_period=balance.samples, transient_periods=0, kept_periods=period)
    series = integrate_lanes(model, params, settings, np.asarray(state, dtype=float), series_lanes=(0,)).series[0]
    return _Basis(balance.harmonics, balance.samples * period).analysis(series)


def balanced_orbit(model, params: dict, state, period: int = 1,
                   balance: HarmonicBalanceSettings = HarmonicBalanceSettings(),
                   settings: ContinuationSettings = ContinuationSettings()) -> Corrected:
    """The period-``period`` orbit of ``model`` at ``params`` by HB-AFT from the trajectory through
    ``state`` (phase 0): ``.u`` the coefficients (``n_state x (2H + 1)``, flat, then the frequency),
    ``.point`` the :class:`OrbitPoint` with the Floquet multipliers, ``.jac`` the AFT Jacobian."""
    problem = _Balance(model, params, model.frequency, settings, balance, period)
    guess = _start_coefficients(model, params, state, period, balance).ravel()
    u0 = np.append(guess, float(params[model.frequency]))
    corrected = problem.correct(u0, np.append(np.zeros(guess.size), 1.0), period)
    if corrected is None:
        raise ValueError(f"harmonic balance did not converge for a period-{period} orbit")
    return corrected


def continue_harmonic_balance(model, params: dict, parameter: str, start: float, state, period: int = 1,
                              bounds=(-np.inf, np.inf), direction: float = 1.0,
                              settings: ContinuationSettings = ContinuationSettings(),
                              balance: HarmonicBalanceSettings = HarmonicBalanceSettings()) -> ContinuationResult:
    """:func:`gearmodels.analysis.continuation.continue_orbits` by harmonic balance: the same call and
    result, the orbit through ``state`` (phase 0) at ``parameter = start`` balanced with
    ``balance.harmonics`` harmonics of ``Omega / period`` on ``balance.samples`` samples per forcing
    period, continued within ``bounds``, doubled branches switched up to ``settings.max_period``."""
    problem = _Balance(model, params, parameter, settings, balance, period)
    guess = _start_coefficients(model, problem.params_at(start), state, period, balance).ravel()
    return continue_branches(problem, guess, start, period, bounds, direction,
                             f"{parameter} = {start:g} by harmonic balance")


__all__ = ["HarmonicBalanceSettings", "balanced_orbit", "continue_harmonic_balance", "harmonics_needed",
           "samples_needed"]
