"""Continued sweeps (state carried along an axis, up and down) and initial-state axes."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from gearmodels import RK4Settings, get_model, integrate_lanes
from gearmodels.analysis.sweeps import integrate_lines
from pipeline.config import ConfigError
from pipeline.plan import make_plan
from pipeline.store import build_template
from pipeline.tasks import compute_chunk
from tests.conftest import make_config

SDOF = get_model("sdof")
#: time-invariant stiffness: below contact loss the response is the linear one, known exactly
HYSTERESIS = ["study=seed002_sdof_hysteresis", "study.axes.damping.values=[0.05]",
              "study.axes.frequency.linspace=[0.5,0.9,41]", "model.params.kappa=[0.0]",
              "solver.transient_periods=200", "solver.kept_periods=32", "solver.max_period=8", "solver.steps_per_period=128"]
XI, F_M, F_H, B = 0.05, 0.1, 0.1, 1.0


def assemble(plan):
    """Every chunk computed and placed in its region: the arrays the store would hold."""
    out = {}
    for chunk in plan.grid.chunks():
        data, _ = compute_chunk(plan, chunk.id)
        for name, values in data.items():
            if name not in out:
                out[name] = np.full(plan.grid.shape + values.shape[len(chunk.region):], np.nan)
            out[name][chunk.region] = values
    return out


def linear_amplitude(omega):
    """Steady amplitude of x'' + 2 xi x' + (x - b) = f_m + f_h Omega^2 cos(Omega tau): teeth in contact."""
    return F_H * omega**2 / np.sqrt((1 - omega**2) ** 2 + (2 * XI * omega) ** 2)


def test_continued_sweep_shows_the_hysteresis_of_the_impacting_resonance(tmp_path):
    plan = make_plan(make_config(tmp_path, *HYSTERESIS))
    assert plan.grid.dims == ("direction", "damping", "frequency")
    assert plan.grid.chunk_shape[2] == 41  # chunks span the continued axis
    data = assemble(plan)
    omega = np.asarray(plan.grid.axes[2].values)
    amplitude = 0.5 * (data["x_max"].max(-1) - data["x_min"].min(-1))[:, 0]  # (direction, frequency)
    up, down = amplitude
    # the teeth separate where the linear amplitude reaches the mean deflection f_m (grazing)
    grazing = brentq(lambda w: linear_amplitude(w) - F_M, 0.5, 0.9)
    assert grazing == pytest.approx(0.70888, abs=1e-5)
    below = omega < grazing
    np.testing.assert_allclose(up[below], linear_amplitude(omega[below]), rtol=1e-6)
    # the sweep up follows the contact branch past grazing and then jumps onto the impacting one;
    # the sweep down stays on the impacting branch far below grazing and then drops
    jump_up = omega[np.argmax(up > 2 * linear_amplitude(omega))]
    drop_down = omega[np.argmax(down > 2 * linear_amplitude(omega)) - 1]
    assert grazing < jump_up <= grazing + 0.04
    assert drop_down < grazing - 0.1
    inside = (omega > drop_down) & (omega < jump_up)
    assert inside.sum() >= 12 and (down[inside] > 3 * up[inside]).all()
    np.testing.assert_allclose(up[~inside], down[~inside], rtol=1e-7)
    assert (data["period"] == 1).all()

    # both branches at Omega = 0.65 are fixed points of the stroboscopic map of an independent
    # integrator (DOP853 at tight tolerance), started from the stored samples, to the accuracy of
    # RK4 with 128 steps across the impacts (3e-5), three orders below the branches' separation
    i = int(np.argmin(np.abs(omega - 0.65)))
    w = omega[i]

    def rhs(t, y):
        x, v = y
        elastic = x - np.clip(x, -B, B)
        return [v, F_M + F_H * w**2 * np.cos(w * t) - 2 * XI * v - elastic]

    for direction in range(2):
        start = data["poincare"][direction, 0, i, -1]
        after = solve_ivp(rhs, (0, 2 * np.pi / w), start, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
        np.testing.assert_allclose(after, start, atol=1e-4)
    assert abs(data["poincare"][0, 0, i, -1, 0] - data["poincare"][1, 0, i, -1, 0]) > 0.2


def test_continued_lines_equal_a_point_by_point_loop_from_the_carried_states(tmp_path):
    cfg = make_config(tmp_path, *HYSTERESIS, "study.axes.damping.values=[0.03,0.05]",
                      "study.axes.frequency.linspace=[0.55,0.85,7]", "model.params.kappa=[0.2]",
                      "+study.axes.frequency.values=[0.5]")
    plan = make_plan(cfg)
    data = assemble(plan)
    settings = RK4Settings(steps_per_period=128, transient_periods=200, kept_periods=32)
    omega = np.asarray(plan.grid.axes[2].values)
    for d, direction in enumerate(("up", "down")):
        for j, xi in enumerate((0.03, 0.05)):
            state = np.array(plan.initial_state)
            for i in (range(omega.size) if direction == "up" else reversed(range(omega.size))):
                params = {**plan.params, "xi": xi, "Omega": omega[i]}
                out = integrate_lanes(SDOF, params, settings, state)
                np.testing.assert_array_equal(data["poincare"][d, j, i], out.poincare[0])
                np.testing.assert_array_equal(data["x_max"][d, j, i], out.x_max[0])
                state = out.poincare[0, -1]


def test_continued_sweep_does_not_depend_on_the_chunking(tmp_path):
    args = [*HYSTERESIS, "study.axes.damping.values=[0.03,0.04,0.05]", "study.axes.frequency.linspace=[0.55,0.85,9]",
            "model.params.kappa=[0.2]"]
    one_line = make_plan(make_config(tmp_path, *args, "chunk_points=9"))
    all_lines = make_plan(make_config(tmp_path, *args, "chunk_points=100"))
    assert one_line.grid.n_chunks == 6 and all_lines.grid.n_chunks == 1
    a, b = assemble(one_line), assemble(all_lines)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])


