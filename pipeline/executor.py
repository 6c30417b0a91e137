"""Dask clients for the configured executor: a LocalCluster here, or an existing scheduler."""

from __future__ import annotations

import contextlib
import logging
import os

import dask

from pipeline.config import ConfigError, ExecutorConfig

log = logging.getLogger("pipeline")


@contextlib.contextmanager
def open_client(cfg: ExecutorConfig):
    """Yield a ``distributed.Client``; a LocalCluster it started is closed on exit."""
    from distributed import Client, LocalCluster

    # distributed sets INFO on its own loggers at import; its chatter drowns the progress bar
    for name in list(logging.root.manager.loggerDict):
        if name.startswith("distributed"):
            logging.getLogger(name).setLevel(logging.WARNING)

    if cfg.kind == "distributed":
        client = Client(cfg.address, timeout="30s")
        cluster = None
    elif cfg.kind in ("slurm", "pbs"):
        cluster = jobqueue_cluster(cfg)
        cluster.scale(jobs=cfg.jobs)
        client = Client(cluster)
    else:
        # Dask gives its workers MALLOC_TRIM_THRESHOLD_=65536, which also pins glibc's mmap
        # threshold: every large NumPy temporary of a task is then a fresh mmap, and the
        # integration ran 15 % slower than in the client process (see the README's benchmarks)
        environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()
                   if k != "MALLOC_TRIM_THRESHOLD_"}
        with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
            cluster = LocalCluster(n_workers=cfg.n_workers or os.cpu_count(), threads_per_worker=cfg.threads_per_worker,
                                   processes=True, memory_limit=cfg.memory_limit,
                                   dashboard_address=cfg.dashboard_address, silence_logs=logging.ERROR)
        client = Client(cluster)
    try:
        link = client.dashboard_link if cfg.dashboard_address or cfg.kind == "distributed" else None
        n_workers = len(client.scheduler_info(n_workers=-1)["workers"])
        log.info("dask: %s with %d worker(s) now%s", cfg.kind if cluster is None else type(cluster).__name__, n_workers,
                 f", dashboard {link}" if link else "")
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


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
