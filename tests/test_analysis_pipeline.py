"""A tiny study with the analyses end to end: stored variables and attrs, plain xarray, resume,
chunking independence, figures and tables, and refusal of bad analysis settings."""

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from gearmodels.analysis.classify import CHAOTIC, MOTION_CODES, PERIODIC
from pipeline.config import ConfigError
from pipeline.plan import make_plan
from pipeline.run import run_study
from pipeline.store import create_or_open, write_counts
from pipeline.tasks import run_chunk
from tests.conftest import make_config, run_cli
from tests.test_pipeline import comparable

#: the seed002_sdof_lyapunov study on 5 frequencies: period-2 at 1.7, chaotic at 1.5 (see test_classify)
TINY = ["study=seed002_sdof_lyapunov", "study.axes.frequency.linspace=[1.3,1.7,5]",
        "study.plots.table_points=[{frequency:1.5},{frequency:1.7}]", "study.plots.poincare_points=[]",
        "analysis.averaging_periods=400", "analysis.transient_periods=50", "solver.transient_periods=200",
        "chunk_points=2", "progress=false", "executor.n_workers=1", "executor.dashboard_address=null"]


def test_analyses_are_stored_labelled_and_resume(tmp_path):
    cfg = make_config(tmp_path / "a", *TINY)
    path = run_study(cfg)
    script = (
        "import sys, xarray as xr\n"
        f"ds = xr.open_zarr({str(path)!r})\n"
        "assert not any(m.split('.')[0] in ('gearmodels', 'pipeline') for m in sys.modules)\n"
        "print(int(ds.motion.sel(frequency=1.5, method='nearest')), ds.motion.attrs['flag_meanings'])\n"
    )
    shown = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    assert shown.split()[0] == str(CHAOTIC) and "quasi_periodic chaotic" in shown
    ds = xr.open_zarr(path).load()
    assert ds.lyapunov.dims == ("frequency", "exponent") and ds.sizes["exponent"] == 2
    assert ds.motion.dims == ds.zero_one_K.dims == ("frequency",) and ds.motion.dtype == np.int8
    assert ds.motion.attrs["flag_values"] == sorted(MOTION_CODES)
    assert ds.motion.attrs["flag_meanings"].split() == [MOTION_CODES[c] for c in sorted(MOTION_CODES)]
    assert "per unit of dimensionless time" in ds.lyapunov.attrs["long_name"]
    assert ds.lyapunov.attrs["averaging_periods"] == 400
    omega = ds.frequency.values
    np.testing.assert_allclose(ds.lyapunov_per_period.values, ds.lyapunov.values * (2 * np.pi / omega)[:, None])
    # the spectrum sums to the time-averaged divergence -2 xi at every point, chaotic ones included
    np.testing.assert_allclose(ds.lyapunov.sum("exponent").values, -2 * 0.05, atol=1e-6)
    assert ds.motion.sel(frequency=1.7).item() == PERIODIC and ds.period.sel(frequency=1.7).item() == 2
    assert np.isnan(ds.zero_one_K.sel(frequency=1.7).item()) and ds.zero_one_K.sel(frequency=1.5, method="nearest").item() > 0.9
    figures = sorted(p.name for p in (path.parent / "figures").iterdir())
    assert {"lyapunov.png", "points.csv", "points.md", "motion_summary.csv", "bifurcation.png"} <= set(figures)
    rows = (path.parent / "figures" / "points.csv").read_text().splitlines()
    assert rows[0].startswith("frequency,motion,lambda_1 (1/tau)") and rows[1].split(",")[1] == "chaotic"
    assert rows[2].split(",")[1] == "period-2"

    # an interrupted run resumes to the same store; another chunking gives the same values
    resumed = make_config(tmp_path / "b", *TINY)
    plan = create_or_open(resumed_path := path.parents[1].with_name("b") / path.parent.name / "store.zarr",
                          make_plan(resumed))
    run_chunk(plan, str(resumed_path), 1)
    run_study(resumed)
    assert (write_counts(resumed_path) == 1).all()
    xr.testing.assert_identical(comparable(resumed_path), comparable(path))
    rechunked = make_config(tmp_path / "c", *TINY, "chunk_points=5")
    plan = create_or_open(other := path.parents[1].with_name("c") / path.parent.name / "store.zarr", make_plan(rechunked))
    run_chunk(plan, str(other), 0)
    for name in ("lyapunov", "zero_one_K", "motion", "period"):
        xr.testing.assert_identical(xr.open_zarr(other)[name].load(), ds[name].load())


