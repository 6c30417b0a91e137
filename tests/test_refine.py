"""Adaptive refinement (study.refine, pipeline/refine.py): the refined points are the grid's points at
their values, every change of the detected period that a uniform grid at the finest spacing resolves
inside an interval the base grid tells apart is found where that grid puts it, levels resume, and
bad settings are refused before any work."""

import shutil

import numpy as np
import pytest
import xarray as xr

from pipeline.config import ConfigError, store_path
from pipeline.refine import LEVEL_COORD, level_path, refined_union, stored_levels
from pipeline.run import StoreProblems, prepare, run_study
from pipeline.store import done_mask, write_counts
from tests.conftest import TINY, make_config, run_cli, run_cli_killed_when

#: TINY's 2 x 3 x 10 grid refined along the frequency for two levels
REFINE = ["study.refine.axis=frequency", "study.refine.max_level=2"]
#: seed002_periodic_orbits' cascade (chaos, P8, P4, P2, a window, P2, P1) on Omega in [1.44, 1.62] every 0.005
CASCADE = ["study=seed002_periodic_orbits", "study.continuation.parameter=null", "study.metrics=false",
           "study.axes.frequency.linspace=[1.44,1.62,37]", "solver.transient_periods=1500", "solver.kept_periods=32",
           "solver.max_period=8", "progress=false", "executor.n_workers=1", "executor.dashboard_address=null"]


@pytest.fixture(scope="module")
def refined(tmp_path_factory):
    """A finished TINY study refined for two levels: a reference, never written to."""
    return run_study(make_config(tmp_path_factory.mktemp("refined"), *TINY, *REFINE, "stage=run"))


def _values_axis(values) -> list[str]:
    return ["study.axes.frequency.linspace=null", f"+study.axes.frequency.values=[{','.join(repr(float(v)) for v in values)}]"]


def test_refined_points_are_the_grid_points_at_their_values(tmp_path, refined):
    union = refined_union(refined).load()
    assert union.sizes["frequency"] > 10 and (union[LEVEL_COORD] == 2).any()
    # the same study on a grid of every value the union holds, each point computed as a grid point
    grid = xr.open_zarr(run_study(make_config(tmp_path / "grid", *TINY, "stage=run",
                                              *_values_axis(union.frequency.values)))).load()
    assert np.array_equal(grid.frequency.values, union.frequency.values)
    computed = union[LEVEL_COORD] >= 0
    for name in ("period", "status", "poincare", "x_max", "x_min"):
        expected = grid[name].where(computed, union[name])
        np.testing.assert_array_equal(union[name].values, expected.values, err_msg=name)
    # plain xarray reads each level from the store, every grid axis a coordinate along its points
    for k, level in enumerate(stored_levels(refined), 1):
        points = xr.open_zarr(refined, group=f"refine/level_{k}").load()
        at = union.sel(load_case=points.load_case, damping=points.damping, frequency=points.frequency)
        assert (at[LEVEL_COORD] == k).all()
        np.testing.assert_array_equal(at.poincare.values, points.poincare.values)
    # the points no level computed for their own row hold the fill of a chunk not computed yet
    assert (union.period.where(~computed) == -2).sum() == (~computed).sum()


def _changes(values: np.ndarray, classes: np.ndarray) -> list[tuple[float, float]]:
    at = np.flatnonzero(classes[1:] != classes[:-1])
    return [(values[i], values[i + 1]) for i in at]


