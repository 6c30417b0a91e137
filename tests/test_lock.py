"""The store lock under races and faults, with real processes: many racing for a dead holder's lock,
a stopped holder, a reused pid, a lock removed from under its holder, a failing write."""

import errno
import json
import multiprocessing
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import psutil
import pytest

import pipeline.lock as lock_module
from pipeline.lock import LockLost, LockUnavailable, StoreLocked, lock_path, store_lock

ROOT = Path(__file__).resolve().parent.parent
FORK = multiprocessing.get_context("fork")  # children start with pipeline.lock imported: a fast, tight race


def python(code: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", textwrap.dedent(code), *args], text=True,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})


def _die_holding(store: Path) -> None:
    with store_lock(store):
        os._exit(0)


def leave_dead_lock(store: Path) -> int:
    """The lock of a run that died holding it, as the code under test writes it; its holder's pid."""
    child = FORK.Process(target=_die_holding, args=(store,))
    child.start()
    child.join()
    assert lock_path(store).exists()
    return child.pid


def holder_files(store: Path) -> list[Path]:
    path = lock_path(store)
    return sorted(path.iterdir()) if path.is_dir() else [path]


def remove_lock(store: Path) -> None:
    """What a user does who believes the holder is gone."""
    path = lock_path(store)
    shutil.rmtree(path) if path.is_dir() else path.unlink()


def _race(store: Path, events: Path, waves: int, start, hold: float) -> None:
    fd = os.open(events, os.O_WRONLY | os.O_APPEND)
    for wave in range(waves):
        start.wait()  # a dead holder's lock is in place
        try:
            with store_lock(store):
                os.write(fd, f"{time.monotonic()} enter {os.getpid()} {wave}\n".encode())
                time.sleep(hold)
                os.write(fd, f"{time.monotonic()} exit {os.getpid()} {wave}\n".encode())
        except StoreLocked:
            pass
        start.wait()  # everybody is done with this wave


def test_many_processes_racing_for_a_dead_holders_lock_hold_it_one_at_a_time(tmp_path):
    store, events = tmp_path / "s.zarr", tmp_path / "events"
    events.touch()
    racers, waves = 8, 100  # the old check-then-act takeover let two in on about 1 wave in 10
    start = FORK.Barrier(racers + 1, timeout=60)
    children = [FORK.Process(target=_race, args=(store, events, waves, start, 0.02)) for _ in range(racers)]
    for child in children:
        child.start()
    for _ in range(waves):
        leave_dead_lock(store)
        start.wait()
        start.wait()
    for child in children:
        child.join(60)
    assert [child.exitcode for child in children] == [0] * racers
    holding, takeovers = [], set()
    for line in sorted(events.read_text().splitlines(), key=lambda line: float(line.split()[0])):
        _, what, pid, wave = line.split()
        if what == "enter":
            assert not holding, f"wave {wave}: pid {pid} took the lock while {holding} held it"
            holding.append(pid)
            takeovers.add(wave)
        else:
            holding.remove(pid)
    assert len(takeovers) == waves, "a dead holder's lock was not taken over"
    assert not lock_path(store).exists()


def test_a_stopped_holder_on_this_host_keeps_its_lock_however_old_its_heartbeat(tmp_path, monkeypatch):
    store = tmp_path / "s.zarr"
    holder = python("""
        import sys
        from pathlib import Path
        from pipeline.lock import store_lock
        with store_lock(Path(sys.argv[1])):
            print("held", flush=True)
            sys.stdin.readline()
        print("released", flush=True)
    """, str(store))
    assert holder.stdout.readline() == "held\n", holder.stderr.read()
    holder.send_signal(signal.SIGSTOP)
    try:
        monkeypatch.setattr(lock_module, "STALE_AFTER", 1.0)
        an_hour_ago = time.time() - 3600
        for file in holder_files(store):
            os.utime(file, (an_hour_ago, an_hour_ago))
        with pytest.raises(StoreLocked, match=f"in use by pid {holder.pid} "):
            with store_lock(store):
                pass
    finally:
        holder.send_signal(signal.SIGCONT)
    out, err = holder.communicate("go\n", timeout=60)
    assert (holder.returncode, out) == (0, "released\n"), err
    assert not lock_path(store).exists()


def test_a_recorded_pid_alive_with_another_start_time_is_a_reused_pid_and_stale(tmp_path):
    store = tmp_path / "s.zarr"
    leave_dead_lock(store)
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        started = psutil.Process(alive.pid).create_time()

        def record(start: float) -> None:
            for file in holder_files(store):
                file.write_text(json.dumps({**json.loads(file.read_text()), "pid": alive.pid, "start": start}))

        record(started)  # the recorded process itself, alive: the holder
        with pytest.raises(StoreLocked, match=f"in use by pid {alive.pid} "):
            with store_lock(store):
                pass
        record(started - 3600)  # the pid now names a process that started later: the holder is gone
        with store_lock(store):
            pass
        assert not lock_path(store).exists()
    finally:
        alive.kill()
        alive.wait()


def test_a_holder_whose_lock_is_removed_stops_and_leaves_the_next_runs_lock_alone(tmp_path):
    store = tmp_path / "s.zarr"
    holder = python("""
        import sys, time
        from pathlib import Path
        import pipeline.lock as lock_module
        lock_module.HEARTBEAT = 0.05
        try:
            with lock_module.store_lock(Path(sys.argv[1])) as lock:
                print("held", flush=True)
                while True:  # a compute loop, checking between chunks
                    lock.check()
                    time.sleep(0.01)
        except lock_module.LockLost as exc:
            print(exc, flush=True)
            sys.exit(3)
    """, str(store))
    assert holder.stdout.readline() == "held\n", holder.stderr.read()
    remove_lock(store)
    with store_lock(store):  # the next run takes the free lock while the first still runs
        out, err = holder.communicate(timeout=60)
        assert holder.returncode == 3, err
        assert out.startswith(f"the lock {lock_path(store)} of store {store} was taken over or removed"), out
        assert [json.loads(file.read_text())["pid"] for file in holder_files(store)] == [os.getpid()]
    assert not lock_path(store).exists()


def test_leaving_the_block_does_not_remove_a_lock_that_is_no_longer_ours(tmp_path):
    store = tmp_path / "s.zarr"
    with pytest.raises(LockLost, match="was taken over or removed while this run held it"):
        with store_lock(store):
            remove_lock(store)
            other = leave_dead_lock(store)
    assert [json.loads(file.read_text())["pid"] for file in holder_files(store)] == [other]


def test_disk_full_while_writing_the_lock_leaves_no_lock_and_says_so_in_one_line(tmp_path, monkeypatch):
    store = tmp_path / "s.zarr"

    def disk_full(*args):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "write", disk_full)
    with pytest.raises(LockUnavailable) as refused:
        with store_lock(store):
            pass
    monkeypatch.undo()
    message = str(refused.value)
    assert message.startswith(f"cannot create the store lock {lock_path(store)}: No space left on device")
    assert "\n" not in message
    assert list(tmp_path.iterdir()) == []  # neither a lock nor a temporary file


def test_a_write_failing_in_the_kernel_while_creating_the_lock_leaves_no_lock(tmp_path):
    store = tmp_path / "s.zarr"
    # files may not grow beyond 0 bytes in this process: its write(2) fails (EFBIG) as on a full disk
    refused = python("""
        import resource, signal, sys
        from pathlib import Path
        from pipeline.lock import store_lock
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (0, resource.RLIM_INFINITY))
        with store_lock(Path(sys.argv[1])):
            pass
    """, str(store))
    _, err = refused.communicate(timeout=60)
    assert refused.returncode == 1
    assert err.strip().splitlines()[-1].endswith(f"cannot create the store lock {lock_path(store)}: File too large: "
                                                 "results_root must be a writable folder with free space")
    assert list(tmp_path.iterdir()) == []
