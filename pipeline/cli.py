"""``gearsweep study=<name> [overrides]`` (or ``python -m pipeline ...``): a Hydra app with one-line
config errors.

Hydra composes the shipped configs, the package ``pipeline.conf`` (the top-level ``conf/`` of the
source tree: groups model, study, solver, executor), and any folder on ``hydra.searchpath``. Before
Hydra's own run, the same composition and every check of the study are done once in a preflight
(for ``-m``, once per job), so a mistyped key, a missing option or an out-of-range value ends in
one line naming the key and what is allowed, with exit status 2 and nothing created.
"""

from __future__ import annotations

import logging
import sys
from importlib import resources
from pathlib import Path

import hydra
from hydra._internal.utils import get_args_parser
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.errors import MissingConfigException
from hydra.types import RunMode
from omegaconf import DictConfig

from gearmodels.models import available_models, get_model
from gearmodels.params import Harmonics
from pipeline.config import Config, ConfigError, apply_schema, one_line
from pipeline.multirun import job_study_name, refuse_axis_sweeps, swept_keys, sweep_jobs

#: the package holding the shipped configs; found through the import system, so an installed copy
#: (editable or a wheel) and a source tree on PYTHONPATH each use their own
CONF_MODULE = "pipeline.conf"
MULTIRUN_FLAGS = {"-m", "--multirun"}
log = logging.getLogger("pipeline")


def register_configs() -> None:
    """``pipeline_schema``: the structured config conf/config.yaml builds on (so every key exists
    with its type and default), and ``model_defaults/<name>``: every model's declared defaults,
    for conf/model/<name>.yaml."""
    store = ConfigStore.instance()
    store.store(name="pipeline_schema", node=Config)
    for name in available_models():
        model = get_model(name)
        params = {p.name: list(p.default) if isinstance(p, Harmonics) else p.default for p in model.params}
        store.store(group="model_defaults", name=name,
                    node={"name": name, "params": params, "initial_state": {s: 0.0 for s in model.state_names}})


def shipped_configs(group: str) -> list[str]:
    """The option names of a config group (model, study, solver, executor) that ship with the package."""
    return sorted(f.name.removesuffix(".yaml") for f in (resources.files(CONF_MODULE) / group).iterdir()
                  if f.name.endswith(".yaml"))


def shipped_studies() -> list[str]:
    return shipped_configs("study")


def _fail(message: str) -> None:
    print(f"error: {message}", file=sys.stderr)
    sys.exit(2)


def compose(overrides: list[str]) -> DictConfig:
    """The config ``python -m pipeline <overrides>`` runs, composed as Hydra's own run does."""
    from hydra import compose as hydra_compose, initialize_config_module

    register_configs()
    with initialize_config_module(config_module=CONF_MODULE, version_base="1.3"):
        return hydra_compose(config_name="config", overrides=overrides)


def compose_checked(overrides: list[str]) -> DictConfig:
    """``compose(overrides)``, its composition mistakes raised as ConfigErrors naming the key."""
    try:
        return compose(overrides)
    except MissingConfigException as exc:
        options = f": allowed {', '.join(sorted(exc.options))}" if exc.options else ""
        raise ConfigError(f"{exc.missing_cfg_file or one_line(exc)} does not exist{options}") from None
    except Exception as exc:  # Hydra's override and composition errors
        raise ConfigError(one_line(exc)) from None


def load_config(overrides: list[str]) -> Config:
    """The validated config of ``overrides``; every composition or schema mistake is a ConfigError
    whose one line names the key."""
    return apply_schema(compose_checked(overrides))


def preflight(overrides: list[str]) -> None:
    """Compose and validate exactly as the run will; exit 2 with one line on any mistake."""
    from pipeline.run import prepare

    try:
        prepare(load_config(overrides))
    except ConfigError as exc:
        _fail(str(exc))


def preflight_multirun(overrides: list[str]) -> None:
    """The preflight of every job of ``-m <overrides>``, each under the study name it will run as,
    and the multirun's own mistakes: a sweep that a study axis should do, two different configs
    for one store."""
    from pipeline.run import prepare

    try:
        try:
            jobs, swept = sweep_jobs(overrides), swept_keys(overrides)
        except Exception as exc:  # Hydra's override grammar errors
            raise ConfigError(one_line(exc)) from None
        configs: dict[Path, tuple[str, list[str]]] = {}
        for job in jobs:
            cfg = compose_checked(job)
            cfg.study.name = job_study_name(cfg.study.name, job, swept)
            plan, path = prepare(apply_schema(cfg))
            refuse_axis_sweeps(swept, plan.grid)
            other = configs.setdefault(path, (plan.config_hash, job))
            if other[0] != plan.config_hash:
                raise ConfigError(f"study.name = {cfg.study.name!r} names one store for jobs {' '.join(other[1])!r} "
                                  f"and {' '.join(job)!r}, which are different configs: allowed a study.name per job")
    except ConfigError as exc:
        _fail(str(exc))


@hydra.main(version_base="1.3", config_path=f"pkg://{CONF_MODULE}", config_name="config")
def hydra_main(cfg: DictConfig) -> None:
    from pipeline.lock import LockLost
    from pipeline.run import RunFailed, StoreProblems, run_study

    hydra_cfg = HydraConfig.get()
    if hydra_cfg.mode == RunMode.MULTIRUN:
        # the sweep itself is in the command line Hydra read, not in the job's config
        swept = swept_keys(get_args_parser().parse_args().overrides)
        cfg.study.name = job_study_name(cfg.study.name, list(hydra_cfg.overrides.task), swept)
    try:
        path = run_study(apply_schema(cfg))
    except ConfigError as exc:
        _fail(str(exc))
    except (StoreProblems, RunFailed, LockLost) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        print("interrupted: chunks finished so far are kept; run the same command again to resume", file=sys.stderr)
        sys.exit(130)
    log.info("store: %s", path)


def main() -> None:
    register_configs()
    args = sys.argv[1:]
    flags = {a for a in args if a.startswith("-")}
    # other flags (--help, --cfg, --config-dir, ...) take values or change the composition: Hydra alone reads them
    if not flags:
        preflight(args)
    elif flags <= MULTIRUN_FLAGS:
        preflight_multirun([a for a in args if a not in flags])
    hydra_main()
