"""Seed 001's dissipative mesh force: Pereira, Ramalho & Ambrosio's internal-cylinder contact law with a
Lankarani-Nikravesh hysteresis factor, alone or in series with the teeth's linear compliance.

* The law (C. M. Pereira, A. L. Ramalho, J. A. Ambrosio, "A critical overview of internal and external
  cylinder contact force models", Nonlinear Dyn. 63 (2011) 681-697), for two internal cylinders of
  radial clearance ``dR`` pressed together over a length ``L`` (the face width: a line contact):
  ``F = (a dR + b) L E* (delta / dR)^n``, ``a = 0.965``, ``b = 0.0965 mm``, ``n = Y dR^-0.005`` with
  ``dR`` in mm and ``Y = 1.51 ln(1000 dR)^-0.151`` (0.005 <= dR < 0.34954 mm), ``Y = 0.0151 dR + 1.151``
  (0.34954 <= dR <= 10 mm); fitted on 0.005 <= dR <= 10 mm only. ``E*`` is the contact modulus,
  ``E / (2 (1 - nu^2))`` for one material. In SI ``F = K delta^n`` with ``K = (a dR + b) L E* / dR^n``.
* The clearance that plays ``dR`` is the mesh's nominal backlash, not the flanks' conformity
  ``rho_2 - rho_1 = a_w sin(alpha_w)`` (54 mm for seed 001's pair, outside the fit): docs/models.md,
  "Contact law", gives the numbers.
* In series with the teeth: ``d = F / k_t + (F / K)^(1/n)`` for a total penetration ``d`` and the
  teeth's bending + shear + axial + foundation stiffness ``k_t`` (the law in place of the potential-
  energy stiffness's Hertz term), solved for ``F`` by Newton (:func:`series_force`).
* Hysteresis: ``F (1 + chi v / v_minus)``, ``v`` the penetration rate, ``v_minus`` its value when the
  contact began, ``chi = 3 (1 - c_e^2) / 4``. An isolated impact then rebounds with the restitution
  ``e`` of ``chi (1 + e) = ln((1 + chi) / (1 - chi e))`` (any elastic law; derivation in docs/models.md),
  not ``c_e``: :func:`effective_restitution`, and :func:`chi_for_restitution` for a factor that gives
  ``c_e`` exactly.

The NumPy functions and their numba twins (``*_scalar``, for the kernels) are one definition each, as
:func:`gearmodels.gear.drive_flash` is. SI units; dimensionless constants by
:func:`dimensionless_contact_constants`.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.optimize import brentq

from gearmodels.physics.friction import reduced_modulus

#: Pereira et al.'s internal-contact coefficients: ``a`` (dimensionless) and ``b`` (m, their 0.0965 mm)
PEREIRA_A = 0.965
PEREIRA_B = 0.0965e-3
#: the clearances (m) the law was fitted on, and where Y's two fits meet (continuous there to 1e-5)
CLEARANCE_RANGE = (5e-6, 10e-3)
Y_BREAK = 0.34954e-3

#: Newton iterations of the series solve: from above it reaches 1e-15 in 5 (4: 2e-13), measured over stiffness
#: ratios 1e-12..1e12 and exponents 1..2, tests/test_contact_law.py); the bound only ends a NaN input
SERIES_MAX_ITERATIONS = 12
SERIES_TOLERANCE = 1e-14

#: the restitution coefficients the hysteresis factor accepts: c_e = 1 is elastic, c_e -> 0 keeps
#: chi < 3/4, so the factor stays positive through the rebound (1 - chi e > 0)
RESTITUTION_RANGE = "0 < c_e <= 1"


def check_clearance(clearance, name: str = "clearance") -> None:
    """Refuse a clearance (m) outside the range Pereira et al. fitted the law on."""
    values = np.asarray(clearance, dtype=float)
    low, high = CLEARANCE_RANGE
    outside = ~((values >= low) & (values <= high))
    if np.any(outside):
        raise ValueError(f"{name} = {values[outside].flat[0]!r} m: allowed {low:g} <= {name} <= {high:g} m "
                         "(the clearances of Pereira et al.'s contact-law fit)")


def check_restitution(restitution, name: str = "restitution") -> None:
    """Refuse a coefficient of restitution outside ``0 < c_e <= 1``."""
    values = np.asarray(restitution, dtype=float)
    outside = ~((values > 0.0) & (values <= 1.0))
    if np.any(outside):
        raise ValueError(f"{name} = {values[outside].flat[0]!r}: allowed {RESTITUTION_RANGE.replace('c_e', name)}")


def pereira_exponent(clearance):
    """The law's exponent ``n = Y dR^-0.005`` (``dR`` in mm) at clearances (m) inside the fitted range."""
    check_clearance(clearance)
    millimetres = np.asarray(clearance, dtype=float) * 1e3
    y = np.where(millimetres < Y_BREAK * 1e3, 1.51 * np.log(1e3 * millimetres) ** -0.151,
                 0.0151 * millimetres + 1.151)
    return y * millimetres**-0.005