def test_every_change_alone_in_its_base_interval_is_found_where_a_uniform_grid_puts_it(tmp_path):
    levels = 2
    store = run_study(make_config(tmp_path / "refined", *CASCADE, "study.refine.axis=frequency",
                                  f"study.refine.max_level={levels}", "stage=run"))
    union = refined_union(store).load()
    finest = 0.005 / 2 ** levels
    uniform = xr.open_zarr(run_study(make_config(tmp_path / "uniform", *CASCADE, "stage=run",
                                                 "study.axes.frequency.linspace=[1.44,1.62,145]"))).load()
    found = _changes(union.frequency.values, union.period.values)
    expected = _changes(uniform.frequency.values, uniform.period.values)
    base = union.frequency.values[union[LEVEL_COORD].values == 0]
    per_interval = np.bincount(np.searchsorted(base, [a for a, _ in expected], side="right") - 1,
                               minlength=base.size - 1)
    alone = [(a, b) for a, b in expected if per_interval[np.searchsorted(base, a, side="right") - 1] == 1]
    assert len(alone) >= 3
    for a, b in alone:  # bisection cannot miss a change that is alone in its interval
        assert any(abs(a - c) < 1e-9 and abs(b - d) < 1e-9 for c, d in found), (a, b)
    base_period = union.period.values[union[LEVEL_COORD].values == 0]
    for k in np.flatnonzero(base_period[1:] != base_period[:-1]):  # and finds one in each interval that differs
        assert any(base[k] <= c and d <= base[k + 1] for c, d in found), base[k]
    for c, d in found:  # every change the refinement reports is one of the uniform grid's, at its spacing
        assert d - c == pytest.approx(finest, rel=1e-6)
        assert any(abs(a - c) < 1e-9 and abs(b - d) < 1e-9 for a, b in expected), (c, d)
    # an interval whose end points differ holds a change; one whose end points agree (an isolated
    # point of another class inside, or a window) is not bisected
    assert union.sizes["frequency"] < 0.5 * uniform.sizes["frequency"]


def test_more_levels_later_keep_the_stored_ones_and_match_a_run_that_asked_at_once(tmp_path, refined):
    once = refined_union(refined).load()
    path = run_study(make_config(tmp_path / "later", *TINY, "study.refine.axis=frequency",
                                 "study.refine.max_level=1", "stage=run"))
    assert len(stored_levels(path)) == 1
    # the refinement settings are outside the config hash: the same store takes another level
    run_study(make_config(tmp_path / "later", *TINY, *REFINE, "stage=run"))
    assert len(stored_levels(path)) == 2 and (write_counts(level_path(path, 1)) == 1).all()
    xr.testing.assert_identical(refined_union(path).load().drop_attrs(), once.drop_attrs())


def test_the_point_budget_is_shared_out_between_the_combinations_of_the_other_axes(tmp_path, caplog):
    path = run_study(make_config(tmp_path, *TINY, *REFINE, "study.refine.max_points=5", "stage=run"))
    [level] = stored_levels(path)
    points = xr.open_zarr(level)
    assert points.sizes["refined_point"] == 5 and "interval(s) stay unresolved" in caplog.text
    # taken in turn: the first interval of each combination with one, before any second one
    rows = [(str(a), float(b)) for a, b in zip(points.load_case.values, points.damping.values)]
    counts = sorted(rows.count(row) for row in set(rows))
    assert counts == [1, 2, 2], rows  # the light load's three rows change period, the heavy load's stay period-1


def test_a_client_killed_mid_level_resumes_it_without_recomputing_or_losing_a_point(tmp_path):
    # one line of the light load, slow chunks of one point each so that the kill lands inside level 1
    slow = [*TINY, "~study.axes.load_case", "~study.axes.damping", "study.series=[]", "++model.params.force_ratio=0.5",
            "++model.params.xi=0.05", "study.axes.frequency.linspace=[0.6,1.8,13]", "solver.transient_periods=8000",
            "chunk_points=1", "executor.n_workers=2", "study.refine.axis=frequency", "study.refine.max_level=2"]
    reference = refined_union(run_study(make_config(tmp_path / "reference", *slow, "stage=run"))).load()
    args = [*slow, f"results_root={tmp_path / 'killed'}", "stage=run"]
    path = store_path(make_config(tmp_path / "killed", *slow))
    level = level_path(path, 1)
    run_cli_killed_when(lambda: (level / "zarr.json").is_file() and done_mask(level).sum() >= 1, *args)
    finished = np.flatnonzero(done_mask(level))
    assert finished.size < done_mask(level).size, "level 1 finished before the client could be killed"
    rerun = run_cli(*args)
    assert rerun.returncode == 0, rerun.stderr
    assert (write_counts(level)[finished] == 1).all() and len(stored_levels(path)) == 2
    xr.testing.assert_identical(refined_union(path).load().drop_attrs(), reference.drop_attrs())


