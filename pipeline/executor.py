"""Dask clients for the configured executor: a LocalCluster here, or an existing scheduler."""

from __future__ import annotations

import contextlib
import logging
import math
import os

import dask

from pipeline.config import ConfigError, ExecutorConfig, format_bytes, one_line

log = logging.getLogger("pipeline")
#: a scheduler that has not answered within this is not there (distributed retries a refused connection until then)
CONNECT_TIMEOUT = "5s"
#: RSS of a LocalCluster worker process after its first quickstart task here, before any task memory
WORKER_BASELINE_BYTES = 300 * 2**20


def _quiet_distributed(level: int = logging.WARNING) -> None:
    # distributed sets INFO on its own loggers at import; its chatter drowns the progress bar
    for name in list(logging.root.manager.loggerDict):
        if name.startswith("distributed"):
            logging.getLogger(name).setLevel(level)


def connect_scheduler(cfg: ExecutorConfig):
    """A client of the scheduler at ``executor.address`` that has at least one worker; a one-line
    refusal when no scheduler answers there or no worker joins within ``executor.worker_timeout``."""
    from distributed import Client

    _quiet_distributed()
    try:
        client = Client(cfg.address, timeout=CONNECT_TIMEOUT)
    except Exception as exc:  # nothing listening, not an address, or something else answering
        raise ConfigError(f"executor.address = {cfg.address!r}: no dask scheduler answers there ({one_line(exc)}): "
                          "allowed the address of a running scheduler, e.g. tcp://HOST:8786") from None
    try:
        client.wait_for_workers(1, timeout=cfg.worker_timeout)
    except TimeoutError:
        client.close()
        raise ConfigError(f"executor.address = {cfg.address!r} has no workers (none joined within "
                          f"{cfg.worker_timeout:g} s): allowed a scheduler with workers (dask worker {cfg.address}), "
                          "or a longer executor.worker_timeout") from None
    return client


def check_executor(cfg: ExecutorConfig, task_bytes: int) -> None:
    """Before anything is created: the scheduler at ``executor.address`` answers and has a
    worker; a LocalCluster's ``memory_limit`` leaves a worker room for its tasks."""
    if cfg.kind == "distributed":
        connect_scheduler(cfg).close()
    if cfg.kind != "local" or cfg.memory_limit == "auto":
        return
    from distributed.worker_memory import parse_memory_limit

    try:
        limit = parse_memory_limit(cfg.memory_limit, cfg.threads_per_worker, logger=log)
    except (ValueError, TypeError):
        raise ConfigError(f"executor.memory_limit = {cfg.memory_limit!r} is not allowed: a size like 4GB, a fraction "
                          "<= 1 of the machine's memory, 0 (no limit) or auto") from None
    # a worker pauses its tasks above this fraction of its limit
    pause = dask.config.get("distributed.worker.memory.pause") or 1.0
    need = (WORKER_BASELINE_BYTES + cfg.threads_per_worker * task_bytes) / pause
    if limit is not None and limit < need:
        raise ConfigError(f"executor.memory_limit = {cfg.memory_limit!r} per worker is too low: a worker process "
                          f"takes about {format_bytes(WORKER_BASELINE_BYTES)} and each of its "
                          f"{cfg.threads_per_worker} task(s) {format_bytes(task_bytes)}: allowed at least "
                          f"{math.ceil(need / 2**20)}MiB, or auto")


@contextlib.contextmanager
def open_client(cfg: ExecutorConfig, given=None):
    """Yield ``given`` (a caller's ``distributed.Client``, left open), or a client of the executor
    ``cfg`` describes, closed on exit with any LocalCluster it started."""
    if given is not None:
        log.info("dask: the caller's client, %d worker(s) now", len(given.scheduler_info(n_workers=-1)["workers"]))
        yield given
        return
    with _own_client(cfg) as client:
        yield client


@contextlib.contextmanager
def _own_client(cfg: ExecutorConfig):
    from distributed import Client, LocalCluster

    _quiet_distributed()
    if cfg.kind == "distributed":
        client = connect_scheduler(cfg)
        cluster = None
    elif cfg.kind in ("slurm", "pbs"):
        cluster = jobqueue_cluster(cfg)
        cluster.scale(jobs=cfg.jobs)
        client = Client(cluster)
    else:
        if LOCAL_CLUSTER_DEFAULTS not in dask.config.defaults:
            dask.config.update_defaults(LOCAL_CLUSTER_DEFAULTS)
        # Dask gives its workers MALLOC_TRIM_THRESHOLD_=65536, which also pins glibc's mmap
        # threshold: every large NumPy temporary of a task is then a fresh mmap, and the
        # integration ran 15 % slower than in the client process (see the README's benchmarks)
        environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()
                   if k != "MALLOC_TRIM_THRESHOLD_"}
        with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
            # without a dashboard the scheduler still serves its HTTP routes (health, metrics), by
            # default on 8787: on a free port instead, so that a second cluster on the machine does
            # not warn about it
            cluster = LocalCluster(n_workers=cfg.n_workers or os.cpu_count(), threads_per_worker=cfg.threads_per_worker,
                                   processes=True, memory_limit=cfg.memory_limit,
                                   dashboard_address=cfg.dashboard_address, silence_logs=logging.ERROR,
                                   scheduler_kwargs=None if cfg.dashboard_address else {"dashboard_address": ":0"})
        client = Client(cluster)
    try:
        link = client.dashboard_link if cfg.dashboard_address or cfg.kind == "distributed" else None
        n_workers = len(client.scheduler_info(n_workers=-1)["workers"])
        log.info("dask: %s with %d worker(s) now%s", cfg.kind if cluster is None else type(cluster).__name__, n_workers,
                 f", dashboard {link}" if link else "")
        yield client
    finally:
        if client.status != "running":
            # the scheduler is gone and the run says so in one line: closing the client cancels
            # its reconnection attempts, which distributed logs as tracebacks
            _quiet_distributed(logging.CRITICAL)
        client.close()
        if cluster is not None:
            cluster.close()


#: Dask's background work in a local cluster's processes, made less frequent: the statistical
#: profiler (every 10 ms, for the dashboard's profile page), the event loop's tick (20 ms) and the
#: memory and system monitors (100 and 500 ms) took 16 % of a core on an idle 2-worker cluster,
#: 2 % with these. They are defaults: a user's own Dask configuration still sets them.
LOCAL_CLUSTER_DEFAULTS = {"distributed": {
    "worker": {"profile": {"enabled": False}, "memory": {"monitor-interval": "1s"}},
    "admin": {"tick": {"interval": "500ms"}, "system-monitor": {"interval": "2s"}},
}}


def jobqueue_cluster(cfg: ExecutorConfig):
    """A dask-jobqueue SLURM or PBS cluster from the executor config; no job is submitted yet."""
    try:
        import dask_jobqueue
    except ImportError:
        raise ConfigError(f"executor.kind = {cfg.kind!r} needs dask-jobqueue: pip install -e '.[hpc]'") from None
    kind = {"slurm": dask_jobqueue.SLURMCluster, "pbs": dask_jobqueue.PBSCluster}[cfg.kind]
    options = {"host": cfg.scheduler_host} if cfg.scheduler_host else {}
    if cfg.dashboard_address:
        options["dashboard_address"] = cfg.dashboard_address
    return kind(cores=cfg.cores, memory=cfg.memory, processes=cfg.processes, walltime=cfg.walltime,
                queue=cfg.queue, account=cfg.account, job_extra_directives=list(cfg.job_extra_directives),
                job_script_prologue=list(cfg.job_script_prologue), scheduler_options=options)