def pereira_constants(clearance, face_width, E, nu):
    """``(K, n)`` of the law ``F = K delta^n`` (N, m) for a clearance (m), the face width ``L`` (m) of
    the line contact and one material's ``E`` (Pa) and ``nu`` for both bodies."""
    exponent = pereira_exponent(clearance)
    clearance = np.asarray(clearance, dtype=float)
    coefficient = (PEREIRA_A * clearance + PEREIRA_B) * face_width * reduced_modulus(E, nu, E, nu) / clearance**exponent
    return coefficient, exponent


def dimensionless_contact_constants(clearance, face_width, E, nu, length_scale, stiffness_scale):
    """``(kappa, n)`` of the law in the kernels' units, lengths over ``length_scale`` (``b_c``, m) and
    forces over ``stiffness_scale * length_scale`` (``K b_c``, N): ``F / (K b_c) = kappa (delta / b_c)^n``,
    ``kappa = K_law b_c^(n - 1) / K``. The teeth's dimensionless stiffness is ``k_t / K`` likewise."""
    coefficient, exponent = pereira_constants(clearance, face_width, E, nu)
    return coefficient * length_scale ** (exponent - 1.0) / stiffness_scale, exponent


def power_law_force(penetration, coefficient, exponent):
    """``K delta^n`` of the penetration (0 apart): the law alone, in any consistent units."""
    return coefficient * np.maximum(penetration, 0.0) ** exponent


def hysteresis_factor(rate, approach_rate, chi):
    """The factor ``1 + chi v / v_minus`` for the penetration rate ``v`` and the approach rate
    ``v_minus > 0`` at the start of the contact."""
    return 1.0 + chi * rate / approach_rate


def lankarani_nikravesh_chi(restitution):
    """Lankarani and Nikravesh's ``chi = 3 (1 - c_e^2) / 4``."""
    return 0.75 * (1.0 - np.asarray(restitution, dtype=float) ** 2)


power_law_force_scalar = numba.njit(cache=True, nogil=True, inline="always")(power_law_force)
hysteresis_factor_scalar = numba.njit(cache=True, nogil=True, inline="always")(hysteresis_factor)


# called, not inlined: a model inlined into the kernel's RK4 and crossing bodies would otherwise
# copy the Newton loop into every call site (numba's IR inliner then needs minutes and gigabytes)
@numba.njit(cache=True, nogil=True)
def series_force(penetration, tooth_stiffness, coefficient, exponent):
    """``(F, dF/dd)`` of the law ``K delta_c^n`` (``n >= 1``) in series with a linear spring ``k_t``
    at the total penetration ``d``: ``d = F / k_t + delta_c``, ``F = K delta_c^n``; ``(0, 0)`` for
    ``d <= 0``, NaN for a NaN ``d``. Any consistent units (SI, or the dimensionless ``kappa`` and ``k_t / K``).

    Newton on the contact's share ``u = delta_c``: ``h(u) = (K / k_t) u^n + u - d`` is convex and
    increasing, so from a start above the root every step is downwards and none overshoots. Both
    ``d`` and ``(k_t d / K)^(1/n)`` exceed the root and their minimum is within a factor 2 of it.
    """
    if penetration <= 0.0:
        return 0.0, 0.0
    compliance_ratio = coefficient / tooth_stiffness
    share = min(penetration, (tooth_stiffness * penetration / coefficient) ** (1.0 / exponent))
    for _ in range(SERIES_MAX_ITERATIONS):
        tooth_deflection = compliance_ratio * share**exponent
        step = (tooth_deflection + share - penetration) / (exponent * tooth_deflection / share + 1.0)
        share -= step
        if step <= SERIES_TOLERANCE * share:
            break
    force = coefficient * share**exponent
    contact_stiffness = exponent * force / share
    # as a compliance sum, so that rigid teeth (k_t = inf) leave the law's own tangent
    return force, contact_stiffness / (1.0 + contact_stiffness / tooth_stiffness)


