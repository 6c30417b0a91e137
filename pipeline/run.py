"""Run a study: plan, store, distributed integration of the pending chunks, post-processing."""

from __future__ import annotations

import contextlib
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import psutil

from gearmodels.models import available_models, get_model
from pipeline.config import (Config, ConfigError, ExecutorConfig, check_store_writable, check_writable, store_path,
                             validate_settings)
from pipeline.continuation import check_continuation, continuation_due
from pipeline.control import control_law_of
from pipeline.executor import check_executor, open_client
from pipeline.lock import StoreLock, store_lock
from pipeline.outputs import figures_current, forget_figures
from pipeline.plan import StudyPlan, grid_points, make_plan, store_bytes
from pipeline.refine import check_refine, check_stored_levels, level_path, prepare_level, stored_level_plan, stored_levels
from pipeline.fingerprint import code_fingerprint
from pipeline.repair import repair_store, unmark_missing
from pipeline.report import REPORT, rebuild_report, write_report
from pipeline.store import code_index_for_run, create_or_open, done_mask
from pipeline.tasks import CodeMismatch, run_chunk, task_key
from pipeline.verify import verify_store

log = logging.getLogger("pipeline")


class StoreProblems(RuntimeError):
    """stage=verify (or the check ending stage=repair) found damage or an incomplete store (exit status 1)."""


class RunFailed(RuntimeError):
    """The run could not finish (exit status 1); what it finished is kept in the store."""


@dataclass(frozen=True)
class RunSettings:
    """How a run goes, where the plan says what it computes: the part of the config that
    :func:`run_study` hands to the stages below it, which never see the config itself."""

    stage: str
    executor: ExecutorConfig
    progress: bool
    resume_with_changed_code: bool

    @classmethod
    def of(cls, cfg: Config) -> "RunSettings":
        return cls(cfg.stage, cfg.executor, cfg.progress, cfg.resume_with_changed_code)


def prepare(cfg: Config, client=None) -> tuple[StudyPlan, Path]:
    """Every check that can refuse the run, with nothing created yet (the executor's only when the
    run starts its own client)."""
    validate_settings(cfg)
    path = store_path(cfg)
    if cfg.stage in ("plot", "report", "explore", "verify", "repair") and not path.exists():
        raise ConfigError(f"stage = {cfg.stage!r} needs a store, and {path} does not exist: run stage=run first")
    if not path.exists() and cfg.stage != "continuation":
        # sized from the axis specs, before a huge grid is ever expanded
        model = get_model(cfg.model.name) if cfg.model.name in available_models() else None
        n_state, n_output, n_records = (len(model.states), len(model.outputs), len(model.records)) if model else (1, 0, 0)
        n_contacts = len(model.contacts) if model and cfg.study.metrics else 0
        n_flash = len(model.contacts) if model and cfg.study.flash_temperature else 0
        points = grid_points(cfg)
        check_writable(path.parent, store_bytes(points, n_state, cfg.solver, len(cfg.study.series), n_output, n_records,
                                                n_contacts, n_flash),
                       f"study.axes: {points:,} points x solver.kept_periods = {cfg.solver.kept_periods}")
    elif path.exists():
        check_store_writable(path, cfg.stage)
    plan = make_plan(cfg)
    check_continuation(plan)
    check_refine(plan)
    if path.exists():
        check_stored_levels(plan, path)
    if cfg.stage in ("plot", "report", "explore", "verify", "continuation"):
        return plan, path
    if plan.control.parameter:
        control_law_of(plan)  # a study without a controllable orbit stops here, in one line
    workers = (cfg.executor.n_workers or psutil.cpu_count()) * cfg.executor.threads_per_worker
    need = plan.estimated_task_bytes() * (workers if cfg.executor.kind == "local" else 1)
    available = psutil.virtual_memory().available
    if need > 0.8 * available:
        raise ConfigError(f"chunk_points = {cfg.chunk_points} with {workers} concurrent task(s) needs about "
                          f"{need / 2**30:.1f} GiB of memory but {available / 2**30:.1f} GiB is available: "
                          "allowed a smaller chunk_points or fewer executor.n_workers")
    if client is None:
        check_executor(cfg.executor, plan.estimated_task_bytes())
    return plan, path


