"""The Python API: run a study by name from a notebook, open its store, list what is shipped.

::

    from pipeline import api

    api.studies()                                   # the shipped studies
    api.stores("quickstart", "~/gear-results")     # its stores, multirun jobs included
    ds = api.run("quickstart", {"model.params.b": 0.5, "study.axes.frequency.linspace": [0.5, 2, 200]},
                 results_root="~/gear-results")     # runs (or resumes) it, returns the dataset
    ds = api.open_study("quickstart", results_root="~/gear-results")
    api.report("quickstart", results_root="~/gear-results")   # its report.html, from the store alone
    api.explore("quickstart", results_root="~/gear-results")  # its explorer, in a notebook cell

Composition and validation are the command line's: the same configs, overrides and checks, the
same one-line messages, raised as :class:`ConfigError` (``exc.key`` names the config key). A run
computes on the ``client`` given (a ``distributed.Client`` the caller already has, left open), or
starts the cluster its executor describes, as ``python -m pipeline`` does.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import xarray as xr

from pipeline.config import ConfigError, store_path
from pipeline.refine import refined_union

__all__ = ["run", "load", "open_study", "explore", "report", "store_of", "stores", "studies", "ConfigError"]


def studies() -> list[str]:
    """The names of the shipped studies (``conf/study/*.yaml``)."""
    from pipeline.cli import shipped_studies

    return shipped_studies()


def stores(study: str, results_root: str | Path = "results") -> dict[str, Path]:
    """The stores of ``study`` under ``results_root`` by study name: its own and those of every
    multirun job made from it (``<study>--<swept values>``)."""
    from pipeline.multirun import multirun_stores

    return {path.parent.name: path for path in multirun_stores(Path(results_root).expanduser(), study)}


def _format(value: Any) -> str:
    """A Python value in Hydra's override grammar."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return "'" + value.replace("\\", "\\\\").replace("'", "\\'") + "'"
    if isinstance(value, Mapping):
        return "{" + ",".join(f"{k}:{_format(v)}" for k, v in value.items()) + "}"
    if isinstance(value, Sequence):
        return "[" + ",".join(_format(v) for v in value) + "]"
    raise ConfigError(f"override value {value!r} is not allowed: numbers, strings, booleans, None, lists, mappings")


def _overrides(overrides: Mapping[str, Any] | Sequence[str]) -> list[str]:
    if isinstance(overrides, Mapping):
        return [f"{key}={_format(value)}" for key, value in overrides.items()]
    if isinstance(overrides, str):
        raise ConfigError(f"overrides = {overrides!r} is not allowed: a mapping of keys to values, or a list of "
                          "'key=value' strings")
    return list(overrides)


def load(study: str = "quickstart", overrides: Mapping[str, Any] | Sequence[str] = (), *,
         results_root: str | Path | None = None, executor: str | None = None, stage: str = "all"):
    """The validated config (``pipeline.config.Config``) that a run of ``study`` with ``overrides`` uses."""
    from pipeline.cli import load_config

    chosen = [f"study={study}", f"stage={stage}", "progress=false"]
    if executor is not None:
        chosen.append(f"executor={executor}")
    if results_root is not None:
        chosen.append(f"results_root={_format(str(Path(results_root).expanduser()))}")
    return load_config([*chosen, *_overrides(overrides)])


def run(study: str = "quickstart", overrides: Mapping[str, Any] | Sequence[str] = (), *,
        results_root: str | Path | None = None, executor: str | None = None, client=None,
        stage: str = "all") -> xr.Dataset:
    """Run (or resume) ``study`` with ``overrides`` and return its dataset, opened lazily from the store.

    ``overrides``: ``{"model.params.b": 0.5, "solver.kept_periods": 200}`` or the command line's
    ``["model.params.b=0.5", ...]``. ``executor``: a config of ``conf/executor`` (``local``,
    ``distributed`` with ``executor.address`` in the overrides, ``slurm``, ``pbs``); ``client``: a
    ``distributed.Client`` to compute on instead. ``stage``: as on the command line (``run`` skips
    the figures). Bad input raises :class:`ConfigError` before any work; a run that cannot finish
    raises ``pipeline.run.RunFailed``, keeping what it finished.
    """
    from pipeline.run import run_study

    cfg = load(study, overrides, results_root=results_root, executor=executor, stage=stage)
    return refined_union(run_study(cfg, client=client))


def store_of(study: str, results_root: str | Path = "results") -> Path:
    """Where the store of ``study`` under ``results_root`` lives (it need not exist)."""
    from pipeline.config import Config

    cfg = Config()
    cfg.study.name, cfg.results_root = study, str(Path(results_root).expanduser())
    return store_path(cfg)


def _existing_store(study: str, results_root: str | Path) -> Path:
    path = store_of(study, results_root)
    if not path.exists():
        raise ConfigError(f"study.name = {study!r} has no store under results_root {str(path.parents[1])!r}: "
                          f"allowed a study run there ({', '.join(_stored(path.parents[1])) or 'none yet'})")
    return path


def open_study(study: str, results_root: str | Path = "results") -> xr.Dataset:
    """The dataset of a study's store, opened lazily (``pipeline.store.open_store``: plain
    xarray, with CF's typed ``flag_values``), with its refined points where ``study.refine`` added
    any (``pipeline.refine.refined_union``: the refined axis the union of every computed value)."""
    return refined_union(_existing_store(study, results_root))


def report(study: str, results_root: str | Path = "results") -> Path:
    """The study's ``report.html`` (``pipeline.report``), rebuilt from its store alone: the figures
    drawn first where they are not current. Returns its path."""
    from pipeline.report import rebuild_report

    return rebuild_report(_existing_store(study, results_root))


def explore(study: str, results_root: str | Path = "results"):
    """The study's explorer (``pipeline.explore``, needs the ``explore`` extra) as a Panel layout:
    the last expression of a notebook cell shows it (after ``panel.extension()``), ``.servable()``
    serves it."""
    from pipeline.explore import Explorer

    return Explorer(_existing_store(study, results_root)).layout()


def _stored(root: Path) -> list[str]:
    return sorted(p.parent.name for p in root.glob("*/store.zarr")) if root.is_dir() else []
