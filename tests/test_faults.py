"""Faults injected into real sweeps: a worker and the client killed with SIGKILL mid-run."""

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import xarray as xr

from pipeline.config import ExecutorConfig, store_path
from pipeline.executor import open_client
from pipeline.run import run_study
from pipeline.store import done_mask, write_counts
from tests.conftest import ROOT, TINY, run_cli
from tests.test_pipeline import comparable

# 2 x 3 x 40 points in 12 chunks of about a third of a second each on this machine
SLOW = ["study.axes.frequency.linspace=[0.6,1.8,40]", "chunk_points=20", "solver.transient_periods=20000",
        "study.series=[]"]


def wait_until(condition, timeout=120.0):
    deadline = time.time() + timeout
    while not condition():
        assert time.time() < deadline, "timed out"
        time.sleep(0.05)


def test_sweep_survives_a_killed_worker(tiny, tmp_path):
    reference = run_study(tiny(*SLOW))
    with open_client(ExecutorConfig(n_workers=2, dashboard_address=None)) as client:
        cfg = tiny(*SLOW, f"results_root={tmp_path / 'killed'}", "executor=distributed",
                   f"executor.address={client.scheduler.address}")
        path = store_path(cfg)
        outcome = []

        def sweep():
            try:
                run_study(cfg)
                outcome.append("finished")
            except Exception as exc:  # reported by the assertion below
                outcome.append(exc)

        runner = threading.Thread(target=sweep, daemon=True)
        runner.start()
        wait_until(lambda: path.exists() and done_mask(path).any())
        victim = next(iter(client.run(os.getpid).values()))
        assert not done_mask(path).all(), "the sweep finished before a worker could be killed"
        os.kill(victim, signal.SIGKILL)
        runner.join(timeout=300)
        assert outcome == ["finished"]
    assert done_mask(path).all()
    xr.testing.assert_identical(comparable(path), comparable(reference))


def test_rerun_after_a_killed_client_resumes_without_recomputing(tiny, tmp_path):
    reference = run_study(tiny(*SLOW))
    with open_client(ExecutorConfig(n_workers=2, dashboard_address=None)) as client:
        args = [*TINY, *SLOW, f"results_root={tmp_path / 'killed'}", "executor=distributed",
                f"executor.address={client.scheduler.address}"]
        path = store_path(tiny(*SLOW, f"results_root={tmp_path / 'killed'}"))
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        first = subprocess.Popen([sys.executable, "-m", "pipeline", *args], env=env, cwd=ROOT,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wait_until(lambda: path.exists() and done_mask(path).sum() >= 2)
        first.send_signal(signal.SIGKILL)
        first.wait()
        finished = np.flatnonzero(done_mask(path))
        assert finished.size < done_mask(path).size, "the sweep finished before the client could be killed"
        # at once, while tasks of the dead client may still run on the workers
        rerun = run_cli(*args)
        assert rerun.returncode == 0, rerun.stderr
    assert done_mask(path).all()
    assert (write_counts(path)[finished] == 1).all()  # no finished chunk was computed again
    xr.testing.assert_identical(comparable(path), comparable(reference))
