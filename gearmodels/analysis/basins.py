"""Attractors reached from many initial states, and the basin of each.

A periodic point's attractor is the cycle of its last ``n`` stroboscopic samples (period ``n``).
Two points reach the same attractor when their cycles agree, up to where the cycle starts (the
same period-n orbit is entered at any of its n phases), within a tolerance relative to the
response swing: ``min_k max |C_p - roll(C_q, k)| <= tolerance * swing``. Points are grouped
greedily in index order against the first point of each group; attractors of one period are then
named by basin size, ``P1-a`` the largest, ``P1`` alone when a period has one attractor.
Non-periodic points (chaotic, quasi-periodic or a period above the detection limit) make one
basin, ``not periodic``, and diverged points another.
"""

from __future__ import annotations

import string
import warnings
from dataclasses import dataclass

import numpy as np

from gearmodels.analysis.periodicity import DIVERGED, NOT_PERIODIC

NOT_PERIODIC_LABEL = "not periodic"
DIVERGED_LABEL = "diverged"
NOT_COMPUTED_LABEL = "not computed"


@dataclass(frozen=True)
class Attractor:
    label: str
    period: int  # n >= 1, NOT_PERIODIC, DIVERGED, or below (not computed)
    points: int  # size of its basin, in points
    cycle: np.ndarray  # (period, n_state): the kept cycle of the group's first point; empty otherwise


def cycle_distance(cycles: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``min_k max |cycles - roll(reference, k)|`` over the cycle's phase shifts ``k``.

    ``cycles`` is ``(m, n, n_state)``, ``reference`` ``(n, n_state)``; returns ``(m,)``.
    """
    n = reference.shape[0]
    shifted = np.stack([np.roll(reference, k, axis=0) for k in range(n)])  # (n, n, n_state)
    return np.abs(cycles[:, None] - shifted[None]).max(axis=(2, 3)).min(axis=1)


def identify_attractors(poincare: np.ndarray, period: np.ndarray, x_max: np.ndarray, x_min: np.ndarray,
                        tolerance: float = 1e-3) -> tuple[np.ndarray, list[Attractor]]:
    """Label every point by the attractor it reached.

    ``poincare`` is ``(P, K, n_state)`` (stroboscopic samples), ``period`` ``(P,)`` as
    ``detect_period`` gives it, ``x_max``/``x_min`` ``(P, K)`` the per-period extremes whose mean
    difference over the finite points is the swing the tolerance is relative to. Returns the
    index into the attractor list of every point ``(P,)`` and the list: periodic attractors by
    period then basin size, then the not-periodic, diverged and not-computed groups present.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN: every point diverged
        swing = np.nanmean(x_max - x_min)
    tol = tolerance * (swing if np.isfinite(swing) and swing > 0 else 1.0)
    labels = np.full(period.shape, -1, dtype=np.int64)
    found: list[tuple[int, np.ndarray, np.ndarray]] = []  # (period, cycle, member mask)
    for n in sorted(int(p) for p in np.unique(period) if p >= 1):
        members = np.flatnonzero(period == n)
        cycles = poincare[members, -n:, :]
        groups = []
        unassigned = np.ones(members.size, dtype=bool)
        while unassigned.any():
            first = np.flatnonzero(unassigned)[0]
            close = unassigned & (cycle_distance(cycles, cycles[first]) <= tol)
            groups.append((cycles[first], members[close]))
            unassigned &= ~close
        groups.sort(key=lambda g: -g[1].size)  # stable: equal basins keep index order
        for cycle, idx in groups:
            found.append((n, cycle, idx))
    attractors = []
    for n in sorted({f[0] for f in found}):
        of_n = [f for f in found if f[0] == n]
        for i, (_, cycle, idx) in enumerate(of_n):
            suffix = "" if len(of_n) == 1 else "-" + (string.ascii_lowercase[i] if i < 26 else str(i + 1))
            labels[idx] = len(attractors)
            attractors.append(Attractor(f"P{n}{suffix}", n, idx.size, cycle))
    n_state = poincare.shape[2]
    for code, label in ((NOT_PERIODIC, NOT_PERIODIC_LABEL), (DIVERGED, DIVERGED_LABEL)):
        idx = np.flatnonzero(period == code)
        if idx.size:
            labels[idx] = len(attractors)
            attractors.append(Attractor(label, code, idx.size, np.empty((0, n_state))))
    rest = np.flatnonzero(labels < 0)  # not computed
    if rest.size:
        labels[rest] = len(attractors)
        attractors.append(Attractor(NOT_COMPUTED_LABEL, int(period[rest[0]]), rest.size, np.empty((0, n_state))))
    return labels, attractors