def test_a_continued_sweep_starts_each_refined_point_from_its_neighbour(tmp_path):
    line = [*TINY, "~study.axes.load_case", "~study.axes.damping", "study.series=[]", "++model.params.force_ratio=0.5",
            "++model.params.xi=0.05", "study.axes.frequency.linspace=[0.6,1.8,13]", "+study.continued.axis=frequency",
            "study.continued.direction=down", "study.refine.axis=frequency", "study.refine.max_level=1"]
    path = run_study(make_config(tmp_path / "continued", *line, "stage=run"))
    union = refined_union(path).load()
    level = xr.open_zarr(level_path(path, 1)).load()
    assert level.sizes["refined_point"] >= 3
    for point in range(level.sizes["refined_point"]):
        omega = float(level.frequency[point])
        # sweeping down, the neighbour a point continues from is the one above it
        above = union.sel(frequency=union.frequency[union.frequency > omega][0])
        np.testing.assert_array_equal(level.start_state[point].values, above.poincare.isel(cycle=-1).values)
    # and from there it is the fresh point at its frequency started from that state
    point = 0
    start = [float(v) for v in level.start_state[point].values]
    fresh = xr.open_zarr(run_study(make_config(
        tmp_path / "fresh", *line[:-3], "stage=run", f"study.axes.frequency.linspace=[{float(level.frequency[point])!r},"
        f"{float(level.frequency[point])!r},1]", f"model.initial_state.x={start[0]!r}",
        f"model.initial_state.v={start[1]!r}"))).load()
    np.testing.assert_array_equal(fresh.poincare.isel(frequency=0).values, level.poincare[point].values)


def test_verify_names_a_damaged_level_and_repair_recomputes_it(tmp_path, refined):
    cfg = lambda *extra: make_config(tmp_path, *TINY, *REFINE, *extra)  # noqa: E731
    path = store_path(cfg())
    shutil.copytree(refined, path)
    reference = refined_union(refined).load()
    level = level_path(path, 2)
    shutil.rmtree(level / "x_max" / "c" / "0")
    with pytest.raises(StoreProblems, match="refine/level_2 is damaged"):
        run_study(cfg("stage=verify"))
    # refinement off by now: the stored levels are still the store's, and repaired
    run_study(make_config(tmp_path, *TINY, "stage=repair"))
    assert write_counts(level).tolist()[0] == 2 and len(stored_levels(path)) == 2
    xr.testing.assert_identical(refined_union(path).load(), reference)
    run_study(cfg("stage=verify"))


def test_the_figures_the_explorer_and_the_report_show_the_refined_points(tmp_path, refined):
    from pipeline.explore import Explorer

    union = refined_union(refined).load()
    study = tmp_path / "quickstart"
    shutil.copytree(refined.parent, study)
    store = study / "store.zarr"
    run_study(make_config(tmp_path, *TINY, *REFINE, "stage=plot"))
    assert (study / "figures" / "period_map.png").is_file()
    page = (study / "report.html").read_text()
    computed = int((union[LEVEL_COORD] >= 0).sum())
    assert f"<td>{computed:,}</td>" in page and "2 level(s) of adaptive refinement along frequency" in page
    explorer = Explorer(store)
    explorer.diagram()
    # a point of level 2 at the first load case and damping: picked, shown, integrated on demand at its frequency
    row = union.isel(load_case=0, damping=0)
    k = int(np.flatnonzero(row[LEVEL_COORD].values == 2)[0])
    shown = explorer.pick(float(row.frequency[k]))
    assert float(shown["frequency"]) == pytest.approx(float(row.frequency[k]))
    assert int(shown["period"].split()[0]) == int(row.period[k])
    series, source = explorer.series((0, 0, k))
    assert source == "integrated on demand" and np.array_equal(series[0], row.poincare.isel(frequency=k, cycle=-1))
    period = int(row.period[k])
    if period > 0:
        steps = explorer.plan.solver.steps_per_period
        np.testing.assert_allclose(series[period * steps], series[0], atol=1e-6)
    # the period strip leaves out the frequencies refined for other rows only
    assert explorer.computed({"load_case": 0, "damping": 0}).sum() == int((row[LEVEL_COORD] >= 0).sum())


