"""Contact metrics (study.metrics): reduced from the per-period contact records by hand-checked rules,
stored over the contact dimension with CF attrs, consistent with the stored extremes and the
backlash at every point, checked by verify, exported to netCDF, and refused for a model without contacts."""

import shutil
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr
import zarr

import gearmodels.models as registry
from gearmodels.analysis.metrics import METRIC_VARIABLES, TSI_CODES, contact_metrics
from gearmodels.models import register
from gearmodels.models.base import Contact
from pipeline.config import ConfigError
from pipeline.plan import make_plan
from pipeline.run import run_study
from pipeline.store import open_store
from pipeline.verify import verify_store
from tests.conftest import make_config
from tests.test_netcdf import exported

#: seed002_sdof_backlash on 3 backlashes x 5 frequencies at xi = 0.05: every TSI class occurs
STUDY = ["study=seed002_sdof_backlash", "study.metrics=true", "study.axes.damping.values=[0.05]",
         "study.axes.backlash.linspace=[0.1,1.0,3]", "study.axes.frequency.linspace=[0.4,2.0,5]",
         "study.plots.table_points=[]", "analysis.lyapunov=false", "analysis.classify=false",
         "solver.steps_per_period=64", "solver.transient_periods=50", "solver.kept_periods=8", "solver.max_period=4",
         "chunk_points=5", "stage=run", "progress=false", "executor.n_workers=1", "executor.dashboard_address=null"]
#: the per-period records of one contact, by suffix (Contact.records)
SUFFIXES = ("force_max", "force_min", "drive_fraction", "drive_onsets", "drive_impact_velocity",
            "back_fraction", "back_onsets", "back_impact_velocity")


def two_contacts():
    return SimpleNamespace(contacts=(
        Contact("mesh", "gear mesh", "x", "backlash", "mesh_force", static_force=lambda lanes: lanes["f_m"]),
        Contact("bearing", "bearing", "y", "b1", "bearing_force", static_force=lambda lanes: lanes["f_b"])))


def test_contact_metrics_of_hand_made_records():
    # 3 lanes x 2 kept periods. mesh: lane 0 always in drive contact, lane 1 separates with drive-side
    # impacts, lane 2 touches the back flank in its second period. bearing: lane 0 separates, lane 1
    # diverged (NaN records), lane 2 never touches and has no static force
    mesh = {"force_max": [[0.3, 0.25], [0.5, 0.6], [0.4, 0.5]], "force_min": [[0.05, 0.02], [0.0, 0.0], [-0.8, -0.2]],
            "drive_fraction": [[1.0, 1.0], [0.7, 0.5], [0.6, 0.6]], "back_fraction": [[0.0, 0.0], [0.0, 0.0], [0.0, 0.1]],
            "drive_onsets": [[0, 0], [1, 2], [1, 1]], "back_onsets": [[0, 0], [0, 0], [0, 1]],
            "drive_impact_velocity": [[0, 0], [0.2, 0.4], [0.3, 0.1]], "back_impact_velocity": [[0, 0], [0, 0], [0, 0.7]]}
    nan = [np.nan, np.nan]
    bearing = {"force_max": [[1.0, 0.5], nan, [0, 0]], "force_min": [[-0.2, -0.3], nan, [0, 0]],
               "drive_fraction": [[0.9, 0.9], nan, [0, 0]], "back_fraction": [[0, 0], nan, [0, 0]],
               "drive_onsets": [[1, 1], nan, [0, 0]], "back_onsets": [[0, 0], nan, [0, 0]],
               "drive_impact_velocity": [[0.05, 0.02], nan, [0, 0]], "back_impact_velocity": [[0, 0], nan, [0, 0]]}
    records = {f"{name}_{suffix}": np.array(values[suffix], dtype=float)
               for name, values in (("mesh", mesh), ("bearing", bearing)) for suffix in SUFFIXES}
    lanes = {"f_m": np.full(3, 0.1), "f_b": np.array([0.5, 2.0, 0.0])}

    m = contact_metrics(two_contacts(), records, lanes)

    assert set(m) == set(METRIC_VARIABLES)
    assert m["dlc"].shape == (3, 2) and m["force_max"].shape == (3, 2, 2)
    np.testing.assert_allclose(m["dlc"], [[0.3 / 0.1, 1.0 / 0.5], [0.6 / 0.1, np.nan], [0.8 / 0.1, np.nan]])
    np.testing.assert_allclose(m["dc1"], [[0.0, 0.1], [1 - 0.6, np.nan], [1 - 0.65, 1.0]])
    assert m["tsi"].dtype == np.int8
    np.testing.assert_array_equal(m["tsi"], [[0, 1], [1, -1], [2, 1]])
    np.testing.assert_allclose(m["drive_onsets"], [[0, 1], [1.5, np.nan], [1, 0]])
    np.testing.assert_allclose(m["back_onsets"], [[0, 0], [0, np.nan], [0.5, 0]])
    np.testing.assert_allclose(m["drive_impact_velocity"], [[0, 0.05], [0.4, np.nan], [0.3, 0]])
    np.testing.assert_allclose(m["back_impact_velocity"], [[0, 0], [0, np.nan], [0.7, 0]])
    np.testing.assert_array_equal(m["static_force"], [[0.1, 0.5], [0.1, 2.0], [0.1, 0.0]])
    np.testing.assert_array_equal(m["force_min"][:, :, 0], mesh["force_min"])


