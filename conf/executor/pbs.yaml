# A PBS cluster through dask-jobqueue (pip install -e '.[hpc]'): `executor.jobs` batch jobs,
# each with `cores` cores, `memory` and `processes` worker processes. Submitted with qsub when
# the study starts; the scheduler runs in the `python -m pipeline` process.
kind: pbs
jobs: 2
cores: 8
memory: 16GB
processes: 8
walltime: "02:00:00"
queue: null
account: null
job_extra_directives: []
job_script_prologue: []
scheduler_host: null
dashboard_address: ":0"
