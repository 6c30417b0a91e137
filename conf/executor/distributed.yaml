# Attach to a running Dask scheduler: executor=distributed executor.address=tcp://HOST:PORT.
# Its workers must have this project installed (pip install -e .) and see results_root.
kind: distributed
address: ???
# seconds to wait for the scheduler's first worker before refusing the run
worker_timeout: 60
n_workers: null
threads_per_worker: 1
memory_limit: auto
dashboard_address: null
