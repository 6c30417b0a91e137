"""Memory states (set at switching-surface crossings, no ODE) in every solver: against the exact
approach velocity of a free oscillator, and their variational treatment against finite differences
of the event-located flow and against the Floquet exponents."""

import numpy as np
import pytest

from gearmodels import RK4Settings, integrate_lanes
from gearmodels.analysis.lyapunov import LyapunovSettings, lyapunov_spectrum
from gearmodels.analysis.orbits import Flow, shoot
from gearmodels.models.base import ModelError
from memory_model import MODEL

# x = sin tau from (0, 1): the contact begins where sin tau = 1/2, with x' = sqrt(3)/2
FREE = {"xi": 0.0, "Omega": 1.0, "gap": 0.5}
APPROACH = np.sqrt(0.75)
# a forced period-1 orbit with one contact per period (found by a long transient)
FORCED = {"xi": 0.05, "Omega": 0.9, "F": 0.8, "k_c": 5.0, "beta": 0.5, "gap": 0.5}


def test_the_lane_kernel_sets_the_approach_velocity_at_the_located_crossing():
    errors = []
    for steps in (64, 256, 512):
        out = integrate_lanes(MODEL, FREE, RK4Settings(steps_per_period=steps, transient_periods=0, kept_periods=2),
                              np.array([0.0, 1.0, 1.0]))
        errors.append(np.abs(out.poincare[0, :, 2] - APPROACH).max())
    # the crossing on the step's Hermite interpolant: fourth order, like RK4 (measured 7e-7, 1.3e-9, 7e-11)
    assert errors[0] / errors[1] > 4**4 * 0.5
    assert errors[2] < 1e-10


def test_the_orbit_integrator_sets_it_at_the_event():
    flow = Flow(MODEL, FREE, steps_per_period=512)
    result = flow.run(np.array([0.0, 1.0, 1.0]), 1)
    rising = [event for event in result.events if event.state[0] < 0.5 + 1e-9 and event.state[1] > 0]
    assert len(result.events) == 2 and len(rising) == 1
    assert abs(result.state[2] - APPROACH) < 1e-11


def test_the_monodromy_crosses_the_reset_like_finite_differences_of_the_flow():
    start = integrate_lanes(MODEL, FORCED, RK4Settings(steps_per_period=512, transient_periods=300, kept_periods=1),
                            np.array([0.0, 0.0, 1.0])).poincare[0, -1]
    flow = Flow(MODEL, FORCED, steps_per_period=512)
    orbit = shoot(flow, start, 1)
    y = orbit.state
    differences = np.column_stack([(flow.run(y + 1e-6 * e, 1, variational=False).state
                                    - flow.run(y - 1e-6 * e, 1, variational=False).state) / 2e-6 for e in np.eye(3)])
    # measured 2.7e-9; leaving the reset out of the variational equations misses by 1.1
    np.testing.assert_allclose(orbit.monodromy, differences, atol=1e-7)
    without_reset = Flow(MODEL, FORCED, steps_per_period=512, saltation=False).run(y, 1).monodromy
    assert np.abs(without_reset - differences).max() > 0.5
    # the tangent kernel resets the tangent vectors the same way: its two leading exponents are
    # the Floquet exponents of the complex pair of multipliers (the third multiplier is 0: u is
    # forgotten at every impact)
    spectrum = lyapunov_spectrum(MODEL, FORCED, LyapunovSettings(steps_per_period=1024, transient_periods=100,
                                                                 averaging_periods=400), y)
    floquet = np.log(np.abs(orbit.multipliers[:2])) / (2 * np.pi / FORCED["Omega"])
    np.testing.assert_allclose(spectrum.exponents[0, :2], floquet, rtol=3e-3)


def test_memory_states_need_a_memory_function():
    import dataclasses
    with pytest.raises(ModelError, match="model 'contact_memory': memory states"):
        dataclasses.replace(MODEL, memory=None)
