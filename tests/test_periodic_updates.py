"""Parameters set once per forcing period (gearmodels.updates): the same records as one call where
nothing changes, exact steady states of a linear oscillator after a change, feedback on the state."""

import dataclasses

import numpy as np
import pytest

from gearmodels import RK4Settings, get_model, integrate_lanes
from gearmodels.models.base import Record
from gearmodels.params import ParameterError
from gearmodels.updates import integrate_with_updates

SDOF = get_model("sdof")
# a per-period record besides the built-in ones: the fraction of the period in drive-side contact
WITH_RECORD = dataclasses.replace(SDOF, records=(Record("x_positive", "fraction", "x", "fraction of x > 0"),))

# chaotic, periodic and rectangular-stiffness lanes; the large excitation of the last lane diverges
MIXED = {"xi": 0.05, "b": 1.0, "f_m": 0.1, "f_h": np.array([0.2, 0.2, 0.1, 0.2, 40.0]),
         "Omega": np.array([1.55, 0.9, 1.2, 1.4, 1.0]),
         "stiffness": np.array(["fourier", "fourier", "rectangular", "rectangular", "fourier"], dtype=object)}
MIXED_SETTINGS = RK4Settings(steps_per_period=128, transient_periods=30, kept_periods=12, max_local_maxima=4,
                             divergence_bound=50.0)


