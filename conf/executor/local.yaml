# A dask.distributed LocalCluster on this machine: one single-threaded worker process per core.
kind: local
address: null
n_workers: null
threads_per_worker: 1
memory_limit: auto
dashboard_address: ":0"
# seconds without any worker (or without the scheduler) after which the run fails, finished chunks kept
lost_workers_timeout: 60
