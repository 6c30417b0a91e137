"""Periodic orbits: event-located integration, shooting and Floquet multipliers against exact
solutions, scipy DOP853 references, the lane kernel and finite differences."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, root

from gearmodels.integrate import RK4Settings, integrate_lanes
from gearmodels.models import get_model
from gearmodels.analysis.orbits import Flow, shoot
from gearmodels.analysis.periodicity import detect_period
from tests.orbit_reference import sdof_reference_map

SDOF = get_model("sdof")
CONTACT = get_model("sdof_contact_damping")
#: the study's cascade (conf/study/seed002_periodic_orbits.yaml)
CASCADE = {"xi": 0.05, "f_m": 0.1, "f_h": 0.4, "kappa": [0.3], "b": 1.0}


def _sorted(mu):
    return mu[np.lexsort((mu.imag, mu.real))]


@pytest.mark.parametrize("model", [SDOF, CONTACT])
def test_linear_sdof_multipliers_are_exp_lambda_T(model):
    xi, omega = 0.05, 1.3
    flow = Flow(model, {"Omega": omega, "xi": xi, "b": 0.0, "f_m": 0.0, "f_h": 0.0, "kappa": [0.0]})
    orbit = shoot(flow, [0.3, -0.1])
    lam = np.array([-xi + 1j * np.sqrt(1 - xi**2), -xi - 1j * np.sqrt(1 - xi**2)])
    assert np.abs(orbit.state).max() < 1e-12 and orbit.residual < 1e-12
    np.testing.assert_allclose(_sorted(orbit.multipliers), _sorted(np.exp(lam * flow.period)), rtol=0, atol=1e-8)


def _mathieu_monodromy(omega, xi, kappa):
    def variational(t, z):
        k = 1.0 + kappa * np.cos(omega * t)
        a = np.array([[0.0, 1.0], [-k, -2.0 * xi]])
        return (a @ z.reshape(2, 2)).ravel()
    sol = solve_ivp(variational, (0.0, 2 * np.pi / omega), np.eye(2).ravel(), method="DOP853",
                    rtol=1e-13, atol=1e-14)
    return sol.y[:, -1].reshape(2, 2)


def _mathieu_flow(omega, xi, kappa, steps_per_period=256):
    return Flow(SDOF, {"Omega": omega, "xi": xi, "b": 0.0, "f_m": 0.0, "f_h": 0.0, "kappa": [kappa]},
                steps_per_period)


@pytest.mark.parametrize("omega, kappa", [(2.0, 0.1), (1.2, 0.4), (0.7, 0.3)])
def test_damped_mathieu_multipliers_match_an_independent_monodromy(omega, kappa):
    ours = _mathieu_flow(omega, 0.02, kappa, 1024).run(np.zeros(2)).monodromy
    reference = _mathieu_monodromy(omega, 0.02, kappa)
    np.testing.assert_allclose(_sorted(np.linalg.eigvals(ours)), _sorted(np.linalg.eigvals(reference)),
                               rtol=0, atol=1e-8)


@pytest.mark.parametrize("omega, rtol", [(2.0, 1e-4), (1.98, 5e-3), (2.02, 5e-3)])
def test_principal_tongue_follows_the_first_order_boundary(omega, rtol):
    # (1 - Omega^2/4)^2 + xi^2 Omega^2 = kappa^2/4; at Omega = 2 the onset is kappa = 4 xi, and the
    # neglected terms are O(kappa^2): measured 2e-5 relative at Omega = 2, 0.25 % at 2 +- 0.02
    xi = 0.01

    def growth(kappa):
        return np.abs(np.linalg.eigvals(_mathieu_flow(omega, xi, kappa).run(np.zeros(2)).monodromy)).max() - 1.0

    onset = brentq(growth, 1e-4, 0.5, xtol=1e-12)
    first_order = 2.0 * np.sqrt((1 - omega**2 / 4) ** 2 + xi**2 * omega**2)
    assert onset == pytest.approx(first_order, rel=rtol)
    assert abs(onset / first_order - 1.0) > 1e-7  # the boundary is approximate, and we resolve that


@pytest.mark.parametrize("model, contact_damping", [(SDOF, False), (CONTACT, True)])
def test_unstable_impacting_orbit_matches_dop853_with_events(model, contact_damping):
    par = {"Omega": 1.2, "xi": 0.05, "f_m": 0.1, "f_h": 0.2, "b": 1.0, "kappa": 0.2}
    flow = Flow(model, {**par, "kappa": [0.2]}, steps_per_period=512)
    orbit = shoot(flow, flow.run(np.zeros(2), 300, variational=False).state)
    assert orbit.residual < 1e-12
    assert not orbit.stable and len(orbit.events) == 2  # leaves contact and re-enters once a period
    reference = root(lambda z: sdof_reference_map(par, z, 1, contact_damping) - z, orbit.state, tol=1e-14)
    np.testing.assert_allclose(orbit.state, reference.x, rtol=0, atol=1e-8)


def test_shooting_agrees_with_long_time_integration():
    for omega, period in ((1.6, 1), (1.5, 2)):
        flow = Flow(SDOF, {**CASCADE, "Omega": omega})
        orbit = shoot(flow, flow.run([0.1, 0.0], 400, variational=False).state, period)
        assert orbit.stable and orbit.residual < 1e-12
        kernel = integrate_lanes(SDOF, {**CASCADE, "Omega": omega}, RK4Settings(transient_periods=1000, kept_periods=4),
                                 np.array([0.1, 0.0]))
        # the lane kernel steps across the contact kinks without locating them (measured 3e-7, 3e-6)
        distance = np.abs(kernel.poincare[0][:, None, :] - orbit.poincare[None]).max(axis=2).min(axis=1)
        assert distance.max() < 1e-5
    # the P1 orbit continues, unstable, below the period doubling
    unstable = shoot(Flow(SDOF, {**CASCADE, "Omega": 1.5}), [0.5, 0.05])
    assert unstable.multipliers.real.min() < -1.0 and unstable.residual < 1e-12


def _pd_test_function(omega, guess):
    orbit = shoot(Flow(SDOF, {**CASCADE, "Omega": omega}), guess)
    guess[:] = orbit.state
    return np.prod(orbit.multipliers + 1.0).real


def test_multipliers_predict_the_period_doubling_of_the_brute_force_diagram():
    guess = np.array([0.5, 0.05])
    doubling = brentq(_pd_test_function, 1.56, 1.59, args=(guess,), xtol=1e-10)
    omega = np.linspace(1.5725, 1.5750, 11)
    kernel = integrate_lanes(SDOF, {**CASCADE, "Omega": omega},
                             RK4Settings(transient_periods=8000, kept_periods=32), np.array([0.1, 0.0]))
    period = detect_period(kernel.poincare[:, :, 0], kernel.x_max, kernel.x_min, max_period=8)
    assert set(period[omega < doubling - 2.5e-4]) == {2}
    # above it the P1 orbit attracts ever more slowly (a multiplier near -1): 8000 periods settle
    # it from 2.5e-4 above the doubling
    assert set(period[omega > doubling + 2.5e-4]) == {1}


def _fd_monodromy(flow, y, delta=1e-6):
    columns = []
    for j in range(2):
        e = np.zeros(2)
        e[j] = delta
        columns.append((flow.run(y + e, variational=False).state - flow.run(y - e, variational=False).state)
                       / (2 * delta))
    return np.array(columns).T


def test_contact_only_damping_needs_saltation_matrices():
    par = {"Omega": 0.9, "xi": 0.1, "f_m": 0.1, "f_h": 0.3, "b": 1.0, "kappa": [0.2]}
    flow = Flow(CONTACT, par, 512)
    orbit = shoot(flow, flow.run(np.zeros(2), 300, variational=False).state)
    assert len(orbit.events) == 2  # the teeth separate and meet again, the damper jumps twice
    finite_difference = np.linalg.eigvals(_fd_monodromy(flow, orbit.state))
    uncorrected = np.linalg.eigvals(Flow(CONTACT, par, 512, saltation=False).run(orbit.state).monodromy)
    np.testing.assert_allclose(_sorted(orbit.multipliers), _sorted(finite_difference), rtol=0, atol=1e-7)
    # without saltation the multipliers are off by 0.04 (-2.025 instead of -2.065)
    assert np.abs(_sorted(uncorrected) - _sorted(finite_difference)).max() > 1e-2
    # det S = 1 (x' does not jump), so both keep det M = exp(-2 xi t_contact): the error is in M itself
    contact_time = (orbit.events[1].phase - orbit.events[0].phase) % 1.0 * flow.period
    if orbit.events[0].state[1] < 0:  # the first event enters the clearance: contact is the rest
        contact_time = flow.period - contact_time
    assert np.prod(orbit.multipliers).real == pytest.approx(np.exp(-2 * 0.1 * contact_time), rel=1e-8)
    # and the same finite differences of the independent DOP853 map
    reference = np.array([(sdof_reference_map({**par, "kappa": 0.2}, orbit.state + e, 1, True)
                           - sdof_reference_map({**par, "kappa": 0.2}, orbit.state - e, 1, True)) / 2e-5
                          for e in np.eye(2) * 1e-5]).T
    np.testing.assert_allclose(_sorted(orbit.multipliers), _sorted(np.linalg.eigvals(reference)), rtol=0, atol=1e-5)
