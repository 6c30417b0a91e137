"""Hydra multirun (``-m``): every job writes its own study store, named from the job's overrides.

A job of ``-m study=quickstart model.params.b=0.5,1.0`` runs as study ``quickstart--model.params.b_0.5``
(results/quickstart--model.params.b_0.5/store.zarr): the study's name, then ``--<key>_<value>`` for
each swept key that changes what the store holds (what its config hash covers). Sweeps of where or
how it runs (results_root, executor, chunk_points, stage, ...) leave the name alone, so those jobs
share a store as single runs do. A sweep over a parameter that a study axis already sets is
refused: the axis would override every job's value, so the jobs would repeat one grid.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override

from pipeline.config import ConfigError
from pipeline.grid import INITIAL_PREFIX, Grid

#: the overrides a job's store name carries: those of the settings plan.HASHED_KEYS covers
IDENTIFYING = ("model", "solver", "analysis", "study.axes", "study.series", "study.continued")
SEPARATOR = "--"
#: beyond this many characters of overrides, a name carries their digest instead (paths stay short)
MAX_SUFFIX = 120


def parse(overrides: list[str]) -> list[Override]:
    return OverridesParser.create().parse_overrides(overrides)


def _identifying(key: str) -> bool:
    return any(key == prefix or key.startswith(prefix + ".") for prefix in IDENTIFYING)


def _safe(text: str) -> str:
    # what config.validate_settings allows in a study name
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_") or "_"


def swept_keys(overrides: list[str]) -> list[str]:
    """The keys a multirun's command-line overrides sweep (``key=a,b``, ``key=range(...)``, ...)."""
    return [o.key_or_group for o in parse(overrides) if o.is_sweep_override()]


def job_study_name(base: str, job_overrides: list[str], swept: list[str]) -> str:
    """The study name of one multirun job: ``base`` suffixed with its values of the swept keys
    that change what the store holds."""
    parts = [f"{_safe(o.key_or_group)}_{_safe(o.get_value_element_as_str())}"
             for o in parse(job_overrides) if o.key_or_group in swept and _identifying(o.key_or_group)]
    suffix = SEPARATOR.join(parts)
    if len(suffix) > MAX_SUFFIX:
        suffix = hashlib.sha256(suffix.encode()).hexdigest()[:12]
    return f"{base}{SEPARATOR}{suffix}" if suffix else base


def sweep_jobs(overrides: list[str]) -> list[list[str]]:
    """The override lists of the jobs Hydra's basic sweeper makes of ``overrides``."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    return BasicSweeper.split_arguments(parse(overrides), None)[0]


def _axis_param(key: str) -> str | None:
    """The name an axis uses for the setting an override key sets (None: none can)."""
    if key.startswith("model.params."):
        return key.removeprefix("model.params.")
    if key.startswith("model.initial_state."):
        return INITIAL_PREFIX + key.removeprefix("model.initial_state.")
    if key.startswith("solver."):
        return key
    return None


def refuse_axis_sweeps(swept: list[str], grid: Grid) -> None:
    for key in swept:
        param = _axis_param(key)
        for axis in grid.axes:
            if param is not None and param == axis.param:
                raise ConfigError(f"{key} is swept by study axis {axis.name!r}, which sets it at every point: "
                                  f"allowed a multirun over other settings; list the values in "
                                  f"study.axes.{axis.name}.values instead")
            if param is not None and param in axis.bundled_params:
                raise ConfigError(f"{key} is set by every case of study axis {axis.name!r}: allowed a multirun "
                                  f"over other settings; add cases to study.axes.{axis.name}.cases instead")


def multirun_stores(results_root: Path, study: str) -> list[Path]:
    """The stores under ``results_root`` of study ``study`` and of every multirun job made from it."""
    root = Path(results_root)
    dirs = [root / study, *root.glob(f"{study}{SEPARATOR}*")]
    return sorted(d / "store.zarr" for d in dirs if (d / "store.zarr").exists())
