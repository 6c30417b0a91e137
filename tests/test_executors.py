"""Batch-queue executors are built from config (their jobs cannot be submitted here)."""

import pytest

from pipeline.config import ExecutorConfig
from pipeline.executor import jobqueue_cluster
from tests.conftest import make_config

pytest.importorskip("dask_jobqueue")


@pytest.mark.parametrize("kind, directive", [("slurm", "#SBATCH"), ("pbs", "#PBS")])
def test_batch_cluster_job_script_follows_the_config(tmp_path, kind, directive):
    cfg = make_config(tmp_path, f"executor={kind}", "executor.cores=4", "executor.processes=2", "executor.memory=8GB",
                      "executor.queue=short", "executor.account=gears", "executor.walltime=00:30:00",
                      "executor.scheduler_host=127.0.0.1", "executor.dashboard_address=null")
    assert cfg.executor.kind == kind
    cluster = jobqueue_cluster(cfg.executor)
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    assert directive in script and "short" in script and "gears" in script and "00:30:00" in script
    assert "--nworkers 2" in script and "--nthreads 2" in script and "tcp://127.0.0.1:" in script


def test_batch_cluster_settings_are_checked():
    from pipeline.config import Config, ConfigError, validate_settings

    with pytest.raises(ConfigError, match="executor.processes = 8 is out of range: allowed in \\[1, 4\\]"):
        validate_settings(Config(executor=ExecutorConfig(kind="slurm", cores=4, processes=8)))


def test_a_local_cluster_without_a_dashboard_leaves_port_8787_alone(recwarn):
    """With the dashboard off, the scheduler's HTTP routes take a free port: a second cluster on the
    machine (another study, a notebook's) holding 8787 gives no warning."""
    import socket
    import warnings

    from pipeline.executor import open_client

    holder = socket.socket()
    try:
        holder.bind(("", 8787))
        holder.listen()
    except OSError:  # already held (another cluster): the case this is about
        pass
    try:
        warnings.simplefilter("always")
        with open_client(ExecutorConfig(n_workers=1, dashboard_address=None)) as client:
            assert client.scheduler_info()["workers"]
        assert not [w for w in recwarn if "8787" in str(w.message)]
    finally:
        holder.close()


def test_a_local_cluster_runs_dasks_background_work_less_often_unless_configured(monkeypatch):
    """The local cluster's workers run without the statistical profiler and with slower monitors
    (pipeline.executor.LOCAL_CLUSTER_DEFAULTS), as defaults: a setting of the user's own Dask
    configuration is kept."""
    import dask

    from pipeline.executor import open_client

    def settings():
        return (dask.config.get("distributed.worker.profile.enabled"),
                dask.config.get("distributed.worker.memory.monitor-interval"),
                dask.config.get("distributed.admin.system-monitor.interval"))

    with dask.config.set({"distributed.admin.system-monitor.interval": "3s"}):  # the user's own
        with open_client(ExecutorConfig(n_workers=1, dashboard_address=None)) as client:
            assert list(client.run(settings).values()) == [(False, "1s", "3s")]