def test_analysis_settings_are_hashed_only_when_an_analysis_is_on(tmp_path):
    def digest(*extra):
        return make_plan(make_config(tmp_path, *extra)).config_hash

    base = digest()
    assert digest("analysis.averaging_periods=500") == base  # analyses off: their settings store nothing
    on = digest("analysis.lyapunov=true")
    assert on != base and digest("analysis.lyapunov=true", "analysis.averaging_periods=500") != on


BAD = [
    (["analysis.classify=true", "analysis.lyapunov=true"], "analysis.classify = true needs solver.kept_periods >= 1000"),
    (["analysis.classify=true", "solver.kept_periods=1000"], "analysis.classify = true needs analysis.lyapunov = true"),
    (["analysis.averaging_periods=0"], "analysis.averaging_periods = 0 is out of range: allowed >= 1"),
    (["analysis.averaging_periods=1001", "analysis.renormalize_every=2"], "a multiple of analysis.renormalize_every"),
    (["analysis.zero_one_threshold=1.5"], "analysis.zero_one_threshold = 1.5 is out of range: allowed (0, 1)"),
    (["analysis.lyapunov_tol=-1"], "analysis.lyapunov_tol = -1.0 is out of range"),
    (["analysis.transient_periods=-3"], "analysis.transient_periods = -3 is out of range"),
    (["analysis.zero_one_frequencies=0"], "analysis.zero_one_frequencies = 0 is out of range"),
    (["study.plots.intensity_threshold=nan"], "study.plots.intensity_threshold = nan"),
    (["study.plots.table_points=[{load_case:light,damping:0.05,frequency:9}]"], "study.plots.table_points[0].frequency"),
]


@pytest.mark.parametrize("overrides, message", BAD, ids=[" ".join(b[0])[:50] for b in BAD])
def test_bad_analysis_settings_are_refused(tmp_path, overrides, message):
    with pytest.raises(ConfigError) as refused:
        make_plan(make_config(tmp_path, *overrides))
    assert str(refused.value).startswith(message.split(" ")[0]) and message in str(refused.value)
    assert "\n" not in str(refused.value)


def test_the_command_line_refuses_a_classification_without_enough_periods(tmp_path):
    result = run_cli(f"results_root={tmp_path}", "study=seed002_sdof_lyapunov", "solver.kept_periods=500")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "error: analysis.classify = true needs solver.kept_periods >= 1000 (the 0-1 test on non-periodic points), "
        "got 500: allowed more kept periods, or classify off"]
    assert not any(tmp_path.iterdir())


def test_exponents_of_lanes_that_differ_in_their_initial_state_only(tmp_path):
    # two coexisting period-1 attractors of seed002_sdof_basins: both exponents are -xi on each
    cfg = make_config(tmp_path, "study=seed002_sdof_basins", "study.axes.x0.linspace=[0.0,1.5,2]",
                      "study.axes.v0.linspace=[0.0,0.0,1]", "analysis.lyapunov=true",
                      "analysis.averaging_periods=200", "analysis.transient_periods=20", "progress=false",
                      "executor.n_workers=1", "executor.dashboard_address=null")
    ds = xr.open_zarr(run_study(cfg)).load()
    assert ds.lyapunov.dims == ("x0", "v0", "exponent")
    np.testing.assert_allclose(ds.lyapunov.values, -0.05, atol=1e-3)


def test_initial_state_axes_share_the_bifurcation_panels(tmp_path):
    cfg = make_config(tmp_path, "study=seed002_sdof_lyapunov", "study.axes.frequency.linspace=[1.3,1.7,3]",
                      "+study.axes.x0={param: initial.x, values: [0.0, 1.5]}", "study.plots.table_points=[]",
                      "study.plots.poincare_points=[]", "study.series=[]", "analysis.averaging_periods=100",
                      "analysis.transient_periods=10", "solver.transient_periods=50", "progress=false",
                      "executor.n_workers=1", "executor.dashboard_address=null")
    path = run_study(cfg)
    assert xr.open_zarr(path).motion.dims == ("frequency", "x0")
    assert (path.parent / "figures" / "bifurcation.png").stat().st_size > 0
