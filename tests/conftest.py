import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from pipeline.cli import compose
from pipeline.config import apply_schema

ROOT = Path(__file__).resolve().parent.parent

#: a small study on the quickstart grid: 2 x 3 x 10 points in 6 chunks
TINY = ["study.axes.frequency.linspace=[0.6,1.8,10]", "solver.transient_periods=400",
        "solver.kept_periods=16", "solver.max_period=4", "chunk_points=10", "progress=false",
        "executor.n_workers=1", "executor.dashboard_address=null"]

#: with TINY: 2 x 3 x 40 points in 12 chunks of about a third of a second each on this machine
SLOW = ["study.axes.frequency.linspace=[0.6,1.8,40]", "chunk_points=20", "solver.transient_periods=20000",
        "study.series=[]"]


def make_config(tmp_path, *overrides):
    """The validated Config that `python -m pipeline <overrides>` would run, rooted in tmp_path."""
    return apply_schema(compose([f"results_root={tmp_path}", *overrides]))


def run_cli(*args, cwd=None, timeout=300, pythonpath=()):
    """``python -m pipeline <args>`` on this source tree (and the folders ``pythonpath``)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(map(str, (ROOT, *pythonpath)))}
    return subprocess.run([sys.executable, "-m", "pipeline", *args], capture_output=True, text=True,
                          cwd=cwd or ROOT, env=env, timeout=timeout)


def run_cli_killed_when(condition, *args) -> None:
    """``python -m pipeline <args>`` on this source tree, killed with SIGKILL once ``condition()`` holds."""
    proc = subprocess.Popen([sys.executable, "-m", "pipeline", *args], env={**os.environ, "PYTHONPATH": str(ROOT)},
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_until(condition)
    proc.send_signal(signal.SIGKILL)
    proc.wait()


def run_cli_batch(runs, **kwargs):
    """``run_cli(*args, **kwargs)`` for every ``args`` in ``runs``, as many at once as there are cores:
    each is still a fresh process of its own; only their start-ups (imports, Hydra) overlap."""
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        return list(pool.map(lambda args: run_cli(*args, **kwargs), runs))


def cli_per_case(request, tmp_path_factory, test_name: str, command) -> dict:
    """For a module fixture: ``python -m pipeline`` once per ``overrides`` parameter of the test
    ``test_name`` (in the requesting module) that this session runs, no more, each in a fresh folder
    and with the arguments ``command(folder, overrides)``, concurrently (:func:`run_cli_batch`).
    Returns ``{tuple(overrides): (result, folder)}``."""
    cases = [tuple(item.callspec.params["overrides"]) for item in request.session.items
             if getattr(item, "originalname", None) == test_name and item.module is request.module]
    folders = [tmp_path_factory.mktemp(test_name[:30]) for _ in cases]
    results = run_cli_batch([command(folder, overrides) for folder, overrides in zip(folders, cases)])
    return {overrides: (result, folder) for overrides, result, folder in zip(cases, results, folders)}


@pytest.fixture
def tiny(tmp_path):
    return lambda *extra: make_config(tmp_path, *TINY, *extra)


def _reference_store(tmp_path_factory, *overrides):
    from pipeline.run import run_study

    return run_study(make_config(tmp_path_factory.mktemp("reference"), *TINY, *overrides))


@pytest.fixture(scope="session")
def tiny_reference(tmp_path_factory):
    """The store that ``run_study(tiny())`` makes, computed once per session: a reference to
    compare with, never to write to."""
    return _reference_store(tmp_path_factory)


@pytest.fixture(scope="session")
def slow_reference(tmp_path_factory):
    """The store that ``run_study(tiny(*SLOW))`` makes, computed once per session (as ``tiny_reference``)."""
    return _reference_store(tmp_path_factory, *SLOW)


@dataclass
class DaskProcesses:
    """A real ``dask scheduler`` (and ``dask worker`` processes) on 127.0.0.1, each in its own
    process group so that a test can kill one with everything it spawned."""

    address: str
    scheduler: subprocess.Popen
    workers: list = field(default_factory=list)
    scheduler_file: Path | None = None

    def start_workers(self, n: int = 2) -> "DaskProcesses":
        self.workers.append(_dask_process("worker", "--scheduler-file", str(self.scheduler_file), "--nworkers", str(n),
                                          "--nthreads", "1", "--no-dashboard"))
        return self


def _dask_process(*args) -> subprocess.Popen:
    # the `dask` command-line tool of this environment
    return subprocess.Popen([sys.executable, "-m", "dask", *args], env={**os.environ, "PYTHONPATH": str(ROOT)},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


def wait_until(condition, timeout=120.0):
    deadline = time.time() + timeout
    while not condition():
        assert time.time() < deadline, "timed out"
        time.sleep(0.05)


def run_in_thread(function, *args) -> threading.Thread:
    """``function(*args)`` in a daemon thread; ``thread.outcome`` gets "finished" or the exception."""
    outcome = []

    def target():
        try:
            function(*args)
            outcome.append("finished")
        except BaseException as exc:  # reported by the caller's assertion
            outcome.append(exc)

    thread = threading.Thread(target=target, daemon=True)
    thread.outcome = outcome
    thread.start()
    return thread


def end_process_group(proc: subprocess.Popen, sig: int = signal.SIGTERM) -> None:
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.fixture
def dask_processes(tmp_path):
    """A scheduler with no workers yet (``.start_workers(n)`` adds them); all ended afterwards."""
    info = tmp_path / "scheduler.json"
    scheduler = _dask_process("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                              "--scheduler-file", str(info))
    procs = DaskProcesses("", scheduler, scheduler_file=info)
    try:
        wait_until(lambda: info.exists() and "address" in info.read_text(), timeout=60)
        procs.address = json.loads(info.read_text())["address"]
        yield procs
    finally:
        for proc in [*procs.workers, scheduler]:
            end_process_group(proc)
