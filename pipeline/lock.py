"""One writer per store: a lock file beside it, with stale-lock recovery.

The lock is created atomically (``O_EXCL``) and names its holder. While held, a background thread
touches it; a lock whose holder process is gone (same host) or whose file has not been touched for
``STALE_AFTER`` seconds (any host, e.g. a killed node) is stale and is taken over.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import socket
import sys
import threading
import time
from datetime import datetime, timezone
from pathlib import Path

import psutil

from pipeline.config import ConfigError

HEARTBEAT = 10.0  # seconds between touches of a held lock
STALE_AFTER = 120.0  # seconds without a touch after which any holder is presumed dead
log = logging.getLogger("pipeline")


class StoreLocked(ConfigError):
    """Another live run holds the store."""


def lock_path(store: Path) -> Path:
    return store.with_name(store.name + ".lock")


def _holder_is_gone(holder: dict, age: float) -> bool:
    if age > STALE_AFTER:
        return True
    if holder.get("host") == socket.gethostname():
        pid = holder.get("pid")
        return not (isinstance(pid, int) and psutil.pid_exists(pid))
    return False


def _try_create(path: Path, holder: dict) -> bool:
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        return False
    with os.fdopen(fd, "w") as f:
        json.dump(holder, f)
    return True


@contextlib.contextmanager
def store_lock(store: Path):
    """Hold the store's lock for the duration of the block, or raise StoreLocked."""
    path = lock_path(store)
    path.parent.mkdir(parents=True, exist_ok=True)
    holder = {"host": socket.gethostname(), "pid": os.getpid(), "command": " ".join(sys.argv),
              "since": datetime.now(timezone.utc).isoformat(timespec="seconds")}
    while not _try_create(path, holder):
        try:
            other = json.loads(path.read_text() or "{}")
            age = time.time() - path.stat().st_mtime
        except (OSError, ValueError):  # removed or half-written meanwhile: look again
            time.sleep(0.05)
            continue
        if not _holder_is_gone(other, age):
            raise StoreLocked(f"store {store} is in use by pid {other.get('pid')} on {other.get('host')} since "
                              f"{other.get('since')} ({other.get('command')!r}): wait for it to finish, or delete "
                              f"{path} if that run is gone")
        log.warning("taking over the stale lock of pid %s on %s (%s)", other.get("pid"), other.get("host"), path)
        path.unlink(missing_ok=True)
    stop = threading.Event()

    def heartbeat():
        while not stop.wait(HEARTBEAT):
            with contextlib.suppress(OSError):
                os.utime(path)

    beat = threading.Thread(target=heartbeat, name="store-lock-heartbeat", daemon=True)
    beat.start()
    try:
        yield path
    finally:
        stop.set()
        beat.join()
        path.unlink(missing_ok=True)
