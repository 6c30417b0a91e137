"""Motion classification: the 0-1 test on constructed sequences, the decision rule, real gear points."""

import numpy as np
import pytest

from gearmodels.analysis.classify import (CHAOTIC, DIVERGED, LONG_PERIODIC, PERIODIC, QUASI_PERIODIC, UNRESOLVED,
                                 MotionRule, classify_lanes, classify_motion, zero_one_test)

N = 1000
J = np.arange(N)
GOLDEN = (np.sqrt(5) - 1) / 2


def logistic(r, n=N, skip=500, x0=0.3):
    x = np.empty(n + skip)
    x[0] = x0
    for i in range(1, x.size):
        x[i] = r * x[i - 1] * (1 - x[i - 1])
    return x[skip:]


def test_zero_one_test_is_near_zero_for_periodic_and_quasi_periodic_and_near_one_for_chaos():
    rng = np.random.default_rng(0)
    regular = np.stack([
        np.full(N, 0.7),                                                  # period 1 (a fixed point)
        np.where(J % 2, 1.0, -0.5),                                       # period 2
        np.array([0.1, 0.9, 0.4])[J % 3] + 1e-9 * rng.standard_normal(N),  # period 3 with rounding noise
        np.sin(2 * np.pi * J / 40) + np.cos(6 * np.pi * J / 40),           # period 40 (beyond any max_period)
        logistic(3.5),                                                    # the logistic map's period-4 orbit
        np.cos(2 * np.pi * GOLDEN * J) + 0.3,                             # quasi-periodic: one irrational rotation
        np.cos(np.sqrt(2) * J) + 0.5 * np.sin(np.sqrt(3) * J) ** 2,      # two incommensurate frequencies
        np.cos(2 * np.pi * GOLDEN * J + 0.5 * np.sin(2 * np.pi * np.sqrt(2) * J)),  # a 2-torus, nonlinear observable
    ])
    chaotic = np.stack([logistic(4.0), logistic(3.9), rng.standard_normal(N)])
    k_regular = zero_one_test(regular)
    k_chaotic = zero_one_test(chaotic)
    # GM 2009: K -> 0 for regular and K -> 1 for chaotic dynamics as N grows; at N = 1,000 the
    # modified mean-square displacement keeps |K| within a few hundredths of the limits
    assert np.abs(k_regular).max() < 0.05
    assert k_chaotic.min() > 0.99
    # the median over the random c does not depend on the draw
    for seed in (1, 2):
        np.testing.assert_allclose(zero_one_test(chaotic, MotionRule(seed=seed)), k_chaotic, atol=5e-3)
        assert np.abs(zero_one_test(regular, MotionRule(seed=seed))).max() < 0.05


def test_zero_one_test_marks_non_finite_lanes_and_needs_enough_samples():
    x = np.stack([logistic(4.0), np.where(J == 500, np.nan, 0.0)])
    k = zero_one_test(x)
    assert k[0] > 0.99 and np.isnan(k[1])
    with pytest.raises(ValueError, match="at least 100 samples"):
        zero_one_test(x[:, :99])


def test_decision_rule():
    tol, kt = 2e-3, 0.5
    rule = MotionRule(lyapunov_tol=tol, k_threshold=kt)
    cases = [  # (period, lambda_1, K, expected)
        (2, -0.03, np.nan, PERIODIC),          # a detected period decides, K not needed
        (1, 5 * tol, 0.9, PERIODIC),           # ... whatever the other indicators say
        (-1, np.nan, np.nan, DIVERGED),
        (0, 0.05, 0.98, CHAOTIC),
        (0, 0.5 * tol, 0.02, QUASI_PERIODIC),
        (0, -0.5 * tol, 0.02, QUASI_PERIODIC),
        (0, -0.04, 0.01, LONG_PERIODIC),       # stable, regular, no period up to max_period
        (0, 0.05, 0.1, UNRESOLVED),            # lambda_1 says chaos, K says regular
        (0, 0.0, 0.9, UNRESOLVED),             # K says chaos, lambda_1 says regular
        (0, -0.04, 0.9, UNRESOLVED),
        (0, np.nan, 0.9, UNRESOLVED),          # a missing exponent never makes chaos
        (0, 1.01 * tol, 0.51, CHAOTIC),        # just above both thresholds
        (0, 0.99 * tol, 0.51, UNRESOLVED),
        (0, 1.01 * tol, 0.49, UNRESOLVED),
    ]
    period, lam, k, expected = (np.array(c) for c in zip(*cases))
    assert classify_motion(period, lam, k, rule).tolist() == expected.tolist()
    # samples that settle on a few points at the coarse tolerance are a slowly converging orbit,
    # not a torus, even with lambda_1 near zero
    coarse = np.where(expected == QUASI_PERIODIC, 3, 0)
    assert classify_motion(period, lam, k, rule, coarse).tolist() == np.where(
        expected == QUASI_PERIODIC, LONG_PERIODIC, expected).tolist()


