"""One writer per store: a lock beside it that names its holder, with race-free stale-lock recovery.

The lock is a folder ``<store>.lock`` holding one file, named by its holder's random token, whose
JSON names the holder (host, pid, process start time, token, command, since). POSIX cannot replace
a file only if it is still the one looked at, so a takeover of a plain lock file is always
check-then-act. Two operations that are exclusive by name do the job instead:

- taking: the holder file is written and fsynced in a private temporary folder, which is then
  renamed to ``<store>.lock``. rename() replaces an empty folder but fails on a non-empty one, so
  the lock appears complete or not at all, and of any number of racers exactly one gets it;
- removing (release, or takeover of a stale holder): the holder file is renamed away by its
  token's name. Only one process can move a given name, and a lock taken meanwhile by another run
  has another token, so a removal never hits the wrong lock; the empty folder left is a free lock.

A holder on this host is alive while a process with its pid and its start time exists: stopped or
slow, it stays the holder; a reused pid does not. A holder on another host is presumed dead after
``STALE_AFTER`` seconds without a heartbeat (the holder's thread touching its file every
``HEARTBEAT`` seconds). The heartbeat also finds out when the lock is no longer ours (removed by
hand or taken over after such a silence); from then on ``StoreLock.check()`` raises LockLost.
"""

from __future__ import annotations

import contextlib
import errno
import json
import logging
import os
import secrets
import socket
import sys
import threading
import time
from datetime import datetime, timezone
from pathlib import Path

import psutil

from pipeline.config import ConfigError

HEARTBEAT = 10.0  # seconds between touches of a held lock
STALE_AFTER = 120.0  # seconds without a touch after which a holder on another host is presumed dead
# psutil derives a start time from the boot time, which the kernel may report a second apart over
# a process' life; erring this way only makes a reused pid within that second look like the holder
START_TIME_TOLERANCE = 1.0
log = logging.getLogger("pipeline")


class StoreLocked(ConfigError):
    """Another live run holds the store."""


class LockUnavailable(ConfigError):
    """The lock could not be created (disk full, read-only file system, ...)."""


class LockLost(RuntimeError):
    """The lock was removed or taken over while this run held it."""


def lock_path(store: Path) -> Path:
    return store.with_name(store.name + ".lock")


def _holder_alive(holder: dict | None, age: float) -> bool:
    """Whether the run a lock file names may still be writing; ``age``: seconds since its heartbeat."""
    if holder is None:  # this code never shows a partial lock: an unreadable one is damage, not a run
        return False
    if holder.get("host") != socket.gethostname():
        return age <= STALE_AFTER
    pid = holder.get("pid")
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        process = psutil.Process(pid)
        if process.status() == psutil.STATUS_ZOMBIE:
            return False
        started = process.create_time()
    except psutil.NoSuchProcess:
        return False
    except psutil.AccessDenied:  # cannot tell: never take over a run that may be alive
        return True
    recorded = holder.get("start")
    return not isinstance(recorded, (int, float)) or abs(started - recorded) <= START_TIME_TOLERANCE


def _read_holder(file: Path) -> tuple[dict | None, float]:
    """The holder a lock file names (None if unreadable) and the seconds since its last heartbeat."""
    with open(file, "rb") as f:
        age = time.time() - os.fstat(f.fileno()).st_mtime
        try:
            holder = json.loads(f.read())
        except ValueError:
            holder = None
    return (holder if isinstance(holder, dict) else None), age


