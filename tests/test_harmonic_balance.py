"""Harmonic balance (AFT) periodic orbits and their continuation, against the exact linear steady
state and the independent shooting method: folds of the impacting resonance, the convergence in the
number of harmonics, the period-doubling cascade, the pipeline path and the refusal of too few
harmonics."""

import numpy as np
import pytest
import xarray as xr
from scipy.optimize import brentq

from gearmodels.analysis.continuation import ContinuationSettings, coexistence_windows, continue_orbits
from gearmodels.analysis.harmonic_balance import HarmonicBalanceSettings, balanced_orbit, continue_harmonic_balance
from gearmodels.analysis.orbits import Flow, shoot
from gearmodels.models import get_model
from pipeline.continuation import continuation_hash
from pipeline.plan import make_plan
from tests.conftest import make_config, run_cli
from tests.test_continuation import CASCADE, _doubling_test
from tests.test_periodic_updates import linear_start_state

SDOF = get_model("sdof")
#: seed002_sdof_hysteresis's parameters (conf/study/seed002_sdof_hysteresis.yaml), its xi = 0.05 row
HYSTERESIS = {"xi": 0.05, "f_m": 0.1, "f_h": 0.1, "kappa": [0.2], "b": 1.0}


@pytest.mark.parametrize("f_m, b", [(0.1, 0.0), (2.0, 0.5)], ids=["b=0", "contact throughout"])
def test_harmonics_0_and_1_give_the_linear_steady_state_exactly(f_m, b):
    # kappa = 0 and no separation: x'' + 2 xi x' + (x - b) = f_m + f_h Omega^2 cos(Omega tau)
    xi, f_h, omega = 0.05, 0.2, 0.8
    orbit = balanced_orbit(SDOF, {"xi": xi, "f_m": f_m, "f_h": f_h, "kappa": [0.0], "b": b, "Omega": omega},
                           [0.3, 0.1], balance=HarmonicBalanceSettings(harmonics=1, samples=16),
                           settings=ContinuationSettings(steps_per_period=1024))
    response = f_h * omega**2 / (1.0 - omega**2 + 2j * xi * omega)
    velocity = 1j * omega * response
    exact = np.array([[b + f_m, response.real, -response.imag], [0.0, velocity.real, -velocity.imag]])
    assert np.abs(orbit.u[:-1].reshape(2, 3) - exact).max() < 1e-12
    assert np.abs(orbit.point.state - linear_start_state(f_m, f_h, omega, xi) - [b, 0.0]).max() < 1e-12
    rate = -xi + 1j * np.sqrt(1.0 - xi**2)
    multipliers = np.exp(np.array([rate, np.conj(rate)]) * 2.0 * np.pi / omega)
    assert np.sort_complex(orbit.point.multipliers) == pytest.approx(np.sort_complex(multipliers), abs=1e-8)


@pytest.fixture(scope="module")
def resonance_start():
    return Flow(SDOF, {**HYSTERESIS, "Omega": 0.5}).run([1.1, 0.0], 300, variational=False).state


@pytest.fixture(scope="module")
def shooting_resonance(resonance_start):
    return continue_orbits(SDOF, HYSTERESIS, "Omega", 0.5, resonance_start, bounds=(0.5, 1.0),
                           settings=ContinuationSettings(step=0.02, max_step=0.05, max_period=1))


def test_folds_of_the_impacting_resonance_agree_with_shooting(resonance_start, shooting_resonance):
    balanced = continue_harmonic_balance(SDOF, HYSTERESIS, "Omega", 0.5, resonance_start, bounds=(0.5, 1.0),
                                         settings=ContinuationSettings(step=0.02, max_step=0.05, max_period=1),
                                         balance=HarmonicBalanceSettings(harmonics=32, samples=256))
    folds = [b.point.parameter for b in balanced.bifurcations if b.kind == "fold"]
    reference = [b.point.parameter for b in shooting_resonance.bifurcations if b.kind == "fold"]
    assert len(folds) == len(reference) == 2
    assert np.abs(np.subtract(folds, reference)).max() < 1e-4  # measured 1.6e-5
    # both folds bound the impacting part of the branch, three orbits (two stable) between them
    assert [b.point.n_events for b in balanced.bifurcations] == [2, 2]
    middle = next(w for w in coexistence_windows(balanced, (0.5, 1.0)) if w.start < 0.7 < w.end)
    assert middle.orbits == {1: 3} and middle.stable == {1: 2}


