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


# the pipeline: study.control over a grid of initial states

CONTROL_STUDY = ("study=seed002_ogy_control", "study.axes.x0.linspace=[-1.5,1.5,6]", "study.axes.v0.linspace=[0.0,0.0,1]",
                 "solver.transient_periods=400", "solver.kept_periods=100", "study.control.capture_radius=0.1",
                 "study.control.hold_periods=50")


def test_control_study_stores_points_held_on_a_fixed_point_of_the_kernels_map(tmp_path):
    import xarray as xr

    from pipeline.run import run_study
    from tests.conftest import make_config

    cfg = make_config(tmp_path, *CONTROL_STUDY)
    store = run_study(cfg)
    ds = xr.open_zarr(store)
    orbit = np.asarray(ds.attrs["control_orbit"])
    # the stored orbit is a fixed point of the map the points were integrated with, by direct evaluation
    kernel_map = LaneMap(SDOF, CHAOTIC, "f_m", cfg.solver.steps_per_period,
                         cfg.solver.divergence_bound)
    np.testing.assert_allclose(kernel_map(orbit[:, None])[0, :, 0], orbit, rtol=0, atol=1e-11)
    assert ds.attrs["control_multipliers_abs"][0] > 1.0 > ds.attrs["control_multipliers_abs"][1]
    captured = ds["control_captured"].values.ravel() == 1
    assert captured.sum() >= 5
    final = ds["poincare"].isel(cycle=-1).values.reshape(-1, 2)[captured]
    np.testing.assert_allclose(final, np.broadcast_to(orbit, final.shape), rtol=0, atol=1e-12)
    assert (ds["period"].values.ravel()[captured] == 1).all()  # captured before the kept periods
    # the whole controlled sequence from tau = 0 ends in the kept periods' samples
    np.testing.assert_array_equal(ds["control_section"].isel(control_step=slice(-99, None)).values,
                                  ds["poincare"].isel(cycle=slice(0, 99)).values)
    dp = ds["control_perturbation"].values.reshape(captured.size, -1)
    assert np.abs(dp).max() <= 0.01 and (np.abs(dp[captured, -50:]) < 1e-12).all()
    # the capture period is where the distance enters the capture radius for good
    distance = ds["control_distance"].values.reshape(captured.size, -1)
    for point in np.flatnonzero(captured):
        k = int(ds["control_capture_period"].values.ravel()[point])
        assert (distance[point, k:] <= 0.1).all() and (k == 0 or distance[point, k - 1] > 0.1)
    figures = store.parent / "figures"
    assert (figures / "control.png").stat().st_size > 0
    assert f"{captured.sum()} of {captured.size}" in (figures / "control.md").read_text()


BAD_CONTROL = [
    (["study.control.parameter=zeta"], "study.control.parameter = 'zeta'", "allowed xi, Omega"),
    (["study.control.capture_radius=0"], "study.control.capture_radius", "> 0"),
    (["study.control.dp_max=-0.01"], "study.control.dp_max", "> 0"),
    (["study.control.parameter=xi", "study.control.dp_max=0.2"], "study.control.dp_max", "a smaller dp_max"),
    (["study.control.period=0"], "study.control.period", ">= 1"),
    (["study.control.hold_periods=5000"], "study.control.hold_periods", "fewer than the periods"),
    (["+study.control.guess.x=0.5"], "study.control.guess", "every state"),
    (["study.control.poles=[1.5]"], "study.control.poles[0]", "inside (-1, 1)"),
    (["study.control.poles=[0.1,0.2]"], "study.control", "allowed exactly 1"),
    (["+study.axes.frequency={param: Omega, values: [1.44, 1.45]}"], "study.control", "initial-state axis"),
    (["model.params.f_h=0.05", "model.params.Omega=0.5"], "study.control", "no unstable period-1 orbit"),
    (["model.params.stiffness=rectangular", "study.control.parameter=contact_ratio", "study.control.dp_max=0.05"],
     "study.control.parameter = 'contact_ratio'", "moves the switching phases"),
    (["solver=newmark"], "study.control", "allowed solver=rk4"),
]


@pytest.mark.parametrize("overrides, key, allowed", BAD_CONTROL, ids=[" ".join(b[0])[:50] for b in BAD_CONTROL])
def test_bad_control_settings_are_refused_in_one_line_before_any_work(tmp_path, overrides, key, allowed):
    from pipeline.config import ConfigError
    from pipeline.run import prepare
    from tests.conftest import make_config

    with pytest.raises(ConfigError) as refused:
        prepare(make_config(tmp_path, *CONTROL_STUDY, *overrides))
    message = str(refused.value)
    assert "\n" not in message and key in message and allowed in message, message
    assert not any(tmp_path.iterdir())
