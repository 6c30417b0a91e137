"""The solvers behind one interface (gearmodels.solvers): the Newmark solver against an exact
solution, against RK4 on nonlinear and on stiff points, its Newton iteration, what it needs of a
model, and a study end to end with solver=newmark.

Accuracy figures quoted below were measured on this code (docs/models.md, "Newmark solver")."""

import dataclasses

import numpy as np
import pytest
import xarray as xr

from gearmodels import detect_period
from gearmodels.integrate import STATUS_DIVERGED, STATUS_OK, RK4Settings, integrate_lanes
from gearmodels.models import get_model
from gearmodels.models.base import ModelError
from gearmodels.params import ParameterError
from gearmodels.solvers import SOLVERS, NewmarkSettings, get_solver, integrate_newmark
from pipeline.config import ConfigError
from pipeline.plan import make_plan
from tests.conftest import TINY, make_config, run_cli
from tests.lorenz_model import MODEL as LORENZ

SDOF = get_model("sdof")


def _linear_oscillator(n_steps):
    """sdof with b = 0 and a constant stiffness: x'' + 2 xi x' + x = f_m + f_h Omega^2 cos(Omega tau),
    the Newmark Poincare samples and the exact steady state's, both over the amplitude."""
    omega, xi, f_m, f_h = np.array([0.7, 1.0, 1.6]), 0.05, 0.1, 0.1
    params = dict(b=0.0, kappa=[0.0], Omega=omega, xi=xi, f_m=f_m, f_h=f_h)
    amplitude = f_h * omega**2 / np.hypot(1.0 - omega**2, 2.0 * xi * omega)
    lag = np.arctan2(2.0 * xi * omega, 1.0 - omega**2)
    exact = np.stack([f_m + amplitude * np.cos(lag), omega * amplitude * np.sin(lag)], axis=-1)
    out = integrate_newmark(SDOF, params, NewmarkSettings(steps_per_period=n_steps, transient_periods=400,
                                                          kept_periods=4), np.zeros(2))
    assert (out.status == STATUS_OK).all()
    sample_error = np.abs(out.poincare[:, -1] - exact).max(axis=1) / amplitude
    amplitude_error = np.abs(0.5 * (out.x_max[:, -1] - out.x_min[:, -1]) / amplitude - 1.0)
    return sample_error, amplitude_error


def test_newmark_converges_at_second_order_to_the_exact_forced_response():
    # measured: Poincare error 1.0e-3 of the amplitude at resonance (9e-5, 1.6e-4 off it) at 256
    # steps, ratio 4.00 per halving; amplitude 5e-5 to 1.6e-4
    coarse, _ = _linear_oscillator(128)
    fine, amplitude_error = _linear_oscillator(256)
    assert fine.max() < 1.1e-3 and amplitude_error.max() < 2e-4
    np.testing.assert_allclose(coarse / fine, 4.0, rtol=0.02)


def test_newmark_agrees_with_rk4_on_nonlinear_sdof_points():
    # f_h = 0.2, xi = 0.02: contact loss every period; period 2 at Omega = 1.72, period 1 at 1.9.
    # measured at 512 Newmark steps against RK4 at 2048: Poincare samples within 1.0e-5, x_max 4e-6
    params = dict(Omega=np.array([1.72, 1.9]), f_h=0.2, xi=0.02)
    reference = integrate_lanes(SDOF, params, RK4Settings(steps_per_period=2048, transient_periods=600,
                                                          kept_periods=8), np.zeros(2))
    out = integrate_newmark(SDOF, params, NewmarkSettings(steps_per_period=512, transient_periods=600,
                                                          kept_periods=8), np.zeros(2))
    periods = [detect_period(r.poincare[:, :, 0], r.x_max, r.x_min, 4) for r in (reference, out)]
    assert periods[0].tolist() == periods[1].tolist() == [2, 1]
    assert np.abs(out.poincare - reference.poincare).max() < 2e-5
    assert np.abs(out.x_max - reference.x_max).max() < 1e-5
    assert set(out.records) == set(reference.records)


def test_stiff_supports_newmark_runs_where_rk4_is_refused():
    # seed 004's validation stiffness on both supports (no bearing clearance): the bearing mode's
    # |lambda| = 53 needs 215 RK4 steps per forcing period at Omega = 0.6 for stability, 533 for accuracy.
    # measured at 128 Newmark steps against RK4 at 1024: (Y, Y') within 9.0e-5, x_max 5.2e-5 (spans
    # 0.05, 0.31), 4x smaller per doubling; the rigid-support limit (sdof with xi = xi_m) is 1.2e-4
    # from Newmark and 2.8e-5 from RK4 (the supports' own compliance)
    model = get_model("multi_clearance")
    params = dict(Omega=np.array([0.6, 1.4]), k1=2e12, k2=2e12, bearing_clearance=0.0)
    settings = dict(transient_periods=150, kept_periods=4)
    with pytest.raises(ParameterError, match="too small for model multi_clearance"):
        integrate_lanes(model, params, RK4Settings(steps_per_period=128, **settings), np.zeros(6))
    out = integrate_newmark(model, params, NewmarkSettings(steps_per_period=128, **settings), np.zeros(6))
    reference = integrate_lanes(model, params, RK4Settings(steps_per_period=1024, **settings), np.zeros(6))
    assert (out.status == STATUS_OK).all()
    assert np.abs(out.poincare[:, :, :2] - reference.poincare[:, :, :2]).max() < 1.2e-4
    assert np.abs(out.x_max - reference.x_max).max() < 7e-5
    rigid = integrate_lanes(SDOF, dict(Omega=params["Omega"], xi=model.lane_arrays(params)["xi_mesh"][0]),
                            RK4Settings(steps_per_period=1024, **settings), np.zeros(2))
    assert np.abs(out.poincare[:, :, :2] - rigid.poincare).max() < 1.5e-4


