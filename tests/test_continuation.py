"""Pseudo-arclength continuation: folds of the softening primary resonance with impacts, the
period-doubling cascade of the study, branch switching and the coexistence windows."""

import numpy as np
import pytest
import xarray as xr
from scipy.optimize import brentq

from gearmodels.analysis.continuation import ContinuationSettings, coexistence_windows, continue_orbits
from gearmodels.integrate import RK4Settings, integrate_lanes
from gearmodels.models import get_model
from gearmodels.analysis.orbits import Flow, shoot
from gearmodels.analysis.periodicity import detect_period
from pipeline.continuation import continuation_due, continuation_hash
from pipeline.plan import make_plan
from tests.conftest import cli_per_case, make_config, run_cli

SDOF = get_model("sdof")
RESONANCE = {"xi": 0.05, "f_m": 0.1, "f_h": 0.1, "kappa": [0.0], "b": 1.0}
CASCADE = {"xi": 0.05, "f_m": 0.1, "f_h": 0.4, "kappa": [0.3], "b": 1.0}


@pytest.fixture(scope="module")
def resonance():
    start = Flow(SDOF, {**RESONANCE, "Omega": 0.5}).run([1.1, 0.0], 300, variational=False).state
    return continue_orbits(SDOF, RESONANCE, "Omega", 0.5, start, bounds=(0.5, 1.0),
                           settings=ContinuationSettings(step=0.02, max_step=0.05, max_period=1))


def test_folds_of_the_softening_resonance(resonance):
    folds = [b for b in resonance.bifurcations if b.kind == "fold"]
    assert [round(b.point.parameter, 4) for b in folds] == [0.7314, 0.5853]
    points = resonance.branches[0].points
    for fold in folds:
        assert np.abs(fold.point.multipliers - 1.0).min() < 1e-6
        i = next(i for i, p in enumerate(points) if p is fold.point)
        # a turning point: the branch's parameter is extreme there
        sides = np.sign([points[i - 1].parameter - fold.point.parameter, points[i + 1].parameter - fold.point.parameter])
        assert sides[0] == sides[1] != 0
    windows = coexistence_windows(resonance, (0.5, 1.0))
    middle = next(w for w in windows if w.start < 0.65 < w.end)
    assert middle.orbits == {1: 3} and middle.stable == {1: 2}


def test_coexisting_stable_orbits_inside_the_folds_only():
    # independently: long-time integration from a grid of initial states, then shooting
    omega = np.array([0.55, 0.60, 0.65, 0.80])
    starts = [(x, v) for x in (-2.0, 0.0, 1.5, 3.0) for v in (-1.0, 1.0)]
    attractors = [[] for _ in omega]
    for y0 in starts:
        kernel = integrate_lanes(SDOF, {**RESONANCE, "Omega": omega}, RK4Settings(transient_periods=600, kept_periods=4),
                                 np.array(y0))
        for i, w in enumerate(omega):
            state = shoot(Flow(SDOF, {**RESONANCE, "Omega": w}), kernel.poincare[i, -1]).state
            if all(np.abs(state - a).max() > 1e-3 for a in attractors[i]):
                attractors[i].append(state)
    assert [len(a) for a in attractors] == [1, 2, 2, 1]


@pytest.fixture(scope="module")
def cascade():
    start = Flow(SDOF, {**CASCADE, "Omega": 1.62}).run([0.1, 0.0], 300, variational=False).state
    return continue_orbits(SDOF, CASCADE, "Omega", 1.62, start, bounds=(1.44, 1.62), direction=-1,
                           settings=ContinuationSettings(step=0.01, max_step=0.02, max_period=8))


def _doubling_test(omega, guess, period):
    orbit = shoot(Flow(SDOF, {**CASCADE, "Omega": omega}), guess, period)
    guess[:] = orbit.state
    return np.prod(orbit.multipliers + 1.0).real


def test_period_doubling_where_shooting_puts_it(cascade):
    doublings = [b for b in cascade.bifurcations if b.kind == "period_doubling"]
    assert [b.period for b in doublings] == [1, 2, 4, 8]
    first = brentq(_doubling_test, 1.56, 1.59, args=(np.array([0.5, 0.05]), 1), xtol=1e-11)
    assert doublings[0].point.parameter == pytest.approx(first, abs=1e-8)
    second = brentq(_doubling_test, 1.462, 1.468, args=(doublings[1].point.state.copy(), 2), xtol=1e-11)
    assert doublings[1].point.parameter == pytest.approx(second, abs=1e-8)
    for b in doublings:
        assert np.abs(b.point.multipliers + 1.0).min() < 1e-6


def test_branch_switching_follows_the_cascade(cascade):
    periods = [b.period for b in cascade.branches]
    assert periods == [1, 2, 4, 8]
    assert [b.parent for b in cascade.branches] == [None, 0, 1, 2]
    # each doubled branch starts at its parent's doubling and is stable just below it
    for branch, doubling in zip(cascade.branches[1:], cascade.bifurcations):
        assert branch.points[0].parameter == doubling.point.parameter
        assert branch.points[1].parameter < doubling.point.parameter and branch.points[1].stable
    # the stored P2 orbit is a true period-2 orbit: its two Poincare points differ
    p2 = cascade.branches[1].points[5]
    assert np.abs(p2.poincare[0] - p2.poincare[1]).max() > 1e-3