def assert_same_response(a, b):
    for name in ("poincare", "scalar_records", "peak_records", "series", "status"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_constant_schedule_and_idle_callback_give_one_call_bitwise():
    plain = integrate_lanes(WITH_RECORD, MIXED, MIXED_SETTINGS, np.array([0.5, 0.0]), series_lanes=(0, 3))
    assert plain.status.tolist() == [0, 0, 0, 0, 1]  # the divergence path is part of the comparison
    n_periods = MIXED_SETTINGS.transient_periods + MIXED_SETTINGS.kept_periods
    constant = {"f_m": np.full((n_periods, 5), 0.1), "xi": np.full(n_periods, 0.05)}
    scheduled, used = integrate_with_updates(WITH_RECORD, MIXED, MIXED_SETTINGS, np.array([0.5, 0.0]),
                                             schedule=constant, series_lanes=(0, 3))
    assert_same_response(scheduled, plain)
    assert set(used) == {"f_m", "xi"} and (used["f_m"] == 0.1).all()
    # a callback makes the kernel run one period per call; the callback sees NaN in the diverged lane
    seen = []
    stepwise, used = integrate_with_updates(WITH_RECORD, MIXED, MIXED_SETTINGS, np.array([0.5, 0.0]),
                                            update=lambda period, state: seen.append(state) or None,
                                            series_lanes=(0, 3))
    assert_same_response(stepwise, plain)
    assert used == {} and len(seen) == n_periods
    kept = np.array(seen[MIXED_SETTINGS.transient_periods + 1:])  # (kept - 1, n_state, L)
    np.testing.assert_array_equal(kept[:, :, :4], plain.poincare[:4, :-1].transpose(1, 2, 0))
    assert np.isnan(seen[-1][:, 4]).all()


def linear_start_state(f_m, f_h, omega, xi, phi=0.0):
    """x(0), x'(0) of the periodic steady state of x'' + 2 xi x' + x = f_m + f_h Omega^2 cos(Omega tau + phi)."""
    response = f_h * omega**2 * np.exp(1j * phi) / (1.0 - omega**2 + 2j * xi * omega)
    return np.array([f_m + response.real, (1j * omega * response).real])


LINEAR = {"xi": 0.05, "b": 0.0, "kappa": [0.0], "f_h": 0.05, "Omega": np.array([0.8, 1.3, 2.1])}


def test_a_switched_mean_load_gives_the_exact_new_steady_state():
    settings = RK4Settings(steps_per_period=256, transient_periods=300, kept_periods=400)
    switch = 400  # period 100 of the kept ones
    f_m = np.where(np.arange(700)[:, None] < switch, 0.1, np.array([0.3, 0.05, 0.1]))
    out, used = integrate_with_updates(SDOF, {**LINEAR, "f_m": 0.1}, settings, np.zeros(2), schedule={"f_m": f_m})
    np.testing.assert_array_equal(used["f_m"], f_m)
    omega, new = LINEAR["Omega"], np.array([0.3, 0.05, 0.1])
    # exp(-xi tau) over 250 periods of 2 pi / Omega leaves < 1e-16 of a transient: the periodic
    # steady states, within RK4's error at 256 steps (2e-9 here)
    before, after = out.poincare[:, 50:100], out.poincare[:, 350:]
    for got, load in ((before, 0.1), (after, new)):
        exact = linear_start_state(load, 0.05, omega, 0.05).T[:, None]
        np.testing.assert_allclose(got, np.broadcast_to(exact, got.shape), rtol=0, atol=1e-8)
    # the discrete map is affine and x = f_m, x' = 0 is its fixed point under a constant load, so
    # the new steady state is the old one shifted by exactly the change of f_m
    shift = np.stack([new - 0.1, np.zeros(3)], axis=-1)[:, None]
    np.testing.assert_allclose(after - before, np.broadcast_to(shift, before.shape), rtol=0, atol=1e-14)
    # in between, the new load's own transient: a plain call from the state at the switch
    resumed = integrate_lanes(SDOF, {**LINEAR, "f_m": np.array([0.3, 0.05, 0.1])},
                              RK4Settings(steps_per_period=256, transient_periods=0, kept_periods=300),
                              out.poincare[:, 99].T)
    np.testing.assert_allclose(out.poincare[:, 100:], resumed.poincare, rtol=0, atol=1e-14)
    np.testing.assert_allclose(out.x_max[:, 100:], resumed.x_max, rtol=0, atol=1e-14)


def test_feedback_on_the_mean_load_drives_the_period_start_to_a_target():
    # integral control: each period the load moves by gain * (target - x at the period start)
    target, gain = 0.4, 0.1
    settings = RK4Settings(steps_per_period=256, transient_periods=100, kept_periods=200)
    loads, starts = [np.full(3, 0.1)], []

    def control(period, state):
        starts.append(state[0].copy())
        if period == 0:
            return None
        loads.append(loads[-1] + gain * (target - state[0]))
        return {"f_m": loads[-1]}

    out, used = integrate_with_updates(SDOF, {**LINEAR, "f_m": 0.1}, settings, np.zeros(2), update=control)
    np.testing.assert_array_equal(used["f_m"], np.array(loads))
    # the controller sees the state the records show at the end of the previous period
    np.testing.assert_array_equal(np.array(starts[101:]), out.poincare[:, :-1, 0].T)
    # no steady-state error: x at every period start is the target, with the load that puts it there
    np.testing.assert_allclose(out.poincare[:, -20:, 0], target, rtol=0, atol=1e-11)
    # within RK4's error at 256 steps of the exact periodic response's offset
    offset = linear_start_state(0.0, 0.05, LINEAR["Omega"], 0.05)[0]
    np.testing.assert_allclose(used["f_m"][-1], target - offset, rtol=0, atol=1e-8)


def test_a_parameter_that_moves_the_switching_phases_is_refused():
    params = {"stiffness": "rectangular", "Omega": np.array([1.0, 1.2])}
    settings = RK4Settings(steps_per_period=64, transient_periods=3, kept_periods=2)
    ratio = np.where(np.arange(5)[:, None] < 2, 1.6, np.array([1.6, 1.7]))
    with pytest.raises(ParameterError, match=r"^contact_ratio cannot change between periods \(at period 2\): it "
                                             r"moves the switching phases of model 'sdof'"):
        integrate_with_updates(SDOF, params, settings, np.zeros(2), schedule={"contact_ratio": ratio})
    # the stiffness ratio changes the wave's levels, not its switching instants
    integrate_with_updates(SDOF, params, settings, np.zeros(2), schedule={"stiffness_ratio": ratio - 0.1})
    with pytest.raises(ParameterError, match="stiffness cannot change per period"):
        integrate_with_updates(SDOF, params, settings, np.zeros(2), update=lambda p, y: {"stiffness": "fourier"})
    with pytest.raises(ParameterError, match=r"f_m = -1 is out of range: allowed f_m >= 0"):
        integrate_with_updates(SDOF, params, settings, np.zeros(2), update=lambda p, y: {"f_m": -1.0})
