"""A study's files beside its store: each whole or absent, and a manifest of complete drawings.

Every figure and table is written beside its place and renamed into it; the figures' manifest is
written last, so its presence says the drawing finished, and for which state of the store.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

import numpy as np

#: beside the figures directory, written last by a complete drawing: which outputs it made,
#: from which store state
MANIFEST = "figures.json"


@contextlib.contextmanager
def replacing(path: Path):
    """Yield a temporary path beside ``path``; when the block succeeds it replaces ``path`` in one
    rename, so an interrupted writer leaves the old file (or none), never a truncated one."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        yield temporary
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_text(path: Path, text: str) -> Path:
    with replacing(path) as temporary:
        temporary.write_text(text)
    return path


def record_figures(out: Path, config_hash: str, done: np.ndarray, made: list[Path]) -> None:
    write_text(out.with_name(MANIFEST), json.dumps({"config_hash": config_hash, "chunks_done": int(done.sum()),
                                           "chunks": int(done.size), "outputs": [p.name for p in made]}, indent=1))


def figures_current(figures: Path, config_hash: str) -> bool:
    """Whether the figures in ``figures`` were drawn completely, from a store of this config with
    every chunk done, and are all still there."""
    try:
        drawn = json.loads(figures.with_name(MANIFEST).read_text())
    except (OSError, ValueError):
        return False
    return (drawn.get("config_hash") == config_hash and drawn.get("chunks_done") == drawn.get("chunks")
            and all((figures / name).is_file() for name in drawn.get("outputs", ())))


def forget_figures(figures: Path) -> None:
    """Make the next run redraw the figures in ``figures``."""
    figures.with_name(MANIFEST).unlink(missing_ok=True)