def test_back_onsets_alone_make_double_sided_impacts():
    # an onset counted on a step whose contact lasts no measurable time still is back-side contact
    records = {f"{name}_{suffix}": np.zeros((1, 2)) for name in ("mesh", "bearing") for suffix in SUFFIXES}
    records["mesh_drive_fraction"][:] = 0.5
    records["mesh_back_onsets"][0, 1] = 1.0
    m = contact_metrics(two_contacts(), records, {"f_m": np.ones(1), "f_b": np.ones(1)})
    assert m["tsi"].tolist() == [[2, 1]]


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    return run_study(make_config(tmp_path_factory.mktemp("metrics"), *STUDY))


def test_metrics_are_stored_labelled_and_open_with_plain_xarray(store):
    ds = xr.open_zarr(store).load()
    grid = ("damping", "backlash", "frequency")
    assert ds.contact.values.tolist() == ["mesh"]
    assert ds.contact.attrs["long_name"] == "contact: mesh = gear mesh"
    for name, described in METRIC_VARIABLES.items():
        variable = ds[name]
        assert variable.dims == grid + (("cycle", "contact") if described.per_period else ("contact",)), name
        assert variable.attrs["long_name"] == described.long_name and variable.attrs["units"] == "1", name
        assert variable.attrs["ancillary_variables"] == "status", name
    assert ds.tsi.dtype == np.int8
    assert ds.tsi.attrs["flag_values"] == [0, 1, 2]
    assert ds.tsi.attrs["flag_meanings"] == "no_separation drive_side_impacts double_sided_impacts"
    assert (ds.status == 0).all()
    assert set(np.unique(ds.tsi.values)) == set(TSI_CODES)
    assert ds.sizes["cycle"] == 8


def test_tsi_agrees_with_the_stored_extremes_and_the_backlash_at_every_point(store):
    ds = xr.open_zarr(store).load()
    b = ds.backlash.broadcast_like(ds.status).values
    lowest = ds.x_min.min("cycle").values
    tsi = ds.tsi.sel(contact="mesh").values
    # points whose lowest excursion lies on a threshold are left out: there the class turns on rounding
    clear = (np.abs(lowest + b) > 1e-9) & (np.abs(lowest - b) > 1e-9)
    assert clear.sum() >= 12
    np.testing.assert_array_equal((tsi == 2)[clear], (lowest < -b)[clear])
    np.testing.assert_array_equal((tsi >= 1)[clear], (lowest < b)[clear])
    np.testing.assert_array_equal((ds.dc1.sel(contact="mesh").values > 0)[clear], (lowest < b)[clear])


