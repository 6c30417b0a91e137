"""The SDOF lane kernel against exact solutions and its own convergence order."""

import numpy as np
import pytest

from gearmodels import RK4Settings, detect_period, get_model, integrate_lanes
from gearmodels.physics.stiffness import rectangular_levels

SDOF = get_model("sdof")
XI, F_H = 0.05, 0.1


def linear_amplitude(omega):
    return F_H * omega**2 / np.sqrt((1 - omega**2) ** 2 + (2 * XI * omega) ** 2)


@pytest.mark.parametrize("b, f_m", [(0.0, 0.1), (1.0, 2.0)], ids=["no-backlash", "teeth-in-contact"])
def test_linear_limit_matches_exact_steady_state_amplitude(b, f_m):
    omega = np.linspace(0.1, 2.0, 39)
    params = {"Omega": omega, "xi": XI, "f_h": F_H, "f_m": f_m, "b": b, "kappa": (0.0,)}
    out = integrate_lanes(SDOF, params, RK4Settings(transient_periods=300, kept_periods=4), np.array([b, 0.0]))
    assert (out.status == 0).all()
    x, v = out.poincare[:, -1, 0], out.poincare[:, -1, 1]
    x_static = b + f_m
    amplitude = np.sqrt(v**2 / omega**2 + (x - x_static) ** 2)
    np.testing.assert_allclose(amplitude, linear_amplitude(omega), rtol=1e-6)
    # contact is never lost in the loaded case, so the linear solution is the exact one
    assert (out.x_min > b).all() if b > 0 else True


def fourth_order_ratios(params, steps=(16, 32, 64), reference_steps=2048, periods=20):
    def final_state(n):
        settings = RK4Settings(steps_per_period=n, transient_periods=periods, kept_periods=1)
        return integrate_lanes(SDOF, params, settings, np.array([0.3, 0.0])).poincare[:, -1, :]

    reference = final_state(reference_steps)
    errors = np.array([np.abs(final_state(n) - reference).max() for n in steps])
    return errors[:-1] / errors[1:]


def test_step_halving_converges_at_fourth_order():
    params = {"Omega": np.array([0.7, 1.3]), "b": 0.0, "kappa": (0.2, 0.05), "psi": (0.3, 1.0)}
    ratios = fourth_order_ratios(params)
    assert np.all((ratios > 13) & (ratios < 19)), ratios


def test_rectangular_wave_has_mean_one_and_steps_on_its_switches():
    k_single, k_double = rectangular_levels(1.6, 1.5)
    assert k_single * 0.4 + k_double * 0.6 == pytest.approx(1.0, rel=1e-14)
    # 256 (eps - 1) is no integer here: only a shortened step that lands on the switch keeps
    # RK4 fourth-order on the jumping stiffness (a straddling step would make it first-order)
    params = {"Omega": np.array([0.9, 1.7]), "b": 0.0, "stiffness": "rectangular",
              "contact_ratio": 1.6003, "stiffness_ratio": 1.8}
    ratios = fourth_order_ratios(params, steps=(64, 128, 256), reference_steps=4096)
    assert np.all((ratios > 13) & (ratios < 19)), ratios


def test_diverging_lane_stops_alone():
    params = {"Omega": np.array([1.0, 1.0]), "xi": np.array([0.05, 0.0]), "b": 0.0, "kappa": (0.0,),
              "f_h": 0.1}
    out = integrate_lanes(SDOF, params, RK4Settings(transient_periods=200, kept_periods=40, divergence_bound=5.0),
                          np.zeros(2))
    # undamped resonance grows linearly without bound; the damped lane settles
    assert out.status.tolist() == [0, 1]
    assert np.isfinite(out.poincare[0]).all() and np.isnan(out.poincare[1]).all()
    assert detect_period(out.poincare[:, :, 0], out.x_max, out.x_min, max_period=8).tolist() == [1, -1]


def test_time_varying_backlash_agrees_with_an_independent_integrator():
    from scipy.integrate import solve_ivp

    omega, xi, f_h, f_m, kappa, b, alpha = 1.8, 0.05, 0.2, 0.1, 0.2, 1.0, 0.3
    params = {"Omega": np.array([omega]), "xi": xi, "f_h": f_h, "f_m": f_m, "kappa": (kappa,), "b": b,
              "backlash_alpha": alpha}
    settings = RK4Settings(steps_per_period=512, transient_periods=0, kept_periods=30)
    out = integrate_lanes(SDOF, params, settings, np.zeros(2))
    constant = integrate_lanes(SDOF, {**params, "backlash_alpha": 0.0}, settings, np.zeros(2))

    def rhs(t, y):
        x, v = y
        gap = b * (1 + alpha * np.sin(omega * t))
        elastic = max(x - gap, 0.0) + min(x + gap, 0.0)
        force = f_m + f_h * omega**2 * np.cos(omega * t)
        return [v, force - 2 * xi * v - (1 + kappa * np.cos(omega * t)) * elastic]

    period = 2 * np.pi / omega
    times = period * np.arange(1, 31)
    ref = solve_ivp(rhs, (0, times[-1]), [0.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-12, t_eval=times,
                    max_step=period / 128)
    # RK4 is second-order locally where x crosses the moving backlash boundary inside a step
    np.testing.assert_allclose(out.poincare[0].T, ref.y, atol=1e-5)
    # the teeth separate here, so the modulation must show in the response
    assert out.x_min.min() < b and np.abs(out.poincare - constant.poincare).max() > 1e-2
