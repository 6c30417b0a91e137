"""Tangent dynamics and Lyapunov exponents against exact values, published values and an
independent (Jacobian-free) method."""

import dataclasses

import numpy as np
import pytest
from lorenz_model import MODEL as LORENZ

from gearmodels import get_model
from gearmodels.analysis.lyapunov import LyapunovSettings, largest_lyapunov_two_trajectory, lyapunov_spectrum
from gearmodels.models import multi_clearance

SDOF = get_model("sdof")

# seed003_sdof_frequency's light load at xi = 0.05, inside its non-periodic band
CHAOTIC_SDOF = {"xi": 0.05, "f_h": 0.2, "f_m": 0.1, "b": 1.0, "kappa": (0.2,)}
GEAR_SETTINGS = LyapunovSettings(transient_periods=300, averaging_periods=1000)


def test_linear_sdof_exponents_are_minus_xi():
    xi, omega = 0.05, np.array([0.7, 1.0, 1.6])
    params = {"Omega": omega, "xi": xi, "b": 0.0, "f_h": 0.0, "f_m": 0.0, "kappa": (0.0,)}
    settings = LyapunovSettings(transient_periods=10, averaging_periods=200)
    out = lyapunov_spectrum(SDOF, params, settings, np.array([1.0, 0.0]))
    # averaging over 200 periods, tau = 1257 at Omega = 1 (1795 and 785 at 0.7 and 1.6)
    np.testing.assert_allclose(out.averaging_time, 200 * 2 * np.pi / omega)
    np.testing.assert_allclose(out.exponents, -xi, atol=1e-3)
    np.testing.assert_allclose(out.per_period, out.exponents * 2 * np.pi / omega[:, None], rtol=1e-14)
    assert (out.status == 0).all()


def test_sdof_spectrum_sums_to_minus_two_xi_chaotic_points_included():
    omega = np.array([0.9, 1.2, 1.45, 1.55, 1.7])
    out = lyapunov_spectrum(SDOF, {**CHAOTIC_SDOF, "Omega": omega}, GEAR_SETTINGS, np.zeros(2))
    # periodic at 0.9 and 1.7, chaotic in between (measured 0.0105, 0.087, 0.084)
    assert (out.exponents[[1, 2, 3], 0] > 0.005).all() and out.exponents[2, 0] > 0.08
    assert (out.exponents[[0, 4], 0] < 0).all()
    np.testing.assert_allclose(out.exponents.sum(axis=1), -2 * 0.05, rtol=1e-6)


def test_friction_sdof_spectrum_sums_to_the_mean_divergence():
    # trace of the Jacobian: -2 xi (1 + h(tau)), a function of time only, so its average over whole
    # periods is its mean over a mesh cycle; seed 000's chaotic point of system B
    model = get_model("friction_sdof")
    params = {"Omega": np.array([1.0856, 1.3441])}
    out = lyapunov_spectrum(model, params, GEAR_SETTINGS, np.zeros(2))
    lanes = model.lane_arrays(params)
    phase = np.repeat((np.arange(20000) / 20000)[:, None], 2, axis=1)
    h = model.coefficients(lanes, phase)[1]
    divergence = -2 * lanes["xi"] * (1 + h.mean(axis=0))
    assert abs(h).max() > 0.01  # friction on: the divergence differs from -2 xi
    assert out.exponents[0, 0] > 0.02
    np.testing.assert_allclose(out.exponents.sum(axis=1), divergence, rtol=1e-5)


def test_multi_clearance_spectrum_sums_to_the_damping_trace():
    # trace of the Jacobian: -(2 xi_m (1 + mu_1 + mu_2) + c_1 + c_2), the trace of the damping
    # matrix of seed 003 eq. 15, in every contact state; seed 003 light load, xi = 0.03
    model = get_model("multi_clearance")
    params = {"Omega": np.array([0.55, 0.6, 0.9]), "xi": 0.03, "force_ratio": 0.5, "f_h": 0.2}
    settings = LyapunovSettings(transient_periods=200, averaging_periods=200)
    out = lyapunov_spectrum(model, params, settings, np.zeros(6))
    damping, _ = multi_clearance.linear_matrices(model.lane_arrays(params))
    trace = np.trace(damping, axis1=1, axis2=2)
    assert out.exponents[:2, 0].min() > 0.01  # chaotic at 0.55 and 0.6
    np.testing.assert_allclose(out.exponents.sum(axis=1), -trace, rtol=1e-6)


