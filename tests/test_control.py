"""OGY / pole-placement chaos control (gearmodels/analysis/control.py): the Henon map's fixed point
(exact), OGY's own gain formula, poles placed with several unstable directions, and the SDOF gear
pair's UPOs held to the lane kernel's accuracy, checked against the event-located flow."""

import numpy as np
import pytest

from gearmodels import RK4Settings, get_model
from gearmodels.analysis.control import (ControlError, LaneMap, control_lanes, control_law, control_map, find_orbit,
                                         placement_gain)
from gearmodels.analysis.orbits import Flow, shoot

HENON_A, HENON_B = 1.4, 0.3


def henon(states, a):
    x, y = states
    return np.array([1.0 - a * x**2 + y, HENON_B * x])


def henon_fixed_point(a):
    x = (-(1.0 - HENON_B) + np.sqrt((1.0 - HENON_B) ** 2 + 4.0 * a)) / (2.0 * a)
    return np.array([x, HENON_B * x])


def henon_law(capture_radius=0.1, dp_max=0.1):
    star = henon_fixed_point(HENON_A)
    jacobian = np.array([[-2.0 * HENON_A * star[0], 1.0], [HENON_B, 0.0]])
    sensitivity = np.array([-star[0] ** 2, 0.0])
    return control_law(star[None, :], jacobian[None], sensitivity, capture_radius, dp_max)


def test_gain_is_ogys_formula_and_places_the_unstable_multiplier_at_zero():
    law = henon_law()
    mu, left = np.linalg.eig(law.A.T)
    unstable = np.argmax(np.abs(mu))
    f_u = left[:, unstable].real
    # Ott, Grebogi and Yorke's gain: the next state on the stable manifold
    np.testing.assert_allclose(law.gain, mu[unstable].real * f_u / (f_u @ law.B), rtol=1e-12)
    closed = np.sort(np.abs(np.linalg.eigvals(law.closed_loop)))
    np.testing.assert_allclose(closed, [0.0, np.abs(mu).min()], atol=1e-12)


def test_henon_fixed_point_held_within_the_bound():
    law = henon_law(capture_radius=0.1, dp_max=0.1)
    rng = np.random.default_rng(1)
    start = np.vstack([rng.uniform(-0.5, 0.5, 200), rng.uniform(-0.15, 0.15, 200)])
    free = control_map(henon, law, HENON_A, start, 100, hold_periods=0).states[-1]
    run = control_map(henon, law, HENON_A, free, 2000, hold_periods=100)
    kept = np.isfinite(run.states[-1]).all(axis=0)  # a few starts escape the attractor's basin
    assert kept.mean() > 0.9
    s = run.summary
    assert s["captured"][kept].all()
    np.testing.assert_allclose(run.states[-1][:, kept], henon_fixed_point(HENON_A)[:, None] * np.ones(kept.sum()),
                               atol=1e-10)
    assert np.abs(run.perturbation).max() <= 0.1
    assert (s["final_perturbation"][kept] < 1e-10).all()
    # control is what holds it: the same starts without perturbations stay on the chaotic attractor
    uncontrolled = control_map(henon, henon_law(capture_radius=1e-30), HENON_A, free, 2000)
    assert (uncontrolled.summary["final_distance"][kept] > 1e-3).mean() > 0.9
    # capture waits for the ergodic visit of the capture radius: its times spread over many periods
    assert np.percentile(s["capture_period"][kept], 90) > 5 * max(1, np.percentile(s["capture_period"][kept], 10))


def test_poles_placed_with_two_unstable_directions_and_stable_ones_kept():
    rng = np.random.default_rng(3)
    V = rng.normal(size=(5, 5))
    A = V @ np.diag([2.5, -1.7, 0.6, -0.3, 0.1]) @ np.linalg.inv(V)
    B = rng.normal(size=5)
    for poles in (None, [0.2, -0.4], [0.3 + 0.2j, 0.3 - 0.2j]):
        K = placement_gain(A, B, poles)
        # characteristic polynomials: a double pole at 0 is a Jordan block, whose eigenvalues move
        # by the square root of the rounding
        expected = np.poly(np.r_[np.zeros(2) if poles is None else poles, 0.6, -0.3, 0.1])
        np.testing.assert_allclose(np.poly(A - np.outer(B, K)), expected.real, atol=1e-10)
    # a parameter that only moves the stable directions cannot control
    with pytest.raises(ControlError, match="does not reach every unstable direction"):
        placement_gain(A, V[:, 2], None)
    with pytest.raises(ControlError, match="stable"):
        placement_gain(np.diag([0.5, 0.2]), np.ones(2))


SDOF = get_model("sdof")
CHAOTIC = {"xi": 0.05, "f_m": 0.1, "f_h": 0.4, "kappa": [0.3], "b": 1.0, "Omega": 1.44}


@pytest.fixture(scope="module")
def sdof_map():
    return LaneMap(SDOF, CHAOTIC, "f_m", 256, 1e3)


def test_lane_kernels_upo_is_the_event_located_orbit_to_its_accuracy(sdof_map):
    orbit = find_orbit(sdof_map, np.array([0.1, 0.0]), 1, search_periods=1000)
    assert orbit.residual < 1e-11
    located = shoot(Flow(SDOF, CHAOTIC, 256), orbit.orbit[0], 1)
    gap = np.abs(located.state - orbit.orbit[0]).max()
    assert 1e-9 < gap < 1e-5  # two integrators (fixed steps vs located impacts), one orbit
    # the fixed-step map's derivative misses the located impacts' saltation by O(h)
    np.testing.assert_allclose(orbit.jacobians[0], located.monodromy, rtol=0, atol=5e-3)
    np.testing.assert_allclose(np.abs(orbit.multipliers), np.abs(located.multipliers), rtol=5e-3)
    assert abs(orbit.multipliers[0]) > 1.0 > abs(orbit.multipliers[1])  # a saddle: one unstable direction


@pytest.mark.parametrize("period", [1, 2])
def test_sdof_upo_captured_and_held_by_the_mean_load(sdof_map, period):
    orbit = find_orbit(sdof_map, np.array([0.1, 0.0]), period, search_periods=1000)
    law = control_law(orbit.orbit, orbit.jacobians, orbit.sensitivity, capture_radius=0.1, dp_max=0.01)
    lanes = 16
    start = np.vstack([np.linspace(-1.5, 1.5, lanes), np.zeros(lanes)])
    settings = RK4Settings(steps_per_period=256, transient_periods=0, kept_periods=600, divergence_bound=1e3)
    out, run = control_lanes(SDOF, SDOF.with_lanes(CHAOTIC, lanes), settings, start, law, "f_m", hold_periods=100)
    s = run.summary
    assert s["captured"].mean() >= 0.75
    held = s["captured"] == 1
    assert (s["final_distance"][held] < 1e-12).all()
    assert (s["final_perturbation"][held] < 1e-12).all()
    assert np.abs(run.perturbation).max() <= 0.01
    # the stored records are the controlled motion: the Poincare points repeat with the orbit's period
    last = out.poincare[held, -2 * period:]
    np.testing.assert_allclose(last[:, :period], last[:, period:], atol=1e-12)
    # without control the same starts do not settle on the orbit
    _, free = control_lanes(SDOF, SDOF.with_lanes(CHAOTIC, lanes), settings, start,
                            control_law(orbit.orbit, orbit.jacobians, orbit.sensitivity, 1e-30, 0.01), "f_m", 100)
    assert (free.summary["final_distance"] > 1e-3).mean() >= 0.75
