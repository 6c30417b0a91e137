"""Orchestration: config -> grid -> Dask tasks -> zarr store -> figures."""
