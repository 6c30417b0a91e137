"""Time-varying backlash and the backlash function, shared by every model with a backlash (seed 000).

Seed 000 writes the half backlash as ``b_n(t) = b_0 (1 + alpha sin(omega t))``, dimensionless
``b(tau) = b (1 + alpha sin(Omega tau))``: it varies at the mesh frequency, so the forcing period
stays the mesh period and the stroboscopic section still samples one point per period. Phases are
in mesh cycles (``s = Omega tau / 2 pi``), lanes on the last axis.
"""

from __future__ import annotations

import numba
import numpy as np

from gearmodels.params import Param

BACKLASH_ALPHA = Param(
    name="backlash_alpha", default=0.0, long_name="relative amplitude alpha of the time-varying backlash",
    lower=0.0, upper=1.0, upper_open=True, symbol=r"$\alpha$")


def time_varying_backlash(b: np.ndarray, alpha: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Half backlash ``b (1 + alpha sin(2 pi s))`` at ``phase`` (cycles, shape ``(..., L)``).

    ``alpha < 1`` keeps it positive, so the backlash function never sees a negative clearance.
    """
    return b * (1.0 + alpha * np.sin(2.0 * np.pi * phase))


def backlash_function(x: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The elastic deflection ``f(x, b)``: ``x - b`` (x > b), 0 (|x| <= b), ``x + b`` (x < -b), for b >= 0."""
    return x - np.clip(x, -b, b)


def contact_state(x: np.ndarray, b: np.ndarray) -> np.ndarray:
    """1 in drive-side contact (``x > b``), 0 inside the clearance, -1 in back-side contact (``x < -b``);
    NaN for a NaN state (a diverged lane's records)."""
    return np.sign(backlash_function(x, b))


@numba.njit(cache=True, nogil=True, inline="always")
def deflection(x, b):
    """The backlash function ``f(x, b)`` of one lane as a select (exact, branch-free), for b >= 0."""
    return x - max(-b, min(x, b))


@numba.njit(cache=True, nogil=True, inline="always")
def clearance_surfaces(x, b):
    """The two switching functions of a clearance, ``x - b`` and ``x + b``: the backlash function
    has its kinks (and contact-only damping its jumps) where they vanish."""
    return x - b, x + b
