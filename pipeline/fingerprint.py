"""Which code computed a chunk: a fingerprint of the sources that decide the stored numbers.

The config hash says *what* was asked for; the fingerprint says *which code* answered. It covers
every module of ``gearmodels`` (physics, kernels, analyses) and the pipeline modules that turn a
plan into a chunk's values (plan, grid, tasks), by content, so an uncommitted edit counts as much
as a new commit. Figures, the CLI, the lock and the executor are left out: changing them changes
no stored value.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

_PACKAGE_ROOT = Path(__file__).resolve().parent.parent
_PIPELINE_NUMERICS = ("pipeline/plan.py", "pipeline/grid.py", "pipeline/tasks.py")


def _sources() -> list[Path]:
    return sorted((_PACKAGE_ROOT / "gearmodels").rglob("*.py")) + [_PACKAGE_ROOT / p for p in _PIPELINE_NUMERICS]


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> dict:
    """``{"fingerprint", "version", "commit", "files": {path: sha256[:16]}}`` of this process's code.

    Cached per process: a worker computes it once, and a source edited under a running worker
    does not change what that worker already imported.
    """
    from gearmodels import __version__
    from pipeline.provenance import git_commit

    files = {str(p.relative_to(_PACKAGE_ROOT)): hashlib.sha256(p.read_bytes()).hexdigest()[:16] for p in _sources()}
    digest = hashlib.sha256("\n".join(f"{k} {v}" for k, v in sorted(files.items())).encode()).hexdigest()[:16]
    return {"fingerprint": digest, "version": __version__, "commit": git_commit(), "files": files}


def describe_change(old: dict, new: dict) -> str:
    """The source files that differ between two fingerprints, for an error message."""
    old_files, new_files = old.get("files", {}), new.get("files", {})
    changed = sorted(name for name in old_files.keys() | new_files.keys() if old_files.get(name) != new_files.get(name))
    shown = ", ".join(changed[:6]) + (f" and {len(changed) - 6} more" if len(changed) > 6 else "")
    return shown or "no source file (the fingerprint scheme itself)"
