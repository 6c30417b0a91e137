"""A study against a real scheduler and workers started with the `dask` command-line tools."""

import json
import os
import subprocess
import sys
import time

import pytest
import xarray as xr

from pipeline.run import run_study
from tests.conftest import ROOT
from tests.test_pipeline import comparable


@pytest.fixture
def scheduler(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    info = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]  # the `dask` command-line tool of this environment
    procs = [subprocess.Popen(dask + ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                      "--scheduler-file", str(info)],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.time() + 60
        while not info.exists() and time.time() < deadline:
            time.sleep(0.2)
        procs.append(subprocess.Popen(dask + ["worker", "--scheduler-file", str(info),
                                              "--nworkers", "2", "--nthreads", "1", "--no-dashboard"],
                                      env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        yield json.loads(info.read_text())["address"]
    finally:
        for proc in reversed(procs):
            proc.terminate()
            proc.wait(timeout=30)


def test_study_on_an_external_scheduler_matches_the_local_cluster(tiny, tmp_path, scheduler):
    local = run_study(tiny())
    remote = run_study(tiny(f"results_root={tmp_path / 'remote'}", "executor=distributed",
                            f"executor.address={scheduler}", "chunk_points=7"))
    # same config, other executor and chunking: the same store
    xr.testing.assert_identical(comparable(remote), comparable(local))