def test_classify_lanes_runs_the_test_only_without_a_period_and_refuses_short_records():
    # a period-3 orbit converging slowly (multiplier 0.995 per period): no period at the fine tolerance
    slow = np.array([0.1, 0.9, 0.4])[J % 3] + 0.5 * 0.995 ** J
    x = np.stack([np.where(J % 2, 1.0, -0.5), logistic(4.0), np.cos(2 * np.pi * GOLDEN * J), slow])
    swing = (np.ones_like(x), np.zeros_like(x))
    motion, k = classify_lanes(x, *swing, np.array([2, 0, 0, 0]), np.array([-0.05, 0.3, 0.0, -1e-3]), 8)
    assert motion.tolist() == [PERIODIC, CHAOTIC, QUASI_PERIODIC, LONG_PERIODIC]
    assert np.isnan(k[0]) and k[1] > 0.99 and abs(k[2]) < 0.05
    with pytest.raises(ValueError, match="at least 1000 samples"):
        classify_lanes(x[:, :999], *(s[:, :999] for s in swing), np.array([2, 0, 0, 0]), np.zeros(4), 8)
    # periodic lanes alone need no long record
    assert classify_lanes(x[:1, :64], *(s[:1, :64] for s in swing), np.array([2]), np.array([-0.05]), 8)[0].tolist() \
        == [PERIODIC]


def test_real_gear_points_of_each_type():
    """SDOF gear pair at the seed002_sdof_lyapunov choices (light load, xi = 0.05): a period-1, a
    period-2, a chaotic point, a slowly converging orbit near a bifurcation and a diverged lane."""
    from gearmodels import RK4Settings, detect_period, get_model, integrate_lanes
    from gearmodels.analysis.lyapunov import LyapunovSettings, lyapunov_spectrum

    sdof = get_model("sdof")
    xi = 0.05
    params = {"Omega": np.array([0.6, 1.7, 1.5, 0.8925]), "xi": xi, "f_h": 0.2, "f_m": 0.1, "kappa": (0.2,), "b": 1.0}
    out = integrate_lanes(sdof, params, RK4Settings(transient_periods=300, kept_periods=1000), np.zeros(2))
    x = out.poincare[:, :, 0]
    period = detect_period(x, out.x_max, out.x_min, max_period=16)
    spectrum = lyapunov_spectrum(sdof, params, LyapunovSettings(transient_periods=100, averaging_periods=1000),
                                 out.poincare[:, -1, :].T)
    largest = spectrum.exponents[:, 0]
    motion, k = classify_lanes(x, out.x_max, out.x_min, period, largest, 16)
    assert period.tolist() == [1, 2, 0, 0]
    assert motion.tolist() == [PERIODIC, PERIODIC, CHAOTIC, LONG_PERIODIC]
    # stable orbits with complex multipliers: both exponents -xi (they sum to -2 xi)
    np.testing.assert_allclose(largest[:2], -xi, atol=1e-3)
    assert largest[2] > 0.05 and k[2] > 0.95
    # near the bifurcation lambda_1 is within the zero tolerance, the test regular, the samples settle
    assert abs(largest[3]) < 2e-3 and abs(k[3]) < 0.1
    diverged = integrate_lanes(sdof, params, RK4Settings(transient_periods=10, kept_periods=1000,
                                                         divergence_bound=0.5), np.zeros(2))
    period = detect_period(diverged.poincare[:, :, 0], diverged.x_max, diverged.x_min, max_period=16)
    assert classify_lanes(diverged.poincare[:, :, 0], diverged.x_max, diverged.x_min, period, np.full(4, np.nan),
                          16)[0].tolist() == [DIVERGED] * 4


def test_a_long_max_period_does_not_outgrow_the_coarse_check():
    # 1,000 samples allow a coarse check of the last 250 for periods up to 125 only
    rotation = np.cos(2 * np.pi * GOLDEN * J)[None, :]
    motion, k = classify_lanes(rotation, np.ones((1, N)), -np.ones((1, N)), np.array([0]), np.array([0.0]),
                               max_period=200)
    assert motion[0] == QUASI_PERIODIC and k[0] < 0.05