def test_the_impacting_orbit_converges_as_harmonics_are_added(shooting_resonance):
    omega = 0.7
    near = min((p for p in shooting_resonance.branches[0].points if p.n_events and p.stable),
               key=lambda p: abs(p.parameter - omega))
    exact = shoot(Flow(SDOF, {**HYSTERESIS, "Omega": omega}, 2048), near.state).state
    harmonics = np.array([8, 16, 32, 64])
    errors = np.array([np.abs(balanced_orbit(SDOF, {**HYSTERESIS, "Omega": omega}, exact,
                                             balance=HarmonicBalanceSettings(h, 32 * h)).point.state - exact).max()
                       for h in harmonics])
    assert np.all(np.diff(errors) < 0)
    # the force's kinks make the coefficients decay as k^-4 and the truncation error as H^-3
    rate = -np.polyfit(np.log(harmonics), np.log(errors), 1)[0]
    assert rate > 2.5 and errors[-1] < 1e-6  # measured 3.3 and 2.8e-7


def test_period_doublings_of_the_cascade_agree_with_shooting():
    start = Flow(SDOF, {**CASCADE, "Omega": 1.62}).run([0.1, 0.0], 300, variational=False).state
    balanced = continue_harmonic_balance(SDOF, CASCADE, "Omega", 1.62, start, bounds=(1.44, 1.62), direction=-1,
                                         settings=ContinuationSettings(step=0.01, max_step=0.02, max_period=2),
                                         balance=HarmonicBalanceSettings(harmonics=32, samples=256))
    assert [b.period for b in balanced.branches] == [1, 2]
    assert [b.parent for b in balanced.branches] == [None, 0]
    doublings = [b for b in balanced.bifurcations if b.kind == "period_doubling"]
    assert [b.period for b in doublings] == [1, 2]
    for bif in doublings:
        # independently: where det(M + I) of shot orbits vanishes, near the balanced doubling
        lam = bif.point.parameter
        shot = brentq(_doubling_test, lam - 5e-4, lam + 5e-4, args=(bif.point.state.copy(), bif.period), xtol=1e-10)
        assert abs(lam - shot) < 1e-4  # measured 3.6e-6, 2.5e-6 (P4, P8: benchmarks/bench_harmonic_balance.py)


def test_the_continuation_stage_by_harmonic_balance_writes_the_same_outputs(tmp_path):
    result = run_cli(f"results_root={tmp_path}", "study=seed002_periodic_orbits", "stage=continuation",
                     "study.continuation.max_period=2", "study.continuation.method=harmonic_balance",
                     "study.continuation.harmonics=32", "study.continuation.samples=256")
    assert result.returncode == 0, result.stderr
    out = tmp_path / "seed002_periodic_orbits" / "continuation"
    rows = [row.split(" | ", 1)[1] for row in (out / "orbits.md").read_text().splitlines()[2:]]
    assert rows[0] == "P1 | P1 stable |" and "P1, P2 | P2 stable |" in rows
    with xr.open_dataset(out / "branches.nc") as ds:
        assert ds.attrs["method"] == "harmonic_balance" and ds.attrs["harmonics"] == 32
        assert set(ds.period.values) == {1, 2}
        doubling = np.unique(ds.Omega.values[ds.bifurcation.values == 2])
        # the shooting stage's doublings (tests/test_continuation.py)
        assert doubling == pytest.approx([1.4649322, 1.5735976], abs=1e-4)
    assert (out / "continuation.png").stat().st_size > 10_000
    assert (out / "bifurcations.csv").exists()


def test_the_method_and_its_settings_are_in_the_continuation_hash(tmp_path):
    hashes = {continuation_hash(make_plan(make_config(tmp_path, "study=seed002_periodic_orbits", *extra)))
              for extra in ([], ["study.continuation.method=harmonic_balance"],
                            ["study.continuation.method=harmonic_balance", "study.continuation.harmonics=16"])}
    assert len(hashes) == 3


@pytest.mark.parametrize("overrides, line", [
    (["study.continuation.period=2", "study.continuation.harmonics=1"],
     "error: study.continuation.harmonics = 1 is below the period's need: allowed an integer >= 2"),
    (["study.continuation.harmonics=300"], "error: study.continuation.samples = 512 is too few for 300 harmonics"),
], ids=["harmonics", "samples"])
def test_too_few_harmonics_or_samples_are_refused_before_any_work(tmp_path, overrides, line):
    result = run_cli(f"results_root={tmp_path / 'results'}", "study=seed002_periodic_orbits",
                     "study.continuation.method=harmonic_balance", *overrides)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert lines[0].startswith(line), lines[0]
    assert not (tmp_path / "results").exists()