def run_study(cfg: Config, client=None) -> Path:
    """Run (or resume) the study ``cfg`` describes and draw its figures; return the store path.

    ``client``: a ``distributed.Client`` to compute on instead of the one ``cfg.executor``
    describes; it is left open.
    """
    plan, path = prepare(cfg, client)
    run = RunSettings.of(cfg)
    if run.stage == "verify":
        check_store(path, plan)
        return path
    if run.stage == "report":
        log.info("report %s", rebuild_report(path))
        return path
    if run.stage == "explore":
        from pipeline.explore import serve

        serve(path, cfg.explore.address, cfg.explore.port)
        return path
    if run.stage in ("all", "run", "repair"):
        existed = path.exists()
        with store_lock(path) as lock, contextlib.ExitStack() as cluster:
            plan = create_or_open(path, plan)
            lock.check()
            opened = []

            def shared_client():
                # started at the first chunk to compute, then shared by the base grid and every level
                if not opened:
                    opened.append(cluster.enter_context(open_client(run.executor, client)))
                return opened[0]

            pending = compute_pending(plan, path, lock, run, shared_client, path.parent / "figures")
            # stage=repair also mends the levels of a store whose study has refinement off now
            if plan.refine.axis is not None or (run.stage == "repair" and stored_levels(path)):
                pending += refine(plan, path, lock, run, shared_client)
        if run.stage == "repair":
            check_store(path, plan)
            return path
        if not pending:
            log.info("study %s is complete: nothing to compute", plan.study)
            if (existed and run.stage == "all" and figures_current(path.parent / "figures", plan.config_hash)
                    and (path.parent / REPORT).is_file() and not continuation_due(plan, path)):
                return path
    if run.stage in ("all", "plot"):
        from pipeline.figures import make_figures

        done = done_mask(path)
        if not done.all():
            log.warning("store %s has %d of %d chunks done: the figures show the computed points only (stage=run "
                        "finishes the study)", path, done.sum(), done.size)
        began = time.perf_counter()
        made = make_figures(path, plan, cfg.study.plots)
        for figure in made:
            log.info("figure %s", figure)
        log.info("figures: %d files in %.1f s", len(made), time.perf_counter() - began)
    if run.stage == "continuation" or (run.stage == "all" and continuation_due(plan, path)):
        from pipeline.continuation import run_continuation

        for written in run_continuation(plan, path):
            log.info("continuation %s", written)
    if run.stage in ("all", "plot", "continuation") and path.exists():  # after the continuation: it shows its outputs
        log.info("report %s", write_report(path))
    return path


def compute_pending(plan: StudyPlan, path: Path, lock: StoreLock, run: RunSettings, cluster, figures: Path) -> int:
    """Compute the chunks of the store at ``path`` (the study's, or a refinement level's) that are not
    done, after repairing it (stage=repair) or unmarking done chunks with missing files; ``cluster()``
    gives the Dask client, ``figures`` is the study's figures directory. Returns how many chunks it
    computed."""
    if run.stage == "repair":
        if repair_store(path, plan).chunks_to_recompute:
            forget_figures(figures)  # they may show what was damaged
    else:
        unmark_missing(path, plan)
    pending = [cid for cid, done in enumerate(done_mask(path)) if not done]
    log.info("study %s: %d points in %d chunks of %s, %d pending, store %s", plan.study, plan.grid.size,
             plan.grid.n_chunks, "x".join(map(str, plan.grid.chunk_shape)), len(pending), path)
    if pending:
        code_index = code_index_for_run(path, code_fingerprint(), run.resume_with_changed_code)
        compute(plan, path, pending, code_index, lock, run, cluster())
    return len(pending)


def refine(plan: StudyPlan, path: Path, lock: StoreLock, run: RunSettings, cluster) -> int:
    """study.refine after the base grid: finish the stored levels, then (not in stage=repair) add
    levels while intervals call for them (pipeline/refine.py). Returns the chunks computed."""
    computed, refined, level = 0, 0, 1

    def threads() -> int:
        return sum(w.get("nthreads", 1) for w in cluster().scheduler_info(n_workers=-1)["workers"].values()) or 1

    while True:
        if run.stage == "repair" and level > len(stored_levels(path)):
            return computed
        level_plan = prepare_level(plan, path, level, refined, threads)
        if level_plan is None:
            log.info("study %s: refinement finished, %d refined point(s) in %d level(s)", plan.study, refined,
                     level - 1)
            return computed
        chunks = compute_pending(level_plan, level_path(path, level), lock, run, cluster, path.parent / "figures")
        if chunks:
            forget_figures(path.parent / "figures")  # they do not show the level yet
        computed += chunks
        refined += level_plan.grid.size
        level += 1


def check_store(path: Path, plan: StudyPlan) -> None:
    """Log what verify finds of the store and its refinement levels; raise StoreProblems on damage
    or an incomplete store."""
    for store, its_plan in [(path, plan)] + [(level, stored_level_plan(plan, level)) for level in stored_levels(path)]:
        report = verify_store(store, its_plan)
        for line in report.lines():
            log.info("verify %s: %s", its_plan.study, line)
        if report.problems:
            raise StoreProblems(f"store {store} is damaged ({report.problems} problem(s), listed above): "
                                "run stage=repair")
        if report.incomplete:
            raise StoreProblems(f"store {store} is incomplete ({report.done} of {report.chunks} chunks done): "
                                "run again to finish")


