"""Nothing lost, nothing mixed: shared schedulers, code changes, interrupted figures,
a full disk, a lost cluster and Ctrl-C, each on real processes."""

import os
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from pipeline import run as run_module
from pipeline.config import store_path
from pipeline.plan import make_plan
from pipeline.run import RunFailed, run_study
from pipeline.store import code_records, create_or_open, done_mask, write_counts
from pipeline.tasks import ChunkOutcome, run_chunk
from tests.conftest import ROOT, SLOW, TINY, end_process_group, make_config, run_cli, wait_until
from tests.test_pipeline import comparable


def cli(*args, tree=ROOT):
    """``python -m pipeline`` from the project tree ``tree``, its workers included, not waited for."""
    return subprocess.Popen([sys.executable, "-m", "pipeline", *args], env={**os.environ, "PYTHONPATH": str(tree)},
                            cwd=tree, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finished_cli(*args, tree=ROOT):
    proc = cli(*args, tree=tree)
    proc.stderr_text = proc.communicate(timeout=600)[1]
    return proc


def test_two_studies_on_one_shared_scheduler_both_complete(tmp_path, dask_processes):
    address = dask_processes.start_workers(2).address
    common = [*TINY, *SLOW, f"results_root={tmp_path}", "executor=distributed", f"executor.address={address}"]
    # the same config under two names: before the store was part of the task key, Dask merged
    # the second study's tasks into the first's and the second store stayed empty
    runs = [cli(*common, f"study.name={name}") for name in ("C", "D")]
    for proc in runs:
        proc.wait(timeout=600)
    for name, proc in zip("CD", runs):
        assert proc.returncode == 0, proc.stderr.read()
        path = tmp_path / name / "store.zarr"
        assert done_mask(path).all() and (write_counts(path) == 1).all(), name


def write_nothing(plan, store, chunk_id, code_index=0, expected_code=None):
    """A task that reports success without writing: what a merged task looked like to its client."""
    return ChunkOutcome()


def test_a_run_whose_chunks_are_not_marked_done_fails_loudly(tiny, monkeypatch):
    monkeypatch.setattr(run_module, "run_chunk", write_nothing)
    with pytest.raises(RunFailed, match=r"6 of the 6 chunk\(s\) this run computed are not marked done"):
        run_study(tiny())


def _copy_of_the_project(destination):
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    for name in files:
        target = destination / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target, follow_symlinks=False)  # pipeline/conf links to conf/
    return destination


def test_resuming_with_changed_physics_code_is_refused_unless_asked(tmp_path):
    root = tmp_path / "results"
    args = [*TINY, f"results_root={root}"]
    cfg = make_config(root, *TINY)
    path = store_path(cfg)
    plan = create_or_open(path, make_plan(cfg))
    for cid in (0, 1):  # an interrupted run of this code
        run_chunk(plan, str(path), cid)
    changed = _copy_of_the_project(tmp_path / "changed")
    stiffness = changed / "gearmodels" / "physics" / "stiffness.py"
    stiffness.write_text(stiffness.read_text() + "\n# an edit of the physics\n")

    refused = finished_cli(*args, tree=changed)
    assert refused.returncode == 2, refused.stderr_text
    line, = refused.stderr_text.strip().splitlines()
    assert "holds 2 chunk(s) computed by code" in line and "gearmodels/physics/stiffness.py" in line, line
    assert "resume_with_changed_code=true" in line
    assert write_counts(path).tolist() == [1, 1, 0, 0, 0, 0]

    mixed = finished_cli(*args, "resume_with_changed_code=true", tree=changed)
    assert mixed.returncode == 0, mixed.stderr_text
    fingerprints, per_chunk = code_records(path)
    assert len(fingerprints) == 2 and fingerprints[0]["fingerprint"] != fingerprints[1]["fingerprint"]
    assert per_chunk.tolist() == [0, 0, 1, 1, 1, 1]  # which code computed which chunk, on record
    assert set(fingerprints[1]["files"]) == set(fingerprints[0]["files"])


