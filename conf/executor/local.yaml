# A dask.distributed LocalCluster on this machine: one single-threaded worker process per core.
kind: local
address: null
n_workers: null
threads_per_worker: 1
memory_limit: auto
dashboard_address: ":0"
# seconds to wait for a worker: the first one (else the run is refused before any work), and again
# whenever none is left mid-run (else the run fails, its finished chunks kept)
worker_timeout: 60
