# Attach to a running Dask scheduler: executor=distributed executor.address=tcp://HOST:PORT.
# Its workers must have this project installed (pip install -e .) and see results_root.
kind: distributed
address: ???
n_workers: null
threads_per_worker: 1
memory_limit: auto
dashboard_address: null
# seconds without any worker (or without the scheduler) after which the run fails, finished chunks kept
lost_workers_timeout: 60
