"""Seed 001's contact law: Pereira et al.'s coefficients by hand, the fitted ranges refused outside,
the series solve with the teeth, and the restitution of isolated impacts integrated independently."""

import math

import numba
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gearmodels.physics import contact_law
from gearmodels.physics.contact_law import (check_clearance, check_restitution, chi_for_restitution,
                                            dimensionless_contact_constants, effective_restitution,
                                            hysteresis_factor, hysteresis_factor_scalar, lankarani_nikravesh_chi,
                                            pereira_constants, pereira_exponent, power_law_force,
                                            power_law_force_scalar, series_contact_force, series_force,
                                            series_potential)

STEEL_E, STEEL_NU, FACE_WIDTH = 210e9, 0.3, 0.05  # seed 001's Table 1


def test_pereira_coefficients_by_hand():
    clearance = 0.1e-3  # 0.1 mm: the first fit of Y, in the paper's units (mm, and 1000 dR in um)
    n = 1.51 * math.log(100.0) ** -0.151 * 0.1**-0.005
    e_star = STEEL_E / (2 * (1 - STEEL_NU**2))
    k, exponent = pereira_constants(clearance, FACE_WIDTH, STEEL_E, STEEL_NU)
    assert exponent == pytest.approx(n, rel=1e-14)
    assert k == pytest.approx((0.965 * 0.1 + 0.0965) * 1e-3 * FACE_WIDTH * e_star / clearance**n, rel=1e-13)
    # 2 mm: the second fit
    assert pereira_exponent(2e-3) == pytest.approx((0.0151 * 2 + 1.151) * 2**-0.005, rel=1e-14)


def test_the_two_fits_of_y_meet_at_the_break():
    below, above = pereira_exponent([contact_law.Y_BREAK * (1 - 1e-12), contact_law.Y_BREAK])
    assert above == pytest.approx(below, rel=1e-5)


def test_dimensionless_constants_give_the_dimensional_force():
    clearance, b_c, stiffness = 50e-6, 10e-6, 1.2e9
    k, n = pereira_constants(clearance, FACE_WIDTH, STEEL_E, STEEL_NU)
    kappa, n_bar = dimensionless_contact_constants(clearance, FACE_WIDTH, STEEL_E, STEEL_NU, b_c, stiffness)
    delta = 0.7e-6
    assert n_bar == n
    assert kappa * (delta / b_c) ** n == pytest.approx(k * delta**n / (stiffness * b_c), rel=1e-13)


@pytest.mark.parametrize("clearance", [4.9e-6, 54e-3, 0.0, -1e-5, float("nan")])
def test_clearance_outside_the_fit_is_refused(clearance):
    with pytest.raises(ValueError, match=r"backlash = .*: allowed 5e-06 <= backlash <= 0\.01 m"):
        check_clearance(clearance, "backlash")
    with pytest.raises(ValueError, match="allowed"):
        pereira_constants(clearance, FACE_WIDTH, STEEL_E, STEEL_NU)


def test_clearance_inside_the_fit_is_accepted():
    check_clearance(np.array([5e-6, 1e-4, 10e-3]))


@pytest.mark.parametrize("restitution", [0.0, -0.2, 1.01, float("nan")])
def test_restitution_outside_its_range_is_refused(restitution):
    with pytest.raises(ValueError, match=r"c_e = .*: allowed 0 < c_e <= 1"):
        check_restitution(restitution, "c_e")
    with pytest.raises(ValueError, match="allowed"):
        effective_restitution(restitution)


def test_numba_twins_are_the_numpy_functions():
    @numba.njit
    def both(delta, rate):
        return power_law_force_scalar(delta, 3.0, 1.3), hysteresis_factor_scalar(rate, 2.0, 0.4)

    for delta, rate in ((0.2, 0.5), (-0.1, -1.5), (0.0, 0.0)):
        force, factor = both(delta, rate)
        assert force == power_law_force(np.array(delta), 3.0, 1.3)
        assert factor == hysteresis_factor(np.array(rate), 2.0, 0.4)
    assert power_law_force(-1.0, 3.0, 1.3) == 0.0


