"""Hydra multirun (-m): each job its own store; sweeps an axis should do and bad jobs refused up front."""

import json

import pytest
import xarray as xr

from pipeline import api
from pipeline.multirun import job_study_name, multirun_stores, swept_keys
from pipeline.store import done_mask
from tests.conftest import TINY, run_cli


def test_each_job_of_a_multirun_writes_its_own_store(tmp_path):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    result = run_cli("-m", "study=quickstart", "model.params.b=0.5,1.0", *TINY, "stage=run",
                     f"results_root={tmp_path / 'results'}", cwd=cwd)
    assert result.returncode == 0, result.stderr
    stores = multirun_stores(tmp_path / "results", "quickstart")
    assert [p.parent.name for p in stores] == ["quickstart--model.params.b_0.5", "quickstart--model.params.b_1.0"]
    for store, b in zip(stores, (0.5, 1.0)):
        assert done_mask(store).all()
        with xr.open_zarr(store) as ds:
            assert json.loads(ds.attrs["model_params"])["b"] == b
            assert ds.attrs["study"] == store.parent.name
    # Hydra's record of the sweep stays beside the stores, not in the working directory
    assert not any(cwd.iterdir())
    # the API lists the jobs' stores under their study names and opens each by name
    listed = api.stores("quickstart", tmp_path / "results")
    assert listed == {p.parent.name: p for p in stores}
    assert api.open_study("quickstart--model.params.b_1.0", tmp_path / "results").sizes["frequency"] == 10


@pytest.mark.parametrize("sweep, key, hint", [
    ("model.params.xi=0.03,0.05", "model.params.xi", "study.axes.damping.values"),
    ("model.params.force_ratio=1.0,3.0", "model.params.force_ratio", "study.axes.load_case.cases"),
])
def test_a_multirun_over_what_a_study_axis_sets_is_refused_with_the_axis_to_use(tmp_path, sweep, key, hint):
    result = run_cli("-m", "study=quickstart", sweep, f"results_root={tmp_path / 'results'}")
    assert_refused(result, key, hint)
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("sweep, parts", [
    ("model.params.b=0.5,-1", ("model.params.b = -1", "allowed b >= 0")),
    ("model.params.bb=0.5,1.0", ("model.params.bb",)),
    ("study=quickstart,nosuch", ("study/nosuch", "allowed quickstart")),
    ("study=quickstart,seed003_sdof_frequency study.name=mine", ("study.name = 'mine'", "allowed a study.name per job")),
])
def test_a_multirun_with_a_bad_job_is_refused_with_one_line_before_any_job_runs(tmp_path, sweep, parts):
    result = run_cli("-m", *sweep.split(), f"results_root={tmp_path / 'results'}")
    assert_refused(result, *parts)
    assert not (tmp_path / "results").exists()


def test_a_job_name_carries_the_swept_settings_of_the_store_safely():
    overrides = ["study=quickstart", "model.params.kappa=[0.2,0.1]", "solver.kept_periods=32", "executor.n_workers=2",
                 "results_root=/tmp/x"]
    swept = swept_keys(["study=quickstart", "model.params.kappa=[0.2,0.1],[0.3]", "solver.kept_periods=32",
                        "executor.n_workers=1,2", "results_root=/tmp/x"])
    assert swept == ["model.params.kappa", "executor.n_workers"]
    # the executor decides where it runs, not what the store holds: those jobs share a store
    assert job_study_name("quickstart", overrides, swept) == "quickstart--model.params.kappa_0.2_0.1"


def assert_refused(result, *parts):
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert all(part in lines[0] for part in parts), lines[0]
