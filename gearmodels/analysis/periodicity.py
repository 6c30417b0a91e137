"""Period detection on stroboscopic (Poincare) samples."""

from __future__ import annotations

import warnings

import numpy as np

NOT_PERIODIC = 0
DIVERGED = -1


def detect_period(poincare_x: np.ndarray, x_max: np.ndarray, x_min: np.ndarray,
                  max_period: int = 32, rtol: float = 1e-6, atol: float = 1e-9) -> np.ndarray:
    """Smallest n <= ``max_period`` with ``|x_{k+n} - x_k| <= tol`` for every kept sample k.

    ``poincare_x`` has shape ``(L, K)`` (the observable at the end of each kept period) and
    ``x_max``/``x_min`` the per-period extremes used for the scale: ``tol = rtol * mean(x_max -
    x_min) + atol``. Returns int16 ``(L,)``: the period, ``NOT_PERIODIC`` (0) where none was
    found, ``DIVERGED`` (-1) where the samples are not finite. Needs ``K >= 2 * max_period``.
    """
    n_lanes, kept = poincare_x.shape
    if kept < 2 * max_period:
        raise ValueError(f"need at least {2 * max_period} kept periods for max_period={max_period}, got {kept}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: diverged lanes
        scale = np.nanmean(x_max - x_min, axis=1)
    tol = rtol * np.nan_to_num(scale) + atol
    finite = np.isfinite(poincare_x).all(axis=1)
    period = np.where(finite, NOT_PERIODIC, DIVERGED).astype(np.int16)
    undecided = finite.copy()
    for n in range(1, max_period + 1):
        repeats = (np.abs(poincare_x[:, n:] - poincare_x[:, :-n]) <= tol[:, None]).all(axis=1)
        hit = undecided & repeats
        period[hit] = n
        undecided &= ~hit
    return period