RATIOS = np.logspace(-12, 12, 97)  # contact secant stiffness K d^(n-1) over the teeth's k_t
EXPONENTS = np.array([1.0, 1.1624, 1.2129, 1.4430, 2.0])  # linear, the fit's extremes, quadratic


def series_cases():
    ratio, exponent = np.meshgrid(RATIOS, EXPONENTS)
    penetration, tooth = 1e-6, 1e9
    return penetration, tooth, ratio * tooth / penetration ** (exponent - 1.0), exponent


def series_residual(force, penetration, tooth, coefficient, exponent):
    return np.abs(force / tooth + (force / coefficient) ** (1.0 / exponent) - penetration) / penetration


def test_series_force_solves_the_compliance_sum():
    penetration, tooth, coefficient, exponent = series_cases()
    force, _ = series_contact_force(penetration, tooth, coefficient, exponent)
    assert np.all(force > 0.0)
    assert series_residual(force, penetration, tooth, coefficient, exponent).max() < 1e-13
    # the linear law: two springs in series
    linear = exponent == 1.0
    np.testing.assert_allclose(force[linear], penetration * tooth * coefficient[linear]
                               / (tooth + coefficient[linear]), rtol=1e-14)


def test_series_newton_converges_in_six_iterations(monkeypatch):
    # the Python body reads the module's bound at call time: the measured bound is enough everywhere
    monkeypatch.setattr(contact_law, "SERIES_MAX_ITERATIONS", 6)
    penetration, tooth, coefficient, exponent = series_cases()
    force = np.array([series_force.py_func(penetration, tooth, k, n)[0]
                      for k, n in zip(coefficient.ravel(), exponent.ravel())]).reshape(coefficient.shape)
    assert series_residual(force, penetration, tooth, coefficient, exponent).max() < 1e-13


def test_series_tangent_is_the_derivative():
    _, tooth, coefficient, exponent = series_cases()
    penetration = 1e-6
    step = 1e-6 * penetration
    _, tangent = series_contact_force(penetration, tooth, coefficient, exponent)
    upper, _ = series_contact_force(penetration + step, tooth, coefficient, exponent)
    lower, _ = series_contact_force(penetration - step, tooth, coefficient, exponent)
    np.testing.assert_allclose(tangent, (upper - lower) / (2 * step), rtol=1e-6)
    # and it never exceeds either spring: the teeth, or the law's own tangent at the whole penetration
    assert np.all(tangent <= tooth * (1 + 1e-12))


def test_series_potential_is_the_work_of_the_force_and_its_stiffness_derivative_the_parametric_work():
    _, tooth, coefficient, exponent = series_cases()
    penetration = 1e-6
    nodes, weights = np.polynomial.legendre.leggauss(40)
    path = 0.5 * penetration * (nodes + 1.0)
    work = sum(0.5 * penetration * w * series_contact_force(d, tooth, coefficient, exponent)[0]
               for d, w in zip(path, weights))
    energy, by_stiffness = series_potential(penetration, tooth, coefficient, exponent)
    # the force is smooth in d except at 0, where d^n is integrable: 40 Gauss nodes reach 1e-7
    np.testing.assert_allclose(energy, work, rtol=1e-7)
    step = 1e-5 * tooth
    upper, _ = series_potential(penetration, tooth + step, coefficient, exponent)
    lower, _ = series_potential(penetration, tooth - step, coefficient, exponent)
    # where the teeth are far stiffer than the contact the derivative vanishes below the difference's rounding
    rounding = 1e-9 * energy / tooth
    assert np.all(np.abs(by_stiffness - (upper - lower) / (2 * step)) <= 1e-7 * by_stiffness + rounding)