def compute(plan: StudyPlan, path: Path, pending: list[int], code_index: int, lock: StoreLock, run: RunSettings,
            client=None) -> None:
    """Integrate the pending chunks on the configured Dask cluster, with a progress bar.

    Each future is released as soon as it is read: a finished task's result never has to outlive
    it, so a worker's death does not make the scheduler recompute the chunks that worker finished.
    The run ends by checking that every chunk it was asked for is marked done in the store.
    """
    from concurrent.futures import CancelledError

    from distributed import as_completed
    from tqdm import tqdm

    start = time.perf_counter()
    failed, outcomes = [], []
    expected_code = code_fingerprint()["fingerprint"]
    remaining = iter(pending)
    with open_client(run.executor, client) as client:
        tasks = as_completed()
        watch = ClusterWatch(client, run.executor, lock)

        def submit_more() -> None:
            # a window of tasks in flight, not the whole study: the plan travels with each task
            # (no scattered copy that dies with its workers), so the scheduler holds a window of them
            while tasks.count() < watch.window and (cid := next(remaining, None)) is not None:
                tasks.add(client.submit(run_chunk, plan, str(path), cid, code_index, expected_code,
                                        key=task_key(plan, path, cid), retries=2, pure=False))

        total = plan.grid.n_chunks
        with tqdm(total=total, initial=total - len(pending), unit="chunk", desc=plan.study,
                  disable=not run.progress, smoothing=0.1) as bar:
            lost = RunFailed(f"lost the Dask scheduler ({watch.where}): chunks finished so far are kept, run the "
                             "same command again to resume")
            for future in _completed(tasks, watch, submit_more):
                if future.status == "cancelled":
                    raise lost
                try:
                    outcome = future.result(timeout=1) if future.status != "error" else future.exception(timeout=1)
                except CancelledError:  # the scheduler went between the status read and the result
                    raise lost from None
                except (TimeoutError, OSError):
                    # its worker died before the result was read (the task is rescheduled) or the
                    # scheduler cannot be reached: wait for it again, within the watch's limits
                    watch.check()
                    time.sleep(0.1)
                    tasks.add(future)
                    continue
                future.release()
                if isinstance(outcome, CodeMismatch):
                    raise RunFailed(str(outcome))
                if isinstance(outcome, BaseException):
                    failed.append((future.key, outcome))
                elif outcome.storage_error:
                    raise RunFailed(f"the store cannot be written: {outcome.storage_error}; chunks finished so far "
                                    "are kept, run the same command again once it can")
                else:
                    outcomes.append(outcome)
                bar.update(1)
    elapsed = time.perf_counter() - start
    computed = [o for o in outcomes if not o.already_done]
    log.info("computed %d chunks in %.1f s (%d already done); summed over tasks: integration %.1f s, store writes "
             "%.1f s", len(computed), elapsed, len(outcomes) - len(computed), sum(o.integrating for o in computed),
             sum(o.writing for o in computed))
    if failed:
        key, exc = failed[0]
        raise RunFailed(f"{len(failed)} chunk(s) failed after retries (first: {key}: {exc!r}); finished chunks are "
                        "kept, run the same command again to retry the rest")
    done = done_mask(path)
    missing = [cid for cid in pending if not done[cid]]
    if missing:
        raise RunFailed(f"{len(missing)} of the {len(pending)} chunk(s) this run computed are not marked done in "
                        f"{path} (first: chunk {missing[0]}): the results went elsewhere; run the same command "
                        "again to compute them")


def _completed(tasks, watch: "ClusterWatch", submit_more):
    """The futures of ``tasks`` as they complete, topped up by ``submit_more``, with the lock and
    the cluster checked before every batch."""
    while True:
        watch.check()
        submit_more()
        if tasks.is_empty():
            return
        batch = tasks.next_batch(block=False)
        if batch:
            yield from batch
        else:
            time.sleep(0.1)


class ClusterWatch:
    """Fails the run when the store's lock is no longer ours, or when the cluster
    cannot make progress: no worker for ``executor.worker_timeout`` seconds, or the scheduler
    unreachable as long."""

    POLL = 2.0  # seconds between asking the scheduler for its workers
    MIN_WINDOW = 16  # tasks in flight while the cluster is still starting (a batch queue's jobs)

    def __init__(self, client, executor, lock: StoreLock):
        self.client, self.timeout, self.lock = client, executor.worker_timeout, lock
        self.where = executor.address or "local cluster"
        self.last_checked = self.healthy_since = time.monotonic()
        self.window = self._window(client.scheduler_info(n_workers=-1)["workers"])

    def _window(self, workers: dict) -> int:
        """Two tasks per worker thread: one running, one queued behind it."""
        return max(self.MIN_WINDOW, 2 * sum(w.get("nthreads", 1) for w in workers.values()))

    def check(self) -> None:
        self.lock.check()
        now = time.monotonic()
        if now - self.last_checked < self.POLL:
            return
        self.last_checked = now
        problem = None
        try:
            workers = self.client.scheduler_info(n_workers=-1)["workers"] if self.client.status == "running" else None
            if workers is None:
                problem = f"lost the Dask scheduler ({self.where})"
            elif not workers:
                problem = f"no Dask worker left on {self.where}"
            else:
                self.window = self._window(workers)
        except (OSError, TimeoutError):
            problem = f"lost the Dask scheduler ({self.where})"
        if problem is None:
            self.healthy_since = now
        elif now - self.healthy_since > self.timeout:
            raise RunFailed(f"{problem} for {self.timeout:g} s (executor.worker_timeout): chunks finished so "
                            "far are kept, run the same command again to resume")