def test_table_2_windows(cascade):
    windows = coexistence_windows(cascade, (1.44, 1.62))
    by_start = sorted(windows, key=lambda w: -w.start)
    layout = [(w.orbits, w.stable) for w in by_start[:4]]
    assert layout == [({1: 1}, {1: 1}), ({1: 1, 2: 1}, {2: 1}), ({1: 1, 2: 1, 4: 1}, {4: 1}),
                      ({1: 1, 2: 1, 4: 1, 8: 1}, {8: 1})]
    # and the brute-force diagram sees each stable orbit inside its window
    mids = np.array([0.5 * (w.start + w.end) for w in by_start[:4]])
    kernel = integrate_lanes(SDOF, {**CASCADE, "Omega": mids}, RK4Settings(transient_periods=3000, kept_periods=32),
                             np.array([0.1, 0.0]))
    period = detect_period(kernel.poincare[:, :, 0], kernel.x_max, kernel.x_min, max_period=16, rtol=1e-5)
    assert list(period) == [1, 2, 4, 8]


BAD = [
    (["study.continuation.bounds=[1.6,1.5]"], "study.continuation.bounds", "lower < upper"),
    (["study.continuation.start=2.0"], "study.continuation.start = 2.0 is outside", "[1.44, 1.62]"),
    (["study.continuation.direction=sideways"], "study.continuation.direction", "up, down"),
    (["study.continuation.parameter=kappa"], "study.continuation.parameter = 'kappa'", "xi, Omega"),
    (["study.continuation.parameter=b", "study.continuation.bounds=[-1,2]", "study.continuation.start=0.5"],
     "study.continuation.bounds[0]", "b >= 0"),
    (["+study.continuation.at={damping: 0.05}"], "study.continuation.at.damping", "not a grid axis"),
    (["study.continuation.max_step=0.001"], "study.continuation.step", "min_step <= step <= max_step"),
]


@pytest.fixture(scope="module")
def refusals(request, tmp_path_factory):
    """Each BAD case's run of the command line, all run at once: ``{tuple(overrides): (result, folder)}``."""
    return cli_per_case(request, tmp_path_factory, "test_bad_continuation_settings_are_refused_before_any_work",
                        lambda folder, overrides: (f"results_root={folder / 'results'}", "study=seed002_periodic_orbits",
                                                   *overrides))


@pytest.mark.parametrize("overrides, key, allowed", BAD, ids=[b[0][0][:40] for b in BAD])
def test_bad_continuation_settings_are_refused_before_any_work(refusals, overrides, key, allowed):
    result, folder = refusals[tuple(overrides)]
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert key in lines[0] and allowed in lines[0], lines[0]
    assert not (folder / "results").exists()


def test_a_continuation_step_count_too_small_is_refused_under_its_own_key(tmp_path):
    result = run_cli(f"results_root={tmp_path / 'results'}", "study=seed003_frequency_damping",
                     "study.continuation.parameter=Omega", "study.continuation.start=0.5",
                     "study.continuation.bounds=[0.3,0.6]", "study.continuation.steps_per_period=16",
                     "+study.continuation.at={load_case:light,damping:0.03}")
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert lines[0].startswith("error: study.continuation.steps_per_period = 16 is too small"), lines[0]
    assert "allowed steps_per_period >= 34" in lines[0]
    assert not (tmp_path / "results").exists()


def test_continuation_stage_needs_a_parameter(tmp_path):
    result = run_cli(f"results_root={tmp_path / 'results'}", "stage=continuation")
    assert result.returncode == 2 and "study.continuation.parameter" in result.stderr


def test_continuation_stage_writes_table_branches_and_figure(tmp_path):
    result = run_cli(f"results_root={tmp_path}", "study=seed002_periodic_orbits", "stage=continuation",
                     "study.continuation.max_period=2")
    assert result.returncode == 0, result.stderr
    out = tmp_path / "seed002_periodic_orbits" / "continuation"
    assert (out / "orbits.md").read_text().splitlines()[2:4] == [
        "| 1.62000-1.57360 | P1 | P1 stable |", "| 1.57360-1.46493 | P1, P2 | P2 stable |"]
    with xr.open_dataset(out / "branches.nc") as ds:
        assert set(ds.period.values) == {1, 2}
        # the doubling point also opens the doubled branch, as its first row
        doubling = np.unique(ds.Omega.values[ds.bifurcation.values == 2])
        assert doubling == pytest.approx([1.4649322, 1.5735976], abs=1e-6)
    assert (out / "continuation.png").stat().st_size > 10_000
    assert not (tmp_path / "seed002_periodic_orbits" / "store.zarr").exists()  # no sweep at this stage


def test_changed_continuation_settings_are_never_answered_with_old_branches(tmp_path):
    cfg = make_config(tmp_path, "study=seed002_periodic_orbits")
    plan = make_plan(cfg)
    store = tmp_path / "seed002_periodic_orbits" / "store.zarr"
    out = store.parent / "continuation"
    out.mkdir(parents=True)
    assert continuation_due(plan, store)
    xr.Dataset(attrs={"config_hash": continuation_hash(plan)}).to_netcdf(out / "branches.nc")
    assert not continuation_due(plan, store)
    changed = make_config(tmp_path, "study=seed002_periodic_orbits", "study.continuation.max_period=4")
    assert continuation_due(make_plan(changed), store)