def test_dlc_is_the_largest_force_over_the_static_force(store):
    ds = xr.open_zarr(store).load()
    peak = np.maximum(np.abs(ds.force_max), np.abs(ds.force_min)).max("cycle")
    np.testing.assert_allclose((ds.dlc * ds.static_force).values, peak.values, rtol=1e-12)
    np.testing.assert_array_equal(ds.static_force.values, 0.1)  # f_m of seed002_sdof_backlash
    assert (ds.force_max >= ds.force_min).all()


def test_a_metrics_store_verifies_and_a_point_without_class_is_found(store, tmp_path):
    plan = make_plan(make_config(tmp_path, *STUDY))
    report = verify_store(store, plan)
    assert report.problems == 0 and not report.incomplete, report.lines()
    damaged = tmp_path / "store.zarr"
    shutil.copytree(store, damaged)
    group = zarr.open_group(str(damaged), mode="r+", zarr_format=3, use_consolidated=False)
    # an ok point without a TSI class and one without a DLC (its static force is not 0), in two grid chunks
    points = [(0, 2, 1), (0, 0, 0)]
    group["tsi"][points[0] + (0,)] = -1
    group["dlc"][points[1] + (0,)] = np.nan
    chunks = sorted(int(np.ravel_multi_index(tuple(i // c for i, c in zip(point, plan.grid.chunk_shape)),
                                             plan.grid.chunk_counts)) for point in points)
    assert chunks[0] != chunks[1]
    report = verify_store(damaged, plan)
    assert report.nan_where_done == 2 and report.nan_chunks == chunks, report.lines()


def test_a_metrics_store_exports_to_netcdf(store, tmp_path):
    for name, opener in (("plain", xr.open_zarr), ("open_store", open_store)):
        ds = opener(store).load()
        back = exported(ds, tmp_path / f"{name}.nc")
        xr.testing.assert_identical(back, ds)
        assert back.tsi.dtype == np.int8 and back.contact.values.tolist() == ["mesh"]
    assert back.tsi.attrs["flag_values"].dtype == np.int8


def test_metrics_for_a_model_without_contacts_are_refused_before_any_work(tmp_path, monkeypatch):
    monkeypatch.setattr(registry, "_REGISTERED", dict(registry._REGISTERED))
    register("tests.lorenz_model")
    conf = tmp_path / "conf"
    (conf / "model").mkdir(parents=True)
    (conf / "study").mkdir()
    (conf / "model" / "lorenz63.yaml").write_text("defaults:\n  - /model_defaults/lorenz63@_here_\n  - _self_\n")
    (conf / "study" / "lorenz_sweep.yaml").write_text(
        "# @package _global_\ndefaults:\n  - override /model: lorenz63\n"
        "study:\n  name: lorenz_sweep\n  axes:\n    rho: {param: rho, values: [28.0, 30.0]}\n"
        "solver:\n  steps_per_period: 64\n  kept_periods: 64\n")
    study = [f"hydra.searchpath=[file://{conf}]", "study=lorenz_sweep"]
    assert make_plan(make_config(tmp_path, *study)).model_name == "lorenz63"
    with pytest.raises(ConfigError) as refused:
        make_plan(make_config(tmp_path, *study, "study.metrics=true"))
    message = str(refused.value)
    assert refused.value.key == "study.metrics" and "\n" not in message
    assert message == ("study.metrics = true is not allowed: model 'lorenz63' declares no contacts (Model.contacts): "
                       "allowed false")


def test_the_byte_estimates_count_the_metrics(store, tmp_path):
    on = make_plan(make_config(tmp_path, *STUDY))
    # the shipped study has the metrics on: turned off explicitly
    off = make_plan(make_config(tmp_path, *[o for o in STUDY if o != "study.metrics=true"], "study.metrics=false"))
    ds = xr.open_zarr(store)
    # every metric counted at 8 bytes a value (tsi is int8): the estimates are upper bounds
    assert on.estimated_store_bytes() - off.estimated_store_bytes() == 8 * sum(ds[n].size for n in METRIC_VARIABLES)
    assert on.estimated_store_bytes() >= ds.nbytes
    assert on.estimated_task_bytes() > off.estimated_task_bytes()