def test_series_force_limits():
    k, n = pereira_constants(1e-4, FACE_WIDTH, STEEL_E, STEEL_NU)
    assert series_force(0.0, 1e9, k, n) == (0.0, 0.0)
    assert series_force(-1e-6, 1e9, k, n) == (0.0, 0.0)
    assert all(math.isnan(value) for value in series_force(float("nan"), 1e9, k, n))
    rigid_teeth, tangent = series_force(2e-6, math.inf, k, n)
    assert rigid_teeth == pytest.approx(k * 2e-6**n, rel=1e-15)
    assert tangent == pytest.approx(n * k * 2e-6 ** (n - 1), rel=1e-14)
    forces, _ = series_contact_force(np.linspace(0.0, 20e-6, 201), 1e9, k, n)
    assert np.all(np.diff(forces) > 0.0)


def test_effective_restitution_solves_its_relation():
    c_e = np.linspace(0.05, 1.0, 20)
    e = effective_restitution(c_e)
    chi = lankarani_nikravesh_chi(c_e)
    np.testing.assert_allclose(chi * (1 + e), np.log((1 + chi) / (1 - chi * e)), rtol=1e-13, atol=1e-15)
    assert np.all((e > c_e) | (c_e == 1.0)) and e[-1] == 1.0  # the factor dissipates less than c_e says


def test_chi_for_restitution_inverts_it():
    # from 0.1 up: below it 1 - chi e is so small that this check's own form loses the digits
    target = np.linspace(0.1, 0.99, 30)
    chi = chi_for_restitution(target)
    np.testing.assert_allclose(chi * (1 + target), np.log((1 + chi) / (1 - chi * target)), rtol=1e-11)
    assert chi_for_restitution(1.0) == 0.0
    assert np.all(chi > 0.0)


def impact_restitution(elastic_force, chi, approach_speed=1.0):
    """Rebound over approach speed of a unit mass hitting ``elastic_force(x) (1 + chi v / v0)``,
    integrated by DOP853 to the exit event ``x = 0``."""
    def rhs(_, state):
        x, v = state
        return [v, -elastic_force(x) * (1.0 + chi * v / approach_speed)]

    def leaves(_, state):
        return state[0]
    leaves.terminal, leaves.direction = True, -1.0

    solution = solve_ivp(rhs, (0.0, 1e3), [0.0, approach_speed], method="DOP853", rtol=1e-12, atol=1e-15,
                         events=leaves)
    assert solution.status == 1
    return -solution.y_events[0][0, 1] / approach_speed


PLAIN_LAW = (lambda x: power_law_force_scalar(x, 2.0, 1.3))
SERIES_LAW = (lambda x: series_force(x, 1.0, 5.0, 1.3)[0])  # k_t / K = 1, kappa = 5: both springs count


@pytest.mark.parametrize("law", [PLAIN_LAW, SERIES_LAW], ids=["plain", "series"])
@pytest.mark.parametrize("c_e", [0.3, 0.5, 0.7, 0.9, 0.95])
def test_isolated_impact_rebounds_as_the_relation_says(law, c_e):
    chi = float(lankarani_nikravesh_chi(c_e))
    assert impact_restitution(law, chi) == pytest.approx(float(effective_restitution(c_e)), abs=1e-6)


@pytest.mark.parametrize("law", [PLAIN_LAW, SERIES_LAW], ids=["plain", "series"])
def test_exact_factor_rebounds_with_the_target(law):
    assert impact_restitution(law, float(chi_for_restitution(0.6)), approach_speed=0.3) == pytest.approx(0.6, abs=1e-6)


@pytest.mark.parametrize("law", [PLAIN_LAW, SERIES_LAW], ids=["plain", "series"])
def test_elastic_impact_conserves_energy(law):
    assert impact_restitution(law, float(lankarani_nikravesh_chi(1.0))) == pytest.approx(1.0, abs=1e-9)
