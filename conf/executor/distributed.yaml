# Attach to a running Dask scheduler: executor=distributed executor.address=tcp://HOST:PORT.
# Its workers must have this project installed (pip install -e .) and see results_root.
kind: distributed
address: ???
n_workers: null
threads_per_worker: 1
memory_limit: auto
dashboard_address: null
# seconds to wait for a worker: the first one (else the run is refused before any work), and again
# whenever none is left mid-run (else the run fails, its finished chunks kept)
worker_timeout: 60
