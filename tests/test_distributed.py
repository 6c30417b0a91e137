"""A study against a real scheduler and workers started with the `dask` command-line tools."""

import xarray as xr

from pipeline.run import run_study
from tests.test_pipeline import comparable


def test_study_on_an_external_scheduler_matches_the_local_cluster(tiny, tmp_path, dask_processes, tiny_reference):
    scheduler = dask_processes.start_workers(2).address
    remote = run_study(tiny(f"results_root={tmp_path / 'remote'}", "executor=distributed",
                            f"executor.address={scheduler}", "chunk_points=7"))
    # same config, other executor and chunking: the same store
    xr.testing.assert_identical(comparable(remote), comparable(tiny_reference))
