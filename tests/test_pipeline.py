"""The study pipeline end to end: store layout, resume, refusal of a different config."""

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from pipeline import run as run_module
from pipeline.config import ConfigError, store_path
from pipeline.plan import make_plan
from pipeline.run import run_study
from pipeline.store import VOLATILE_ATTRS, create_or_open, done_mask, write_counts
from pipeline.tasks import run_chunk


def comparable(path):
    ds = xr.open_zarr(path).load()
    for key in VOLATILE_ATTRS:
        ds.attrs.pop(key)
    return ds


def test_study_runs_end_to_end_and_opens_with_plain_xarray(tiny):
    cfg = tiny("study.plots.poincare_points=[{load_case:heavy,damping:0.05,frequency:1.0}]")
    path = run_study(cfg)
    assert path == store_path(cfg)
    assert done_mask(path).all() and (write_counts(path) == 1).all()
    figures = sorted(p.name for p in (path.parent / "figures").iterdir())
    assert figures == ["bifurcation.png", "period_map.png", "poincare_maps.png", "series.png"]
    script = (
        "import sys, xarray as xr\n"
        f"ds = xr.open_zarr({str(path)!r})\n"
        "assert not any(m.split('.')[0] in ('gearmodels', 'pipeline') for m in sys.modules)\n"
        "heavy = ds.poincare.sel(load_case='heavy', damping=0.05, state='x')\n"
        "print(ds.sizes['frequency'], heavy.shape, ds.frequency.attrs['long_name'], ds.poincare.attrs['units'])\n"
    )
    shown = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    assert shown.split()[:4] == ["10", "(10,", "16)", "dimensionless"]
    ds = xr.open_zarr(path)
    assert ds.sizes == {"load_case": 2, "damping": 3, "frequency": 10, "cycle": 16, "state": 2,
                        "series_point": 2, "sample": 16 * 256, "output": 3}
    assert (ds.status.values == 0).all()
    # heavy load keeps the teeth in contact at these frequencies: period-1 motion throughout
    assert (ds.period.sel(load_case="heavy").values == 1).all()
    assert ds.force_ratio.values.tolist() == [0.5, 2.0]
    np.testing.assert_allclose(ds.tau.values[:, 256], 2 * np.pi / ds.series_frequency.values)
    assert ds.attrs["config_hash"] == make_plan(cfg).config_hash


def test_interrupted_run_resumes_without_recomputing_and_matches_an_uninterrupted_run(tiny, tmp_path, monkeypatch,
                                                                                   tiny_reference):
    cfg = tiny(f"results_root={tmp_path / 'interrupted'}")
    path = store_path(cfg)
    # an interrupted run: the store exists and two of its six chunks were finished
    plan = create_or_open(path, make_plan(cfg))
    for cid in (0, 4):
        run_chunk(plan, str(path), cid)
    run_study(cfg)
    assert (write_counts(path) == 1).all()
    xr.testing.assert_identical(comparable(path), comparable(tiny_reference))

    # a finished study returns at once: no cluster is started and nothing is rewritten
    def no_cluster(*args, **kwargs):
        raise AssertionError("a finished study must not start a cluster")

    monkeypatch.setattr(run_module, "open_client", no_cluster)
    run_study(cfg)
    assert (write_counts(path) == 1).all()


def test_store_from_a_different_config_is_refused(tiny):
    path = run_study(tiny())
    before = comparable(path)
    with pytest.raises(ConfigError, match="different config"):
        run_study(tiny("study.axes.damping.values=[0.03,0.05,0.08]"))
    with pytest.raises(ConfigError, match="different config"):
        run_study(tiny("solver.steps_per_period=128"))
    xr.testing.assert_identical(comparable(path), before)
    # executor, chunking and paths are not part of the config identity
    run_study(tiny("chunk_points=7", "executor.threads_per_worker=2"))


def test_a_second_run_on_a_held_store_is_refused_and_a_stale_lock_is_taken_over(tiny):
    import json
    import os
    import socket

    from pipeline.lock import StoreLocked, lock_path, store_lock

    cfg = tiny()
    path = store_path(cfg)
    with store_lock(path):
        with pytest.raises(StoreLocked, match=f"in use by pid {os.getpid()} on {socket.gethostname()}"):
            run_study(cfg)
    assert not path.exists()
    # a lock left by a process that no longer exists
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    lock_path(path).write_text(json.dumps({"host": socket.gethostname(), "pid": int(gone.stdout), "since": "then"}))
    run_study(cfg)
    assert done_mask(path).all() and not lock_path(path).exists()


def test_verify_reports_a_crash_between_data_and_done_mark_and_the_rerun_repairs_it(tiny):
    import zarr

    from pipeline.run import StoreProblems
    from pipeline.store import BOOKKEEPING
    from pipeline.verify import verify_store

    cfg = tiny()
    path = run_study(cfg)
    reference = comparable(path)
    plan = make_plan(cfg)
    assert verify_store(path, plan).problems == 0
    book = zarr.open_group(str(path), mode="r+")[BOOKKEEPING]
    book["done"][3] = False  # data written, done mark lost: as a crash between the two
    report = verify_store(path, plan)
    assert report.data_without_done == [3] and report.problems == 0
    run_study(tiny("stage=run"))
    assert write_counts(path).tolist() == [1, 1, 1, 2, 1, 1]  # only that chunk was recomputed
    xr.testing.assert_identical(comparable(path), reference)
    # a done mark whose data is missing, and a point marked ok holding NaN, are problems
    (path / "x_max" / "c" / "1" / "0" / "0" / "0").unlink()
    zarr.open_group(str(path), mode="r+")["poincare"][0, 0, 0, 5, 0] = np.nan
    report = verify_store(path, plan)
    assert report.done_without_data == [3] and report.nan_where_done == 1 and report.problems == 2
    with pytest.raises(StoreProblems):
        run_study(tiny("stage=verify"))


def test_diverging_lanes_are_recorded_and_never_stop_the_sweep(tiny):
    from pipeline.verify import verify_store

    # undamped, the light-load lanes near resonance grow past this bound; damped ones stay below
    cfg = tiny("study.axes.damping.values=[0.0,0.03,0.07]", "solver.divergence_bound=3.0")
    path = run_study(cfg)
    ds = xr.open_zarr(path)
    status, period = ds.status.values, ds.period.values
    assert done_mask(path).all()
    assert (status == 1).any() and (status == 0).any()
    assert ((status == 1) == (period == -1)).all()
    assert np.isnan(ds.poincare.values[status == 1]).all() and np.isfinite(ds.poincare.values[status == 0]).all()
    report = verify_store(path, make_plan(cfg))
    assert report.problems == 0 and report.diverged == int((status == 1).sum())