@pytest.mark.parametrize("overrides, message", [
    (["study.refine.axis=speed"], "study.refine.axis = 'speed' is not a grid axis: allowed a numeric axis "
                                   "(damping, frequency)"),
    (["study.refine.axis=load_case"], "study.refine.axis = 'load_case' is not numeric per point (named cases)"),
    (["study.refine.axis=frequency", "study.refine.min_spacing=1e-17"], "below the float resolution of axis"),
    (["study.refine.axis=frequency", "study.refine.min_spacing=0.1"], "leaves no interval of axis 'frequency'"),
    (["study.refine.axis=frequency", "study.refine.criteria=[motion]"],
     "study.refine.criteria[0] = 'motion' is not computed by this study: it needs analysis.classify = true"),
    (["study.refine.axis=frequency", "study.refine.criteria=[tsi]"], "it needs study.metrics = true"),
    (["study.refine.axis=frequency", "study.refine.criteria=[chaos]"],
     "study.refine.criteria[0] = 'chaos' is not allowed: one of period, motion, tsi"),
    (["study.refine.axis=frequency", "+study.refine.jumps.lyapunov=0.1"],
     "study.refine.jumps.lyapunov is not a quantity this study stores per point: allowed"),
    (["study.refine.axis=frequency", "+study.refine.jumps.x_max=-1"], "study.refine.jumps.x_max = -1"),
    (["study.refine.axis=frequency", "study.refine.max_level=0"], "study.refine.max_level = 0 is out of range"),
    (["study.refine.axis=frequency", "study.refine.criteria=[]"], "study.refine.criteria is empty"),
    (["study.refine.axis=damping", "+study.continued.axis=frequency"],
     "study.refine.axis = 'damping' is not the continued sweep's axis 'frequency'"),
])
def test_bad_refinement_settings_are_refused_before_any_work(tmp_path, overrides, message):
    cfg = make_config(tmp_path, *TINY, *overrides)
    with pytest.raises(ConfigError) as refused:
        prepare(cfg)
    assert message in str(refused.value) and "\n" not in str(refused.value)
    assert not store_path(cfg).exists()


def test_a_share_of_the_union_is_a_share_of_the_axis_however_densely_refined():
    from pipeline.views import axis_weights

    union = xr.Dataset(coords={"row": ["refined", "not"], "frequency": [0.0, 1.0, 2.0, 2.5, 3.0, 4.0],
                               LEVEL_COORD: (("row", "frequency"), [[0, 0, 0, 1, 0, 0], [0, 0, 0, -1, 0, 0]])})
    np.testing.assert_allclose(axis_weights(union, {"row": 0}, "frequency"), [0.2, 0.2, 0.15, 0.1, 0.15, 0.2])
    np.testing.assert_allclose(axis_weights(union, {"row": 1}, "frequency"), [0.2, 0.2, 0.2, 0.0, 0.2, 0.2])
    grid = union.drop_vars(LEVEL_COORD)
    np.testing.assert_allclose(axis_weights(grid, {"row": 0}, "frequency"), np.full(6, 1 / 6))


def test_a_basin_boundary_is_refined_along_an_initial_state_by_a_jump_of_the_amplitude(tmp_path):
    # seed 002's coexisting period-1 attractors at Omega = 0.7: the same period, amplitudes apart
    line = ["study=seed002_sdof_basins", "~study.axes.v0", "study.axes.x0.linspace=[-3,5,9]", "study.metrics=false",
            "solver.transient_periods=200", "solver.kept_periods=32", "progress=false", "executor.n_workers=1",
            "executor.dashboard_address=null", "stage=run"]
    path = run_study(make_config(tmp_path / "refined", *line, "study.refine.axis=x0", "study.refine.criteria=[]",
                                 "+study.refine.jumps.x_max=0.1", "study.refine.max_level=3"))
    union = refined_union(path).load()
    assert (union[LEVEL_COORD] == 3).any()
    amplitude = union.x_max.max("cycle").values
    jumps = np.flatnonzero(np.abs(np.diff(amplitude)) > 0.1)
    assert jumps.size and np.allclose(np.diff(union.x0.values)[jumps], 1.0 / 8)
    # each refined initial state integrated as a grid point of that initial state
    refined_x0 = union.x0.values[union[LEVEL_COORD].values > 0]
    grid = xr.open_zarr(run_study(make_config(
        tmp_path / "grid", *line, "study.axes.x0.linspace=null",
        f"+study.axes.x0.values=[{','.join(repr(float(v)) for v in refined_x0)}]"))).load()
    np.testing.assert_array_equal(grid.poincare.values, union.poincare.sel(x0=refined_x0).values)
