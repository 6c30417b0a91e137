"""Where a store came from: project version, git commit, library versions, creation time."""

from __future__ import annotations

import subprocess
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

LIBRARIES = ("numpy", "numba", "dask", "distributed", "xarray", "zarr", "hydra-core", "scipy", "matplotlib")


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


def git_commit() -> str:
    """The checkout's commit (with '-dirty' for uncommitted changes), or 'unknown'."""
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                                text=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")


def provenance() -> dict:
    from gearmodels import __version__

    return {
        "project_version": __version__,
        "git_commit": git_commit(),
        "versions": {lib: _version(lib) for lib in LIBRARIES},
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