class StoreLock:
    """The lock of one store, taken by ``store_lock``."""

    def __init__(self, store: Path):
        self.store = store
        self.path = lock_path(store)
        self.token = secrets.token_hex(16)
        self.file = self.path / self.token
        self.holder = {"host": socket.gethostname(), "pid": os.getpid(), "start": psutil.Process().create_time(),
                       "token": self.token, "command": " ".join(sys.argv),
                       "since": datetime.now(timezone.utc).isoformat(timespec="seconds")}
        self._lost = threading.Event()
        self._stop = threading.Event()
        self._beat = threading.Thread(target=self._heartbeat, name="store-lock-heartbeat", daemon=True)

    def _aside(self, kind: str) -> Path:
        """A name of our own beside the lock, on the same file system so that rename() is atomic."""
        return self.path.with_name(f"{self.path.name}.{self.token}.{kind}")

    def _unavailable(self, exc: OSError) -> LockUnavailable:
        return LockUnavailable(f"cannot create the store lock {self.path}: {exc.strerror or exc}: results_root "
                               "must be a writable folder with free space")

    def acquire(self) -> None:
        """Take the lock, taking it over from holders that are gone, or raise StoreLocked."""
        staged = self._aside("tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            staged.mkdir()
            fd = os.open(staged / self.token, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            try:
                data = json.dumps(self.holder).encode()
                while data:
                    data = data[os.write(fd, data):]
                os.fsync(fd)
            finally:
                os.close(fd)
            while True:
                try:
                    os.rename(staged, self.path)
                    break
                except OSError as exc:
                    if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR):
                        raise
                self._remove_stale_holders()
        except OSError as exc:
            raise self._unavailable(exc) from None
        finally:  # nothing is left beside the store but the lock, if taken
            with contextlib.suppress(FileNotFoundError):
                (staged / self.token).unlink()
            with contextlib.suppress(FileNotFoundError):
                staged.rmdir()
        self._beat.start()

    def _remove_stale_holders(self) -> None:
        """Remove the holders of the lock as it is now if they are gone; raise StoreLocked if one is not."""
        try:
            names = os.listdir(self.path)
        except NotADirectoryError:  # a lock file of an earlier version of this code
            self._remove_if_stale(self.path, self._replace_file_lock)
            return
        except FileNotFoundError:
            return
        for name in names:
            self._remove_if_stale(self.path / name, self._move_away)

    def _remove_if_stale(self, file: Path, remove) -> None:
        try:
            holder, age = _read_holder(file)
        except (FileNotFoundError, NotADirectoryError, IsADirectoryError):  # released or taken meanwhile
            return
        if _holder_alive(holder, age):
            raise StoreLocked(f"store {self.store} is in use by pid {holder.get('pid')} on {holder.get('host')} since "
                              f"{holder.get('since')} ({holder.get('command')!r}): wait for it to finish, or delete "
                              f"{self.path} if that run is gone")
        if remove(file):
            gone = holder or {}
            log.warning("taking over the stale lock of pid %s on %s (%s)", gone.get("pid"), gone.get("host"), self.path)

    def _move_away(self, file: Path) -> bool:
        """Remove ``file`` by its name, which no other lock has; False if someone else did first."""
        aside = self._aside("stale")
        try:
            os.rename(file, aside)
        except FileNotFoundError:
            return False
        os.unlink(aside)
        return True

    def _replace_file_lock(self, file: Path) -> bool:
        # rename() onto an existing file moves a file but fails on a folder: a lock folder taken by a
        # racer meanwhile stays in place
        aside = self._aside("stale")
        aside.touch()
        try:
            os.rename(file, aside)
        except OSError as exc:
            if exc.errno not in (errno.ENOENT, errno.ENOTDIR, errno.EISDIR):
                raise
            return False
        finally:
            aside.unlink()
        return True

    def _heartbeat(self) -> None:
        while not self._stop.wait(HEARTBEAT):
            try:
                os.utime(self.file)
            except FileNotFoundError:  # the file named by our token is gone: the lock is not ours
                self._lost.set()
                log.error("%s", self._lost_message())
                return
            except OSError as exc:  # e.g. a network file system hiccup: the next beat tries again
                log.warning("could not touch the store lock %s: %s", self.file, exc)

    def _lost_message(self) -> str:
        return (f"the lock {self.path} of store {self.store} was taken over or removed while this run held it: "
                "stopped, as another run may be writing the store; finished chunks are kept")

    def check(self) -> None:
        """Raise LockLost if the lock is no longer ours; the compute loop calls this between chunks."""
        if self._lost.is_set():
            raise LockLost(self._lost_message())

    def release(self) -> None:
        """Stop the heartbeat and remove the lock if it is still ours (never another run's)."""
        self._stop.set()
        self._beat.join()
        if not self._move_away(self.file):
            self._lost.set()
            return
        with contextlib.suppress(OSError):  # not empty: the next run has taken the free lock already
            self.path.rmdir()


@contextlib.contextmanager
def store_lock(store: Path):
    """Hold the store's lock for the duration of the block (yielding the StoreLock), or raise StoreLocked.

    Leaving the block raises LockLost if the lock stopped being ours meanwhile, whatever else happened.
    """
    lock = StoreLock(store)
    lock.acquire()
    try:
        yield lock
    finally:
        lock.release()
        lock.check()