def test_an_interrupted_figure_stage_is_redrawn_by_the_next_run(tiny, monkeypatch):
    from pipeline.figures import stage

    cfg = tiny()
    path = store_path(cfg)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(stage, "period_map_figure", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_study(cfg)
    assert done_mask(path).all() and not (path.parent / "figures" / "period_map.png").exists()
    monkeypatch.undo()
    run_study(cfg)
    assert (path.parent / "figures" / "period_map.png").is_file()
    assert (write_counts(path) == 1).all()
    # a figure deleted afterwards is drawn again too
    (path.parent / "figures" / "series.png").unlink()
    run_study(cfg)
    assert (path.parent / "figures" / "series.png").is_file()


@pytest.mark.parametrize("writer", ["savefig", "write_png"])
def test_a_figure_is_whole_or_absent(tiny, monkeypatch, writer):
    """A drawing killed while it writes a figure (matplotlib's writer, or the tiled figures' own)
    leaves the figures written before it whole, and of the one it was writing nothing."""
    from matplotlib.figure import Figure
    from PIL import Image

    from pipeline.figures import tiles

    cfg = tiny("stage=run")
    path = run_study(cfg)
    owner, name = (Figure, "savefig") if writer == "savefig" else (tiles, "write_png")
    original = getattr(owner, name)
    killed = []

    def dies_half_way(*args, **kwargs):
        original(*args, **kwargs)
        target = args[1] if writer == "savefig" else args[0]
        with open(target, "r+b") as f:
            f.truncate(100)
        killed.append(target)
        raise KeyboardInterrupt

    monkeypatch.setattr(owner, name, dies_half_way)
    with pytest.raises(KeyboardInterrupt):
        run_study(tiny("stage=plot"))
    assert killed
    left = list((path.parent / "figures").iterdir())
    assert not [p for p in left if p.name.startswith(".")]  # no partial file
    for figure in left:
        with Image.open(figure) as image:
            image.load()  # decodes to its end: whole


def test_plotting_an_incomplete_store_says_so(tiny, caplog):
    cfg = tiny()
    path = store_path(cfg)
    plan = create_or_open(path, make_plan(cfg))
    run_chunk(plan, str(path), 0)
    with caplog.at_level("WARNING", logger="pipeline"):
        run_study(tiny("stage=plot"))
    assert "has 1 of 6 chunks done" in caplog.text


@pytest.fixture
def small_disk(tmp_path):
    """A real file system of 64 MiB (tmpfs; needs root, as on this project's machines)."""
    mount = tmp_path / "disk"
    mount.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64m", "tmpfs", str(mount)], capture_output=True,
                          text=True)
    if made.returncode:
        pytest.skip(f"cannot mount a small file system here: {made.stderr.strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def test_a_full_disk_stops_the_run_at_once_and_the_rerun_completes(small_disk, slow_reference):
    args = [*TINY, *SLOW, f"results_root={small_disk}", "executor.n_workers=2"]
    path = small_disk / "quickstart" / "store.zarr"
    proc = cli(*args)
    wait_until(lambda: path.exists() and done_mask(path).sum() >= 2)
    filler = small_disk / "filler"
    subprocess.run(["dd", "if=/dev/zero", f"of={filler}", "bs=1M"], capture_output=True)  # until ENOSPC
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 1, stderr
    line, = [s for s in stderr.strip().splitlines() if s.startswith("error")]
    assert "the store cannot be written: No space left on device" in line, stderr
    assert len(stderr.strip().splitlines()) <= 3, stderr
    finished = np.flatnonzero(done_mask(path))
    filler.unlink()
    rerun = run_cli(*args)
    assert rerun.returncode == 0, rerun.stderr
    assert (write_counts(path)[finished] == 1).all()
    xr.testing.assert_identical(comparable(path), comparable(slow_reference))


@pytest.mark.parametrize("lost", ["scheduler", "workers"])
def test_a_lost_cluster_ends_the_run_with_one_line(tmp_path, dask_processes, lost):
    dask_processes.start_workers(2)
    args = [*TINY, *SLOW, f"results_root={tmp_path}", "executor=distributed",
            f"executor.address={dask_processes.address}", "executor.worker_timeout=5"]
    path = tmp_path / "quickstart" / "store.zarr"
    proc = cli(*args)
    wait_until(lambda: path.exists() and done_mask(path).sum() >= 1)
    victims = [dask_processes.scheduler] if lost == "scheduler" else dask_processes.workers
    for victim in victims:
        end_process_group(victim, signal.SIGKILL)
    _, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 1, stderr
    errors = [s for s in stderr.strip().splitlines() if s.startswith("error")]
    expected = "lost the Dask scheduler" if lost == "scheduler" else "no Dask worker left"
    assert len(errors) == 1 and expected in errors[0] and "run the same command again" in errors[0], stderr
    assert "Traceback" not in stderr, stderr
    assert done_mask(path).any() and not done_mask(path).all()


def test_ctrl_c_ends_the_run_with_one_line_and_the_rerun_resumes(tiny, tmp_path):
    args = [*TINY, *SLOW, f"results_root={tmp_path}", "executor.n_workers=2"]
    path = tmp_path / "quickstart" / "store.zarr"
    proc = cli(*args)
    wait_until(lambda: path.exists() and done_mask(path).sum() >= 1)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr, stderr
    assert stderr.strip().splitlines()[-1].startswith("interrupted: chunks finished so far are kept"), stderr
    finished = np.flatnonzero(done_mask(path))
    rerun = run_cli(*args)
    assert rerun.returncode == 0, rerun.stderr
    assert done_mask(path).all() and (write_counts(path)[finished] == 1).all()
