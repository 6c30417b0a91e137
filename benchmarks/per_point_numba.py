"""The SDOF sweep as a plain per-point numba loop: the baseline the lane kernel must beat by 5x.

This is what an obvious compiled implementation looks like: one point at a time, scalar RK4 with
the same 256 steps per forcing period as the kernel, and the stiffness and the forcing evaluated
with ``cos`` at every stage (the kernel tabulates them once per step phase instead). Points run
in parallel over numba's threads. Only the Fourier stiffness with one harmonic is covered.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _rhs(tau, x, v, par):
    omega, xi, b, f_m, f_h, kappa = par
    k = 1.0 + kappa * np.cos(omega * tau)
    if x > b:
        elastic = x - b
    elif x < -b:
        elastic = x + b
    else:
        elastic = 0.0
    return v, f_m + f_h * omega**2 * np.cos(omega * tau) - 2.0 * xi * v - k * elastic


@numba.njit(cache=True, parallel=True)
def sweep(omega, xi, b, f_m, f_h, kappa, steps_per_period, transient, kept):
    """Poincare states ``(n, kept, 2)`` and per-period node max/min of x ``(n, kept)``."""
    n = omega.shape[0]
    poincare = np.empty((n, kept, 2))
    x_max = np.empty((n, kept))
    x_min = np.empty((n, kept))
    for i in numba.prange(n):
        w = omega[i]
        h = 2.0 * np.pi / w / steps_per_period
        par = (w, xi, b, f_m, f_h, kappa)
        x = 0.0
        v = 0.0
        for p in range(transient + kept):
            hi = x
            lo = x
            for j in range(steps_per_period):
                tau = (p * steps_per_period + j) * h
                k1x, k1v = _rhs(tau, x, v, par)
                k2x, k2v = _rhs(tau + 0.5 * h, x + 0.5 * h * k1x, v + 0.5 * h * k1v, par)
                k3x, k3v = _rhs(tau + 0.5 * h, x + 0.5 * h * k2x, v + 0.5 * h * k2v, par)
                k4x, k4v = _rhs(tau + h, x + h * k3x, v + h * k3v, par)
                x += h / 6.0 * (k1x + 2.0 * (k2x + k3x) + k4x)
                v += h / 6.0 * (k1v + 2.0 * (k2v + k3v) + k4v)
                hi = max(hi, x)
                lo = min(lo, x)
            if p >= transient:
                poincare[i, p - transient, 0] = x
                poincare[i, p - transient, 1] = v
                x_max[i, p - transient] = hi
                x_min[i, p - transient] = lo
    return poincare, x_max, x_min
