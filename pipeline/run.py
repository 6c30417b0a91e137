"""Run a study: plan, store, distributed integration of the pending chunks, post-processing."""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

import psutil

from gearmodels.models import available_models, get_model
from pipeline.config import Config, ConfigError, check_store_writable, check_writable, store_path, validate_settings
from pipeline.continuation import check_continuation, continuation_due
from pipeline.executor import check_executor, open_client
from pipeline.lock import store_lock
from pipeline.plan import StudyPlan, grid_points, make_plan, store_bytes
from pipeline.store import create_or_open, done_mask
from pipeline.tasks import run_chunk, task_key
from pipeline.verify import verify_store

log = logging.getLogger("pipeline")


class StoreProblems(RuntimeError):
    """stage=verify found problems (exit status 1)."""


def prepare(cfg: Config) -> tuple[StudyPlan, Path]:
    """Every check that can refuse the run, with nothing created yet."""
    validate_settings(cfg)
    path = store_path(cfg)
    if cfg.stage in ("plot", "verify") and not path.exists():
        raise ConfigError(f"stage = {cfg.stage!r} needs a store, and {path} does not exist: run stage=run first")
    if not path.exists() and cfg.stage != "continuation":
        # sized from the axis specs, before a huge grid is ever expanded
        model = get_model(cfg.model.name) if cfg.model.name in available_models() else None
        n_state, n_output = (len(model.states), len(model.outputs)) if model else (1, 0)
        points = grid_points(cfg)
        check_writable(path.parent, store_bytes(points, n_state, cfg.solver, len(cfg.study.series), n_output),
                       f"study.axes: {points:,} points x solver.kept_periods = {cfg.solver.kept_periods}")
    elif path.exists():
        check_store_writable(path, cfg.stage)
    plan = make_plan(cfg)
    check_continuation(cfg, plan)
    if cfg.stage in ("plot", "verify", "continuation"):
        return plan, path
    workers = (cfg.executor.n_workers or psutil.cpu_count()) * cfg.executor.threads_per_worker
    need = plan.estimated_task_bytes() * (workers if cfg.executor.kind == "local" else 1)
    available = psutil.virtual_memory().available
    if need > 0.8 * available:
        raise ConfigError(f"chunk_points = {cfg.chunk_points} with {workers} concurrent task(s) needs about "
                          f"{need / 2**30:.1f} GiB of memory but {available / 2**30:.1f} GiB is available: "
                          "allowed a smaller chunk_points or fewer executor.n_workers")
    check_executor(cfg.executor, plan.estimated_task_bytes())
    return plan, path


def run_study(cfg: Config) -> Path:
    """Run (or resume) the study ``cfg`` describes and draw its figures; return the store path."""
    plan, path = prepare(cfg)
    if cfg.stage == "verify":
        report = verify_store(path, plan)
        for line in report.lines():
            log.info("verify %s: %s", plan.study, line)
        if report.problems:
            raise StoreProblems(f"store {path} has {report.problems} problem(s), listed above")
        return path
    if cfg.stage in ("all", "run"):
        existed = path.exists()
        with store_lock(path):
            plan = create_or_open(path, plan)
            pending = [cid for cid, done in enumerate(done_mask(path)) if not done]
            log.info("study %s: %d points in %d chunks of %s, %d pending, store %s", plan.study, plan.grid.size,
                     plan.grid.n_chunks, "x".join(map(str, plan.grid.chunk_shape)), len(pending), path)
            if pending:
                compute(cfg, plan, path, pending)
        if not pending:
            log.info("study %s is complete: nothing to compute", plan.study)
            if (existed and cfg.stage == "all" and (path.parent / "figures").exists()
                    and not continuation_due(cfg, plan, path)):
                return path
    if cfg.stage in ("all", "plot"):
        from pipeline.plots import make_figures

        for figure in make_figures(path, plan, cfg.study.plots):
            log.info("figure %s", figure)
    if cfg.stage == "continuation" or continuation_due(cfg, plan, path):
        from pipeline.continuation import run_continuation

        for written in run_continuation(cfg, plan, path):
            log.info("continuation %s", written)
    return path


def compute(cfg: Config, plan: StudyPlan, path: Path, pending: list[int]) -> None:
    """Integrate the pending chunks on the configured Dask cluster, with a progress bar."""
    from distributed import as_completed
    from tqdm import tqdm

    start = time.perf_counter()
    failed = []
    with open_client(cfg.executor) as client:
        plan_future = client.scatter(plan, broadcast=True)
        futures = [client.submit(run_chunk, plan_future, str(path), cid, key=task_key(plan, cid), retries=2,
                                 pure=False) for cid in pending]
        total = plan.grid.n_chunks
        with tqdm(total=total, initial=total - len(pending), unit="chunk", desc=plan.study,
                  disable=not cfg.progress, smoothing=0.1) as bar:
            integrating = writing = 0.0
            for future in as_completed(futures):
                if future.status == "error":
                    failed.append((future.key, future.exception()))
                else:
                    seconds = future.result()
                    integrating += seconds[0]
                    writing += seconds[1]
                bar.update(1)
    elapsed = time.perf_counter() - start
    failed_ids = {int(key.rsplit("-", 1)[1]) for key, _ in failed}
    points = sum(math.prod(plan.grid.chunk(cid).shape) for cid in pending if cid not in failed_ids)
    log.info("computed %d chunks (%d points) in %.1f s; summed over tasks: integration %.1f s, store writes %.1f s",
             len(pending) - len(failed), points, elapsed, integrating, writing)
    if failed:
        key, exc = failed[0]
        raise RuntimeError(f"{len(failed)} chunk(s) failed after retries (first: {key}: {exc!r}); finished "
                           "chunks are kept, run the same command again to retry the rest")
