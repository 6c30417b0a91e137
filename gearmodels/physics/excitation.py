"""The mean load and the static-transmission-error excitation, declared once for the models that
share seed 003's dimensionless form: ``f_m + f_h Omega^2 cos(Omega tau + phi)``, with the load given
either directly or as the force ratio ``Delta = f_m / f_h`` (seed 003's light 0.5 and heavy 2).
"""

from __future__ import annotations

import numpy as np

from gearmodels.params import Param

LOAD_PARAMS = (
    Param("f_m", 0.1, "dimensionless mean load", lower=0.0, symbol=r"$f_m$"),
    Param("force_ratio", None, "force ratio Delta = f_m / f_h (sets f_m when given)",
          lower=0.0, optional=True, symbol=r"$\Delta$"),
    Param("f_h", 0.1, "dimensionless static-transmission-error amplitude", lower=0.0, symbol=r"$f_h$"),
    Param("phi", 0.0, "phase of the transmission-error excitation", "rad"),
)


def apply_force_ratio(lanes: dict) -> dict:
    """``f_m = Delta f_h`` in the lanes that give a force ratio; ``f_m`` is ignored there."""
    given = np.isfinite(lanes["force_ratio"])
    lanes["f_m"] = np.where(given, lanes["force_ratio"] * lanes["f_h"], lanes["f_m"])
    return lanes


def transmission_error_force(lanes: dict, phase: np.ndarray) -> np.ndarray:
    """``f_m + f_h Omega^2 cos(2 pi s + phi)`` at ``phase`` ``s`` (cycles, lanes last)."""
    return lanes["f_m"] + lanes["f_h"] * lanes["Omega"]**2 * np.cos(2.0 * np.pi * phase + lanes["phi"])