def test_lorenz_largest_exponent_and_spectrum_sum():
    sigma, beta = 10.0, 8.0 / 3.0  # and rho = 28 (tests/lorenz_model.py)
    rng = np.random.default_rng(1)
    start = rng.normal(0.0, 5.0, (3, 8)) + np.array([[0.0], [0.0], [25.0]])
    # sampled every unit of time, 100 RK4 steps each, averaged over 8 x 1000 time units
    settings = LyapunovSettings(steps_per_period=100, transient_periods=50, averaging_periods=1000)
    out = lyapunov_spectrum(LORENZ, {"Omega": np.full(8, 2 * np.pi)}, settings, start)
    assert out.exponents[:, 0].mean() == pytest.approx(0.9056, rel=0.02)  # measured 0.9061
    assert abs(out.exponents[:, 1].mean()) < 0.01
    np.testing.assert_allclose(out.exponents.sum(axis=1), -(sigma + 1 + beta), rtol=1e-5)


def test_qr_and_two_trajectory_methods_agree_at_a_chaotic_gear_point():
    params = {**CHAOTIC_SDOF, "Omega": np.array([1.45])}
    qr = lyapunov_spectrum(SDOF, params, GEAR_SETTINGS, np.zeros(2)).exponents[0, 0]
    two = largest_lyapunov_two_trajectory(SDOF, params, GEAR_SETTINGS, np.zeros(2)).exponents[0, 0]
    assert qr > 0.08
    assert two == pytest.approx(qr, rel=0.05)  # measured 1e-4 apart


def event_located_flow(y, t0, t1, omega, p):
    """sdof_contact_damping's flow by scipy DOP853, restarted at every crossing of x = +-b so that
    no step straddles a jump of the field."""
    from scipy.integrate import solve_ivp

    def field(t, y):
        x, v = y
        touching = abs(x) > p["b"]
        elastic = x - max(-p["b"], min(x, p["b"]))
        k = 1 + p["kappa"][0] * np.cos(omega * t)
        return [v, p["f_m"] + p["f_h"] * omega**2 * np.cos(omega * t) - touching * 2 * p["xi"] * v - k * elastic]

    events = [lambda t, y: y[0] - p["b"], lambda t, y: y[0] + p["b"]]
    for event in events:
        event.terminal = True
    t, y = t0, np.asarray(y, dtype=float)
    while t < t1:
        sol = solve_ivp(field, (t, t1), y, method="DOP853", rtol=1e-12, atol=1e-13, events=events)
        t, y = sol.t[-1], sol.y[:, -1]
        if sol.status == 1:  # just past the surface
            y = y + 1e-10 * np.array(field(t, y))
            t += 1e-10
    return y


def test_saltation_gives_the_floquet_exponents_of_a_field_that_jumps():
    model = get_model("sdof_contact_damping")
    omega, period = 1.775, 2  # light load, a period-2 orbit whose multipliers are real
    params = {**CHAOTIC_SDOF, "Omega": np.array([omega])}
    settings = LyapunovSettings(steps_per_period=1024, transient_periods=400, averaging_periods=400)
    out = lyapunov_spectrum(model, params, settings, np.zeros(2))
    without = lyapunov_spectrum(dataclasses.replace(model, field_jumps=False), params, settings, np.zeros(2))
    # reference: Newton on the event-located two-period map, its monodromy by central differences
    T = period * 2 * np.pi / omega
    y = out.final_state[0]
    for _ in range(6):
        monodromy = np.column_stack([(event_located_flow(y + 1e-6 * e, 0, T, omega, CHAOTIC_SDOF)
                                      - event_located_flow(y - 1e-6 * e, 0, T, omega, CHAOTIC_SDOF)) / 2e-6
                                     for e in np.eye(2)])
        residual = event_located_flow(y, 0, T, omega, CHAOTIC_SDOF) - y
        y = y - np.linalg.solve(monodromy - np.eye(2), residual)
    assert np.abs(residual).max() < 1e-8
    multipliers = np.linalg.eigvals(monodromy)
    assert np.isreal(multipliers).all()
    reference = np.sort(np.log(np.abs(multipliers)))[::-1] / T  # (-0.00989, -0.04925)
    # measured (-0.01007, -0.04905) with saltation, (-0.01424, -0.04488) without
    np.testing.assert_allclose(out.exponents[0], reference, rtol=0.03)
    assert abs(without.exponents[0, 0] / reference[0] - 1) > 0.3
    np.testing.assert_allclose(out.exponents.sum(), reference.sum(), rtol=1e-3)
