"""Attractor identification and basins of attraction over a grid of initial states."""

import csv

import numpy as np
import xarray as xr

from gearmodels import RK4Settings, get_model, integrate_lanes
from gearmodels.analysis.basins import identify_attractors
from pipeline.plan import make_plan
from pipeline.figures import basins_outputs
from pipeline.store import create_or_open
from pipeline.tasks import run_chunk
from tests.conftest import make_config

SDOF = get_model("sdof")
#: the basin study on a coarse grid of initial states (x0, v0) at Omega = 0.7
COARSE = ["study=seed002_sdof_basins", "study.axes.x0.linspace=[-3.0,5.0,7]", "study.axes.v0.linspace=[-4.0,4.0,6]",
          "solver.transient_periods=400", "solver.kept_periods=32", "solver.max_period=8",
          "solver.steps_per_period=128", "chunk_points=21"]


def basins_of(tmp_path, *overrides):
    """Run the study chunk by chunk (no cluster) and its basin step; return the store and the rows."""
    cfg = make_config(tmp_path, *COARSE, *overrides)
    plan = make_plan(cfg)
    path = tmp_path / "store.zarr"
    plan = create_or_open(path, plan)
    for chunk in plan.grid.chunks():
        run_chunk(plan, str(path), chunk.id)
    out = tmp_path / "figures"
    out.mkdir()
    with xr.open_dataset(path, engine="zarr", chunks=None) as ds:
        made = basins_outputs(ds, plan, cfg.study.plots, out)
        ds = ds.load()
    assert [p.name for p in made] == ["basins.png", "basins.csv", "basins.md"]
    with open(out / "basins.csv") as f:
        rows = list(csv.DictReader(f))
    return ds, plan, rows


def test_linear_oscillator_has_a_single_basin(tmp_path):
    # b = 0: x'' + 2 xi x' + x = f_m + f_h Omega^2 cos(Omega tau), one attractor, the exact P1 orbit
    ds, plan, rows = basins_of(tmp_path, "model.params.b=0.0", "model.params.kappa=[0.0]")
    assert [(r["attractor"], r["period"], r["points"], float(r["fraction"])) for r in rows] == [("P1", "1", "42", 1.0)]
    xi, omega, f_m, f_h = 0.05, 0.7, 0.1, 0.1
    response = f_h * omega**2 / complex(1 - omega**2, 2 * xi * omega)  # x = f_m + Re(response e^{i Omega tau})
    exact = (f_m + response.real, -omega * response.imag)  # at tau = 2 pi n / Omega
    np.testing.assert_allclose([float(rows[0]["cycle x"]), float(rows[0]["cycle v"])], exact, atol=2e-6)  # basins.csv keeps 6 digits


def test_impacting_case_labels_agree_with_direct_long_integrations(tmp_path):
    ds, plan, rows = basins_of(tmp_path)
    labels = {r["attractor"]: (float(r["cycle x"]), float(r["cycle v"])) for r in rows}
    assert sorted(labels) == ["P1-a", "P1-b"]  # the impacting and the contact orbit coexist
    assert abs(labels["P1-a"][0] - labels["P1-b"][0]) > 0.3
    fractions = [float(r["fraction"]) for r in rows]
    assert abs(sum(fractions) - 1.0) < 1e-12 and min(fractions) > 0.2
    # each initial state, integrated 4x longer with twice the steps, ends at the cycle of its label
    x0, v0 = np.meshgrid(ds.x0.values, ds.v0.values, indexing="ij")
    starts = np.stack([x0.ravel(), v0.ravel()])
    long = integrate_lanes(SDOF, {**plan.params, "Omega": np.full(starts.shape[1], 0.7)},
                           RK4Settings(steps_per_period=256, transient_periods=1600, kept_periods=2), starts)
    final = long.poincare[:, -1, :]
    names = sorted(labels)
    nearest = np.argmin([np.abs(final - np.array(labels[n])).max(axis=1) for n in names], axis=0)
    assert np.abs(final - np.array([labels[names[i]] for i in nearest])).max() < 1e-3
    reached = [names[i] for i in nearest]
    period = ds.period.values.ravel()
    assert (period == 1).all()
    # the labels basins.csv reports, point by point, from the stored samples
    recomputed, attractors = identify_attractors(ds.poincare.values.reshape(42, 32, 2), period,
                                                 ds.x_max.values.reshape(42, 32), ds.x_min.values.reshape(42, 32))
    assert [attractors[i].label for i in recomputed] == reached
    assert 5 <= reached.count("P1-b") <= 37


def test_period_n_cycles_are_one_attractor_whatever_their_phase():
    a, b, c = [1.0, 0.0], [2.0, 0.5], [1.5, -0.5]
    cycle_ab = np.array([a, b] * 8)
    cycle_ba = np.array([b, a] * 8)
    other = np.array([a, c] * 8)
    fixed = np.array([a] * 16)
    noise = np.random.default_rng(0).normal(size=(16, 2))
    poincare = np.stack([cycle_ab, cycle_ba, other, cycle_ba + 1e-6, fixed, noise, np.full((16, 2), np.nan)])
    period = np.array([2, 2, 2, 2, 1, 0, -1])
    swing = np.ones((7, 16))
    labels, attractors = identify_attractors(poincare, period, swing, np.zeros((7, 16)), tolerance=1e-3)
    names = [attractors[i].label for i in labels]
    assert names == ["P2-a", "P2-a", "P2-b", "P2-a", "P1", "not periodic", "diverged"]
    assert [a.points for a in attractors] == [1, 3, 1, 1, 1]
    assert sum(a.points for a in attractors) == period.size
    # a cycle 10x the tolerance away is another attractor
    far = np.stack([cycle_ab, cycle_ab + 1e-2])
    labels, attractors = identify_attractors(far, np.array([2, 2]), np.ones((2, 16)), np.zeros((2, 16)), 1e-3)
    assert [a.label for a in attractors] == ["P2-a", "P2-b"]
