"""Dimensionless time-varying mesh stiffness k(tau), normalised to mean 1.

Phases are in mesh cycles: ``s = Omega tau / (2 pi)``, so one forcing period is ``s`` in [0, 1).
Arrays follow the integrator's convention of lanes on the last axis.

Two waves are provided:

* Fourier: ``k = 1 + sum_r kappa_r cos(2 pi r s + psi_r)`` (seed 003 eq. 5, seed 002 sec. 3.1).
* Rectangular: two tooth pairs in contact for the first ``eps - 1`` of each mesh cycle, one pair
  for the remaining ``2 - eps`` (seed 000), with double/single stiffness ratio ``q``. The two
  levels are scaled so that the cycle mean is exactly 1:
  ``k_single (2 - eps) + q k_single (eps - 1) = 1``.
"""

from __future__ import annotations

import numpy as np

from gearmodels.params import Harmonics, Param, ParameterError

#: the Fourier wave's parameters, declared once for every model that offers it
FOURIER_HARMONICS = (
    Harmonics("kappa", (0.2,), Param("kappa", 0.0, "stiffness harmonic amplitude", lower=0.0),
              "relative amplitudes kappa_r of the Fourier stiffness harmonics"),
    Harmonics("psi", (0.0,), Param("psi", 0.0, "stiffness harmonic phase", "rad"),
              "phases psi_r of the Fourier stiffness harmonics", "rad"),
)


def fourier_stiffness(phase: np.ndarray, kappa: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """k at ``phase`` (cycles, shape ``(..., L)``) for amplitudes/phases of shape ``(R, L)``."""
    k = np.ones_like(phase, dtype=float)
    for r in range(kappa.shape[0]):
        k += kappa[r] * np.cos(2.0 * np.pi * (r + 1) * phase + psi[r])
    return k


def check_fourier_harmonics(lanes: dict, applies: np.ndarray | bool = True) -> None:
    """Refuse phases without amplitudes, and amplitudes that would make k negative, in the lanes
    where the Fourier wave ``applies``."""
    if lanes["psi"].shape[0] > lanes["kappa"].shape[0]:
        raise ParameterError("psi has more entries than kappa: allowed one phase per stiffness harmonic", "psi")
    if np.any(applies & (lanes["kappa"].sum(axis=0) >= 1.0)):
        raise ParameterError("kappa sums to >= 1, so k(tau) would become negative: allowed sum(kappa) < 1", "kappa")


def lanes_fourier_stiffness(lanes: dict, phase: np.ndarray) -> np.ndarray:
    """k at ``phase`` (cycles, ``(M, 3, L)`` stage phases) from the lanes' ``kappa`` and ``psi``
    (fewer phases than amplitudes: the missing phases are 0)."""
    psi = np.zeros_like(lanes["kappa"])
    psi[: lanes["psi"].shape[0]] = lanes["psi"]
    return fourier_stiffness(phase, lanes["kappa"][:, None, None, :], psi[:, None, None, :])


def rectangular_levels(contact_ratio, stiffness_ratio):
    """(single-pair, double-pair) stiffness levels of the mean-1 rectangular wave."""
    contact_ratio = np.asarray(contact_ratio, dtype=float)
    k_single = 1.0 / ((2.0 - contact_ratio) + stiffness_ratio * (contact_ratio - 1.0))
    return k_single, stiffness_ratio * k_single


def rectangular_switch_phase(contact_ratio):
    """Phase (cycles) at which double contact ends; it starts at phase 0 of every cycle."""
    return np.asarray(contact_ratio, dtype=float) - 1.0


def rectangular_stiffness(phase: np.ndarray, contact_ratio, stiffness_ratio) -> np.ndarray:
    """k at ``phase`` (cycles). At a switching instant the value after the switch is returned."""
    k_single, k_double = rectangular_levels(contact_ratio, stiffness_ratio)
    in_double = np.mod(phase, 1.0) < rectangular_switch_phase(contact_ratio)
    return np.where(in_double, k_double, k_single)
