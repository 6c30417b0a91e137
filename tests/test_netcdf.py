"""Stores that travel: every store exports to one netCDF-4 file and reads back identical, and
cf_xarray understands it (flags, the status flag's standard name, ancillary and auxiliary
coordinates)."""

import json

import cf_xarray  # noqa: F401  (registers the .cf accessor)
import numpy as np
import pytest
import xarray as xr

from pipeline.config import store_path
from pipeline.plan import make_plan
from pipeline.run import run_study
from pipeline.store import CF_CONVENTIONS, create_or_open, done_mask, open_store
from tests.conftest import TINY, make_config
from tests.test_analysis_pipeline import TINY as ANALYSES

#: the tiny quickstart study (named load cases: string coordinates, model outputs) and a tiny
#: study with the Lyapunov and motion analyses (int8 motion flags)
STUDIES = {"named_cases": TINY, "analyses": ANALYSES}


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    made = {}

    def get(name):
        if name not in made:
            made[name] = run_study(make_config(tmp_path_factory.mktemp(name), *STUDIES[name]))
        return made[name]

    return get


def exported(ds: xr.Dataset, path) -> xr.Dataset:
    ds.to_netcdf(path, engine="h5netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as back:
        return back.load()


@pytest.mark.parametrize("study", STUDIES)
def test_store_round_trips_through_netcdf4_with_dtypes_and_strings(store, study, tmp_path):
    path = store(study)
    for name, opener in (("plain", xr.open_zarr), ("open_store", open_store)):
        ds = opener(path).load()
        back = exported(ds, tmp_path / f"{name}.nc")
        xr.testing.assert_identical(back, ds)
        for var in ds.variables:
            if ds[var].dtype.kind in "OUT":  # zarr reads numpy's variable-width strings, netCDF fixed-width
                assert back[var].dtype.kind in "OUT" and back[var].values.tolist() == ds[var].values.tolist()
            else:
                assert back[var].dtype == ds[var].dtype, var
        assert back.attrs["Conventions"] == CF_CONVENTIONS
        assert back.status.dtype == np.int8 and back.period.dtype == np.int16
        assert back.state.values.tolist() == ["x", "v"]
    # open_store types the flags as CF requires; the JSON of zarr's attrs keeps only the numbers
    for var in ("period", "status", "motion"):
        if var in back:
            assert back[var].attrs["flag_values"].dtype == back[var].dtype, var
    if study == "named_cases":
        assert back.load_case.values.tolist() == ["light", "heavy"]
        assert back.output.values.tolist() == ["mesh_force", "dynamic_load_factor", "mesh_contact"]
        assert json.loads(back.attrs["versions"])["xarray"] == xr.__version__
        assert "model.name" in json.loads(back.attrs["config_hash_covers"])


def test_cf_xarray_finds_the_flags_the_status_flag_and_the_coordinates(store, tmp_path):
    ds = exported(open_store(store("analyses")), tmp_path / "analyses.nc")
    # the one quantity with a CF standard name: the integration status, every record's quality flag
    assert ds.cf.standard_names == {"status_flag": ["status"]}
    assert ds.cf["status_flag"].name == "status"
    assert ds.cf.get_associated_variable_names("poincare")["ancillary_variables"] == ["status"]
    assert "status" in ds.cf["poincare"].coords
    assert ds.motion.cf.is_flag_variable and ds.status.cf.is_flag_variable
    assert bool((ds.motion.cf == "chaotic").sel(frequency=1.5, method="nearest"))
    assert bool((ds.motion.cf == "periodic").sel(frequency=1.7))
    assert bool(ds.status.cf.flags["ok"].all())
    assert set(ds.period.cf.flags) == {"not_computed", "diverged", "not_periodic"}

    series = exported(open_store(store("named_cases")), tmp_path / "named_cases.nc")
    # parameter axes are no CF space or time axes, and tau is dimensionless: cf_xarray guesses none
    assert series.cf.axes == {} and series.cf.coordinates == {}
    assert sorted(series.cf.get_associated_variable_names("series")["coordinates"]) == [
        "sample_phase", "series_damping", "series_frequency", "series_load_case", "tau"]
    assert "series_load_case" in series.cf["series"].coords


def test_a_store_written_before_netcdf_safe_attrs_resumes_and_exports(tiny, tmp_path):
    cfg = tiny()
    path = store_path(cfg)
    create_or_open(path, make_plan(cfg))
    # the root attributes as the code before this change wrote them
    meta_file = path / "zarr.json"
    meta = json.loads(meta_file.read_text())
    attrs = meta["attributes"]
    attrs.pop("Conventions")
    attrs["versions"] = json.loads(attrs["versions"])
    attrs["config_hash_covers"] = json.loads(attrs["config_hash_covers"])
    meta_file.write_text(json.dumps(meta))
    with pytest.raises(TypeError, match="versions"):
        xr.open_zarr(path).to_netcdf(tmp_path / "plain.nc", engine="h5netcdf")

    run_study(cfg)  # its identity is the config hash: the run accepts it and fills it
    assert done_mask(path).all()
    ds = open_store(path).load()
    back = exported(ds, tmp_path / "old.nc")
    xr.testing.assert_identical(back, ds)
    assert json.loads(back.attrs["versions"]) == attrs["versions"]