def test_a_diverged_point_restarts_its_line_from_the_initial_state():
    settings = RK4Settings(steps_per_period=64, transient_periods=20, kept_periods=8)
    # negative damping makes the middle point of the line grow without bound
    params = {"xi": np.array([0.05, -0.5, 0.05]), "Omega": np.array([0.6, 0.7, 0.8]), "kappa": [0.0]}
    initial = np.array([1.1, 0.0])
    out = integrate_lines(SDOF, params, settings, initial, np.array([[0], [1], [2]]))
    assert out.status.tolist() == [0, 1, 0]
    fresh = integrate_lanes(SDOF, {"xi": 0.05, "Omega": 0.8, "kappa": [0.0]}, settings, initial)
    np.testing.assert_array_equal(out.poincare[2], fresh.poincare[0])
    carried = integrate_lanes(SDOF, {"xi": 0.05, "Omega": 0.8, "kappa": [0.0]}, settings, out.poincare[0, -1])
    assert np.abs(carried.poincare[0] - fresh.poincare[0]).max() > 1e-6  # the restart made a difference


def test_initial_state_axes_give_each_point_its_own_start(tmp_path):
    cfg = make_config(tmp_path, "study=seed002_sdof_basins", "study.axes.x0.linspace=[-2.0,4.0,3]",
                      "+study.axes.v0.values=[0.0,1.5]", "~study.axes.v0.linspace", "solver.transient_periods=50", "solver.kept_periods=32", "solver.max_period=8",
                      "solver.steps_per_period=128")
    plan = make_plan(cfg)
    data = assemble(plan)
    settings = RK4Settings(steps_per_period=128, transient_periods=50, kept_periods=32)
    for i, x0 in enumerate((-2.0, 1.0, 4.0)):
        for j, v0 in enumerate((0.0, 1.5)):
            out = integrate_lanes(SDOF, plan.params, settings, np.array([x0, v0]))
            np.testing.assert_array_equal(data["poincare"][i, j], out.poincare[0])
    template = build_template(plan)
    assert template["x0"].attrs["initial_state"] == "x" and template["x0"].attrs["long_name"].startswith("initial x")
    assert plan.basin_axes == ("x0", "v0")
    # the initial states are part of the config hash
    other = make_config(tmp_path, "study=seed002_sdof_basins", "study.axes.x0.linspace=[-2.0,4.0,3]",
                        "+study.axes.v0.values=[0.0,1.6]", "~study.axes.v0.linspace", "solver.transient_periods=50", "solver.kept_periods=32", "solver.max_period=8",
                        "solver.steps_per_period=128")
    assert make_plan(other).config_hash != plan.config_hash


@pytest.mark.parametrize("overrides, key, allowed", [
    (["study=seed002_sdof_basins", "study.axes.x0.param=initial.q"], "study.axes.x0.param", "initial.x, initial.v"),
    (["study=seed002_sdof_basins", "+study.axes.x0.values=[0.0,.nan]", "~study.axes.x0.linspace"],
     "study.axes.x0.values[1]", "a finite number"),
    (["study.continued.axis=speed"], "study.continued.axis = 'speed' is not a grid axis", "damping, frequency"),
    (["study.continued.axis=load_case"], "study.continued.axis = 'load_case' does not sweep", "damping, frequency"),
    (["study=seed002_sdof_basins", "study.continued.axis=x0"], "study.continued.axis = 'x0'", "none in this study"),
    (["study.continued.axis=frequency", "study.continued.direction=sideways"], "study.continued.direction",
     "up, down, both"),
    (["study.continued.axis=frequency", "study.continued.direction=both", "+study.axes.direction={param: b, values: [1]}"],
     "adds the grid axis 'direction'", "another name"),
    (["study=seed002_sdof_basins", "study.plots.basin_axes=[x0,x0]"], "study.plots.basin_axes", "x0, v0"),
    (["study.plots.basin_tolerance=0"], "study.plots.basin_tolerance", "> 0"),
])
def test_bad_sweep_settings_are_refused_before_any_work(tmp_path, overrides, key, allowed):
    with pytest.raises(ConfigError) as err:
        make_plan(make_config(tmp_path, *overrides))
    message = str(err.value)
    assert key in message and allowed in message and "\n" not in message
