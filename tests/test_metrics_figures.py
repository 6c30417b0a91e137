"""The contact metrics in the figure stage: the metrics summary table and the points table agree with
the store they come from, the bifurcation diagram gets its DLC / DC1 panels and the TSI map is
drawn when the store holds metrics, and the stage runs as before without them."""

import csv

import numpy as np
import pytest
import xarray as xr
from PIL import Image

from pipeline.figures.bifurcation import bifurcation_figures
from pipeline.plan import make_plan
from pipeline.run import run_study
from pipeline.tables import metrics_summary
from pipeline.views import TSI_LABELS
from tests.conftest import make_config

#: seed002_sdof_backlash on 3 backlashes x 5 frequencies at xi = 0.05 (every TSI class occurs), one
#: listed point with separation and one without
SDOF = ["study=seed002_sdof_backlash", "study.axes.damping.values=[0.05]",
        "study.axes.backlash.linspace=[0.1,1.0,3]", "study.axes.frequency.linspace=[0.4,2.0,5]",
        "study.plots.table_points=[{damping:0.05,backlash:0.1,frequency:1.2},{damping:0.05,backlash:1.0,frequency:0.4}]",
        "analysis.lyapunov=false", "analysis.classify=false", "solver.steps_per_period=64",
        "solver.transient_periods=50", "solver.kept_periods=8", "solver.max_period=4", "chunk_points=5",
        "progress=false", "executor.n_workers=1", "executor.dashboard_address=null"]
#: seed003_backlash (multi_clearance: the mesh and two bearings), light and heavy load, 5 backlashes
MULTI = ["study=seed003_backlash", "study.axes.damping.values=[0.03]", "study.axes.backlash.linspace=[0.0,2.0,5]",
         "study.series=[]", "study.plots.poincare_points=[]",
         "study.plots.table_points=[{load_case:light,damping:0.03,backlash:0.5}]", "solver.steps_per_period=64",
         "solver.transient_periods=50", "solver.kept_periods=64", "chunk_points=5", "progress=false",
         "executor.n_workers=1", "executor.dashboard_address=null"]


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def sdof(tmp_path_factory):
    """(config, store) of the SDOF study with metrics, its figures drawn."""
    cfg = make_config(tmp_path_factory.mktemp("sdof"), *SDOF, "study.metrics=true")
    return cfg, run_study(cfg)


@pytest.fixture(scope="module")
def multi(tmp_path_factory):
    cfg = make_config(tmp_path_factory.mktemp("multi"), *MULTI, "study.metrics=true")
    return cfg, run_study(cfg)


def test_the_summary_table_agrees_with_the_store(sdof, tmp_path):
    cfg, store = sdof
    ds = xr.open_zarr(store).load()
    rows = metrics_summary(ds, make_plan(cfg), cfg.study.plots, tmp_path) and read_csv(tmp_path / "metrics.csv")
    assert [(float(r["damping"]), float(r["backlash"]), r["contact"]) for r in rows] == [
        (0.05, b, "mesh") for b in ds.backlash.values]
    assert (tmp_path / "metrics.md").read_text().count("\n") == len(rows) + 2
    frequency = ds.frequency.values
    seen = set()
    for row in rows:
        at = ds.sel(damping=float(row["damping"]), backlash=float(row["backlash"]), contact=row["contact"])
        np.testing.assert_allclose([float(row["DLC min"]), float(row["DLC max"])],
                                   [at.dlc.min(), at.dlc.max()], rtol=1e-5)
        np.testing.assert_allclose([float(row["DC1 min"]), float(row["DC1 max"])],
                                   [at.dc1.min(), at.dc1.max()], rtol=1e-5, atol=1e-12)
        tsi = at.tsi.values
        assert row["TSI classes"] == ", ".join(TSI_LABELS[c] for c in sorted(set(tsi.tolist())))
        for code, label in TSI_LABELS.items():
            where = frequency[tsi == code]
            assert float(row[f"share {label}"]) == pytest.approx(where.size / tsi.size)
            assert row[f"frequency range {label}"] == (f"{where.min():.4g}-{where.max():.4g}" if where.size else "none")
        seen |= set(tsi.tolist())
    assert seen == set(TSI_LABELS)  # the study shows every class, so every range column is exercised