def test_newton_iteration_stops_on_its_tolerance_and_fails_loudly():
    params = dict(Omega=np.array([0.8, 1.3]))
    settings = dict(steps_per_period=64, transient_periods=20, kept_periods=2)
    # a linear step converges in one Newton step, seen by the second: two iterations suffice there
    linear = integrate_newmark(SDOF, {**params, "b": 0.0}, NewmarkSettings(newton_iterations=2, **settings),
                               np.zeros(2))
    assert (linear.status == STATUS_OK).all()
    # with contact loss one iteration never meets the tolerance: the lanes are marked diverged
    failed = integrate_newmark(SDOF, params, NewmarkSettings(newton_iterations=1, **settings), np.zeros(2))
    assert (failed.status == STATUS_DIVERGED).all() and np.isnan(failed.poincare).all()
    loose = integrate_newmark(SDOF, params, NewmarkSettings(newton_tolerance=1e-6, **settings), np.zeros(2))
    tight = integrate_newmark(SDOF, params, NewmarkSettings(newton_tolerance=1e-13, **settings), np.zeros(2))
    # the shipped models are piecewise linear in the state: once the iterate is on the right side of
    # every contact the next update is exact, so the tolerance decides nothing further
    np.testing.assert_array_equal(loose.poincare, tight.poincare)
    with pytest.raises(ParameterError, match="newton_iterations = 0"):
        NewmarkSettings(newton_iterations=0)


def test_first_order_models_and_wrong_pairs_are_refused():
    with pytest.raises(ModelError, match="model 'lorenz63' is first order") as caught:
        integrate_newmark(LORENZ, {}, NewmarkSettings(steps_per_period=64), np.ones(3))
    assert "\n" not in str(caught.value)
    swapped = dataclasses.replace(SDOF, second_order=((1, 0),))
    with pytest.raises(ModelError, match=r"rhs row 1 \(v'\) is not state 0 \(x\)"):
        swapped.second_order_pairs()
    with pytest.raises(ModelError, match="must hold each of its 2 states once"):
        dataclasses.replace(SDOF, second_order=((0, 0),)).second_order_pairs()
    for name in ("sdof", "sdof_contact_damping", "friction_sdof", "multi_clearance"):
        get_solver("newmark").check_model(get_model(name))


def test_solver_method_is_validated_and_its_settings_hashed(tmp_path):
    with pytest.raises(ConfigError, match=r"^solver.method = 'euler' is not allowed: one of rk4, newmark$"):
        make_plan(make_config(tmp_path, "solver.method=euler"))
    with pytest.raises(ConfigError, match="solver.newton_tolerance is a setting of solver.method = 'newmark'"):
        make_plan(make_config(tmp_path, "solver.newton_tolerance=1e-8"))
    with pytest.raises(ConfigError, match="analysis.lyapunov integrates the variational equations with RK4"):
        make_plan(make_config(tmp_path, "solver=newmark", "analysis.lyapunov=true"))
    rk4 = make_plan(make_config(tmp_path))
    newmark = make_plan(make_config(tmp_path, "solver=newmark"))
    looser = make_plan(make_config(tmp_path, "solver=newmark", "solver.newton_tolerance=1e-8"))
    assert len({rk4.config_hash, newmark.config_hash, looser.config_hash}) == 3
    # an rk4 store's config (and so its hash) holds no setting of another solver
    assert "newton" not in rk4.config_yaml and "newton_tolerance: 1.0e-10" in newmark.config_yaml
    assert set(SOLVERS) == {"rk4", "newmark"}


def test_study_end_to_end_with_newmark_has_the_rk4_store_shape(tmp_path, tiny_reference):
    result = run_cli(*TINY, "solver=newmark", "stage=run", f"results_root={tmp_path / 'newmark'}")
    assert result.returncode == 0, result.stderr
    newmark = xr.open_zarr(tmp_path / "newmark" / "quickstart" / "store.zarr").load()
    rk4 = xr.open_zarr(tiny_reference).load()
    assert (newmark.status == STATUS_OK).all()
    assert {n: v.dims for n, v in newmark.variables.items()} == {n: v.dims for n, v in rk4.variables.items()}
    assert "method: newmark" in newmark.attrs["config_yaml"]
    # period-1 points of both: the same attractor, at 256 steps within the nonlinear test's figures
    both = (rk4.period == 1) & (newmark.period == 1)
    assert both.mean() > 0.5
    assert float(abs(newmark.poincare - rk4.poincare).where(both).max()) < 1e-3
