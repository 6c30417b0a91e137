"""Period detection on constructed Poincare sequences and on a period-2 gear response."""

import numpy as np
from scipy.integrate import solve_ivp

from gearmodels import RK4Settings, detect_period, get_model, integrate_lanes


def test_constructed_sequences():
    k = np.arange(64)
    rng = np.random.default_rng(0)
    x = np.stack([
        np.full(64, 0.7),  # period 1
        np.where(k % 2, 1.0, -0.5),  # period 2
        np.array([0.1, 0.9, 0.4])[k % 3] + 1e-9 * rng.standard_normal(64),  # period 3 within tolerance
        np.array([0.1, 0.9, 0.4, 0.2, 0.3])[k % 5],  # period 5 (above the max of 4 below)
        rng.standard_normal(64),  # no period
        np.where(k == 40, np.nan, 0.0),  # diverged
    ])
    x_max, x_min = np.ones((6, 64)), -np.ones((6, 64))
    assert detect_period(x, x_max, x_min, max_period=4, rtol=1e-6, atol=1e-12).tolist() == [1, 2, 3, 0, 0, -1]
    # the period-2 sequence is also period-4, but the smallest period is reported
    assert detect_period(x[1:2], x_max[:1], x_min[:1], max_period=8).tolist() == [2]


def test_period_two_gear_response_agrees_with_an_independent_integrator():
    sdof = get_model("sdof")
    omega, xi, f_h, f_m, kappa, b = 1.95, 0.03, 0.2, 0.4, 0.2, 1.0
    params = {"Omega": np.array([omega]), "xi": xi, "f_h": f_h, "f_m": f_m, "kappa": (kappa,), "b": b}
    out = integrate_lanes(sdof, params, RK4Settings(transient_periods=300, kept_periods=16), np.zeros(2))
    assert detect_period(out.poincare[:, :, 0], out.x_max, out.x_min, max_period=8).tolist() == [2]

    def rhs(t, y):
        x, v = y
        elastic = max(x - b, 0.0) + min(x + b, 0.0)
        force = f_m + f_h * omega**2 * np.cos(omega * t)
        return [v, force - 2 * xi * v - (1 + kappa * np.cos(omega * t)) * elastic]

    period = 2 * np.pi / omega
    times = period * np.arange(300, 302 + 1)
    ref = solve_ivp(rhs, (0, times[-1]), [0.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-12, t_eval=times,
                    max_step=period / 64)
    # the two alternating stroboscopic states, and that they differ (a genuine period-2)
    np.testing.assert_allclose(out.poincare[0, :2].T, ref.y[:, 1:3], atol=2e-6)
    assert abs(ref.y[0, 1] - ref.y[0, 2]) > 1e-2