def series_contact_force(penetration, tooth_stiffness, coefficient, exponent):
    """:func:`series_force` over arrays (broadcast): ``(F, dF/dd)``, for checks and post-processing."""
    return np.vectorize(series_force, otypes=[float, float])(penetration, tooth_stiffness, coefficient, exponent)


def series_potential(penetration, tooth_stiffness, coefficient, exponent):
    """The elastic energy stored at the total penetration ``d`` of :func:`series_force`'s springs,
    ``F^2 / (2 k_t) + K delta_c^(n+1) / (n+1)`` (0 apart), and its derivative in the teeth's
    stiffness at fixed ``d``, ``F^2 / (2 k_t^2)`` (the energy is the minimum over the split of ``d``,
    so only the teeth's explicit term moves): the parametric work a time-varying ``k_t`` does.
    Arrays broadcast; any consistent units."""
    force, _ = series_contact_force(penetration, tooth_stiffness, coefficient, exponent)
    share = (force / coefficient) ** (1.0 / exponent)
    energy = 0.5 * force**2 / tooth_stiffness + force * share / (exponent + 1.0)
    return energy, 0.5 * (force / tooth_stiffness) ** 2


def _restitution_of_chi(chi: float) -> float:
    """The root ``e`` in (0, 1] of ``chi (1 + e) = ln((1 + chi) / (1 - chi e))`` (``e = -1`` is the
    other one); ``1`` at ``chi = 0``. The residual falls with ``e``, positive at 0 and negative at
    ``min(1, 1/chi)`` (where ``1 - chi e`` vanishes, for the large ``chi`` of small restitutions)."""
    if chi == 0.0:
        return 1.0
    return brentq(lambda e: chi * (1.0 + e) - np.log1p(chi) + np.log1p(-chi * e), 0.0, min(1.0, (1.0 - 1e-15) / chi),
                  xtol=1e-16, rtol=4 * np.finfo(float).eps)


def effective_restitution(restitution):
    """The restitution an isolated impact under the Lankarani-Nikravesh factor of ``c_e`` rebounds with."""
    check_restitution(restitution)
    return np.vectorize(_restitution_of_chi, otypes=[float])(lankarani_nikravesh_chi(restitution))


def _chi_of_restitution(target: float) -> float:
    """The ``chi > 0`` whose impact rebounds with ``target`` in (0, 1). Solved for ``p = -ln(1 - chi e)``
    (``chi = (1 - exp(-p)) / e``), since for small targets the root crowds ``chi = 1/e``:
    ``G(p) = chi (1 + e) - ln(1 + chi) - p`` is positive just above the trivial root ``p = 0`` and
    negative past ``p = (1 + e) / e``."""
    def residual(p):
        chi = -np.expm1(-p) / target
        return chi * (1.0 + target) - np.log1p(chi) - p

    # below chi = 1.5 (1 - e^2) / (1 + e^3) the quadratic term of the residual's series dominates
    chi_low = 0.015 * (1.0 - target**2) / (1.0 + target**3)
    return -np.expm1(-brentq(residual, -np.log1p(-chi_low * target), (1.0 + target) / target + 1.0,
                             xtol=1e-300, rtol=4 * np.finfo(float).eps)) / target


def chi_for_restitution(target):
    """The factor ``chi`` (in place of ``3 (1 - c_e^2) / 4``) that makes an isolated impact rebound
    with exactly ``target``; 0 at ``target = 1``."""
    check_restitution(target, "target")
    target = np.asarray(target, dtype=float)
    return np.vectorize(lambda e: 0.0 if e == 1.0 else _chi_of_restitution(e), otypes=[float])(target)
