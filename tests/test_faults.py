"""Faults injected into real sweeps: workers and the client killed with SIGKILL mid-run."""

import os
import signal

import numpy as np
import pytest
import xarray as xr

from pipeline.config import ExecutorConfig, store_path
from pipeline.executor import open_client
from pipeline.run import run_study
from pipeline.store import done_mask, write_counts
from tests.conftest import SLOW, TINY, run_cli, run_cli_killed_when, run_in_thread, wait_until
from tests.test_pipeline import comparable


@pytest.mark.parametrize("victims", [1, 2])
def test_sweep_survives_killed_workers_and_never_recomputes_a_finished_chunk(tiny, tmp_path, victims, slow_reference):
    with open_client(ExecutorConfig(n_workers=2, dashboard_address=None)) as client:
        cfg = tiny(*SLOW, f"results_root={tmp_path / 'killed'}", "executor=distributed",
                   f"executor.address={client.scheduler.address}")
        path = store_path(cfg)
        runner = run_in_thread(run_study, cfg)
        wait_until(lambda: path.exists() and done_mask(path).sum() >= 4)
        finished = np.flatnonzero(done_mask(path))
        assert finished.size < done_mask(path).size, "the sweep finished before a worker could be killed"
        # results a client still held lived on the workers: killing them once made the scheduler
        # recompute every chunk they had finished
        for pid in list(client.run(os.getpid).values())[:victims]:
            os.kill(pid, signal.SIGKILL)
        runner.join(timeout=300)
        assert runner.outcome == ["finished"], runner.outcome
    assert done_mask(path).all()
    assert (write_counts(path)[finished] == 1).all(), write_counts(path)
    xr.testing.assert_identical(comparable(path), comparable(slow_reference))


def test_rerun_after_a_killed_client_resumes_without_recomputing(tiny, tmp_path, slow_reference):
    with open_client(ExecutorConfig(n_workers=2, dashboard_address=None)) as client:
        args = [*TINY, *SLOW, f"results_root={tmp_path / 'killed'}", "executor=distributed",
                f"executor.address={client.scheduler.address}"]
        path = store_path(tiny(*SLOW, f"results_root={tmp_path / 'killed'}"))
        run_cli_killed_when(lambda: path.exists() and done_mask(path).sum() >= 2, *args)
        finished = np.flatnonzero(done_mask(path))
        assert finished.size < done_mask(path).size, "the sweep finished before the client could be killed"
        # at once, while tasks of the dead client may still run on the workers
        rerun = run_cli(*args)
        assert rerun.returncode == 0, rerun.stderr
    assert done_mask(path).all()
    assert (write_counts(path)[finished] == 1).all()  # no finished chunk was computed again
    xr.testing.assert_identical(comparable(path), comparable(slow_reference))
