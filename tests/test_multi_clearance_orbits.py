"""Seed 002's Table 2 on the 3-DOF multi-clearance model (conf/study/seed002_multi_clearance_orbits.yaml):
the continuation's period doublings against brute-force sweeps of the lane kernel, the multipliers
at the doublings, and the branch switches of a cascade whose doublings share their continuation
steps with grazings (a bearing contact appearing or ending)."""

import numpy as np
import pytest

from gearmodels.analysis.continuation import ContinuationSettings, coexistence_windows, continue_orbits
from gearmodels.analysis.orbits import Flow
from gearmodels.analysis.periodicity import detect_period
from gearmodels.integrate import RK4Settings, integrate_lanes
from gearmodels.models import get_model
from tests.conftest import make_config

MODEL = get_model("multi_clearance")
START, LOW = 1.53, 1.425


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    cfg = make_config(tmp_path_factory.mktemp("study"), "study=seed002_multi_clearance_orbits")
    params = {k: v for k, v in cfg.model.params.items() if v is not None}
    state = np.zeros(len(MODEL.states))
    for name, value in cfg.model.initial_state.items():
        state[MODEL.state_names.index(name)] = value
    return params, state


@pytest.fixture(scope="module")
def cascade(study):
    # from P1 just above the first doubling down into the P8 window (the study runs 1.58 to 1.40)
    params, state = study
    start = Flow(MODEL, {**params, "Omega": START}).run(state, 400, variational=False).state
    return continue_orbits(MODEL, params, "Omega", START, start, bounds=(LOW, START), direction=-1,
                           settings=ContinuationSettings(step=0.01, max_step=0.02, max_period=8))


def _doublings(result):
    return [b for b in result.bifurcations if b.kind == "period_doubling"]


def _sweep_periods(params, state, omega, transient=3000, steps=256):
    settings = RK4Settings(transient_periods=transient, kept_periods=32, steps_per_period=steps)
    kernel = integrate_lanes(MODEL, {**params, "Omega": omega}, settings, state)
    return detect_period(kernel.poincare[:, :, 0], kernel.x_max, kernel.x_min, max_period=16, rtol=1e-5)


def test_the_cascade_doubles_at_multipliers_minus_one(cascade):
    doublings = _doublings(cascade)
    # the P2 -> P4 doubling's continuation step also holds a grazing (16 events, then 14): it is
    # still a smooth doubling, and the P4 branch must start from it
    assert [b.period for b in doublings][:3] == [1, 2, 4]
    for b in doublings:
        assert np.abs(b.point.multipliers + 1.0).min() < 1e-6
    assert [round(b.point.parameter, 3) for b in doublings[:3]] == [1.514, 1.501, 1.435]
    # the bearings open and close every period: more switching events than the mesh's two
    assert doublings[0].point.n_events > 2


def test_switched_branches_are_new_orbits_stable_below_their_doubling(cascade):
    for doubling in _doublings(cascade)[:3]:
        branch = next(b for b in cascade.branches if b.period == 2 * doubling.period
                      and b.points[0].parameter == doubling.point.parameter)
        below = branch.points[1]
        assert below.parameter < doubling.point.parameter and below.stable
        # not the old orbit traversed twice: the two halves of the period differ
        half = below.poincare[doubling.period]
        assert np.abs(half - below.state).max() > 1e-3


def test_first_doubling_where_the_brute_force_period_changes(cascade, study):
    params, state = study
    first = _doublings(cascade)[0].point.parameter
    omega = np.round(np.arange(1.505, 1.52501, 0.001), 6)
    # 1,024 steps per period: at the study's 256 the fixed-step kernel, which does not locate the
    # impacts, keeps a small period-2 oscillation up to 1.5165, where P1 is stable (README)
    period = _sweep_periods(params, state, omega, steps=1024)
    change = omega[np.flatnonzero(period == 1)[0]]  # the lowest frequency with period one
    assert set(period[omega < change]) == {2}
    # the doubling between the last period-2 and the first period-1 frequency, or one step
    # below: next to a multiplier -1 the transients decay slowly
    assert change - 0.002 <= first <= change


def test_table_2_windows_seen_by_long_integration(cascade, study):
    params, state = study
    windows = sorted(coexistence_windows(cascade, (LOW, START)), key=lambda w: -w.start)
    layout = [(w.orbits, w.stable) for w in windows[:4]]
    assert layout == [({1: 1}, {1: 1}), ({1: 1, 2: 1}, {2: 1}), ({1: 1, 2: 1, 4: 1}, {4: 1}),
                      ({1: 1, 2: 1, 4: 1, 8: 1}, {8: 1})]
    mids = np.array([0.5 * (w.start + w.end) for w in windows[:4]])
    assert list(_sweep_periods(params, state, mids, transient=4000)) == [1, 2, 4, 8]
