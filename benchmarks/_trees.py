"""Source trees for the A/B scripts (check_equivalence.py, bench_kernel_ab.py): a directory used as
it is, or a git revision checked out with ``git worktree add --detach`` into a temporary directory
that is removed afterwards (two arguments naming the same commit share one checkout)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from contextlib import ExitStack, contextmanager
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def git(*args: str, cwd: Path = REPO) -> str:
    return subprocess.run(["git", "-C", str(cwd), *args], capture_output=True, text=True, check=True).stdout.strip()


def is_source_tree(path: Path) -> bool:
    return (path / "gearmodels").is_dir() and (path / "pipeline").is_dir()


def describe(tree: Path) -> str:
    """The tree's commit, marked when it has uncommitted changes to tracked files."""
    try:
        dirty = git("status", "--porcelain", "--untracked-files=no", cwd=tree)
        return git("rev-parse", "HEAD", cwd=tree) + (" (dirty)" if dirty else "")
    except subprocess.CalledProcessError:
        return str(tree)


class Sources:
    """The source tree of each argument; checkouts live until ``stack`` closes."""

    def __init__(self, stack: ExitStack):
        self.stack, self.checkouts = stack, {}

    def tree(self, spec: str, what: str = "a source tree") -> tuple[Path, str]:
        """(tree, description) of ``spec``: a directory, or a git revision of this repository."""
        path = Path(spec).expanduser()
        if path.is_dir() and is_source_tree(path):
            return path.resolve(), describe(path)
        try:
            commit = git("rev-parse", "--verify", f"{spec}^{{commit}}")
        except subprocess.CalledProcessError:
            sys.exit(f"error: {spec!r} is neither {what} nor a git revision of {REPO}")
        if commit not in self.checkouts:
            self.checkouts[commit] = self.stack.enter_context(_checkout(commit))
        return self.checkouts[commit], commit


@contextmanager
def _checkout(commit: str):
    where = Path(tempfile.mkdtemp(prefix=f"ab-{commit[:8]}-"))
    git("worktree", "add", "--detach", str(where), commit)
    try:
        yield where
    finally:
        git("worktree", "remove", "--force", str(where))
        shutil.rmtree(where, ignore_errors=True)