def test_the_stage_draws_the_metrics_figures_and_columns(sdof):
    cfg, store = sdof
    out = store.parent / "figures"
    ds = xr.open_zarr(store).load()
    assert {"bifurcation.png", "tsi_map.png", "period_map.png", "metrics.csv", "metrics.md"} <= {
        p.name for p in out.iterdir()}
    points = read_csv(out / "points.csv")
    for row, (b, omega) in zip(points, [(0.1, 1.2), (1.0, 0.4)]):
        at = ds.sel(contact="mesh").sel(damping=0.05, backlash=b, frequency=omega, method="nearest")
        assert row["tsi"] == TSI_LABELS[int(at.tsi)]
        for column, name in (("dlc", "dlc"), ("dc1", "dc1"), ("drive onsets/period", "drive_onsets"),
                             ("back onsets/period", "back_onsets"), ("drive impact velocity", "drive_impact_velocity"),
                             ("back impact velocity", "back_impact_velocity")):
            assert float(row[column]) == pytest.approx(float(at[name]), rel=1e-5, abs=1e-12), column
    assert [row["tsi"] for row in points] != [points[0]["tsi"]] * 2  # the two points differ in class
    # the DLC and DC1 panels under each diagram make it taller than the one drawn without metrics
    plan = make_plan(cfg)
    with_metrics = Image.open(bifurcation_figures(ds, plan, cfg.study.plots, out)[0]).size
    without = Image.open(bifurcation_figures(ds.drop_vars(["dlc", "dc1", "tsi"]), plan, cfg.study.plots, out)[0]).size
    assert with_metrics[0] == without[0] and with_metrics[1] > 1.5 * without[1]


def test_the_stage_without_metrics_draws_what_it_drew_before(tmp_path):
    store = run_study(make_config(tmp_path, *SDOF, "study.metrics=false"))
    out = store.parent / "figures"
    drawn = {p.name for p in out.iterdir()}
    assert {"bifurcation.png", "period_map.png", "points.csv"} <= drawn
    assert not {"tsi_map.png", "metrics.csv", "metrics.md"} & drawn
    assert not {"dlc", "tsi"} & set(read_csv(out / "points.csv")[0])


def test_the_bearings_metrics_are_listed_after_the_mesh(multi):
    cfg, store = multi
    out = store.parent / "figures"
    ds = xr.open_zarr(store).load()
    assert ds.contact.values.tolist() == ["mesh", "bearing_1", "bearing_2"]
    assert (out / "bifurcation.png").exists()
    row = read_csv(out / "points.csv")[0]
    at = ds.sel(load_case="light").sel(damping=0.03, backlash=0.5, method="nearest")
    for contact in ("bearing_1", "bearing_2"):
        # the tables print 6 significant digits
        assert float(row[f"{contact} dc1"]) == pytest.approx(float(at.dc1.sel(contact=contact)), rel=1e-5, abs=1e-12)
        assert row[f"{contact} tsi"] == TSI_LABELS[int(at.tsi.sel(contact=contact))]
    assert float(row["dlc"]) == pytest.approx(float(at.dlc.sel(contact="mesh")), rel=1e-5)
    rows = read_csv(out / "metrics.csv")
    assert [(r["load_case"], r["contact"]) for r in rows] == [
        (case, contact) for case in ("light", "heavy") for contact in ("mesh", "bearing_1", "bearing_2")]
    heavy_mesh = ds.sel(load_case="heavy", damping=0.03, contact="mesh")
    assert float(rows[3]["DC1 max"]) == pytest.approx(float(heavy_mesh.dc1.max()), rel=1e-5, abs=1e-12)
