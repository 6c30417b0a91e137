"""The step size against every model's fastest mode: declared rates and the check before any work."""

import re

import numpy as np
import pytest
import zarr
from conftest import run_cli

from gearmodels.models import get_model
from gearmodels.models.base import Model

# the issue's reproduction: at Omega = 0.001, 256 steps per forcing period are 2.4 steps per
# natural period of the contact mode, beyond RK4's stability limit
LOW_FREQUENCY = ("study=quickstart", "progress=false", "study.axes.frequency.linspace=[0.001,0.05,20]",
                 "study.axes.damping.values=[0.05]", "study.series=[]")


def test_low_frequencies_are_refused_before_any_work_and_the_suggested_steps_run_bounded(tmp_path):
    refused = run_cli(*LOW_FREQUENCY, f"results_root={tmp_path}")
    assert refused.returncode == 2, refused.stdout + refused.stderr
    lines = refused.stderr.strip().splitlines()
    assert len(lines) == 1, refused.stderr
    assert re.match(r"error: solver.steps_per_period = 256 is too small for model sdof at Omega = 0.001 "
                    r"\(grid point load_case=light, damping=0.05, frequency=0.001\).*"
                    r"allowed steps_per_period >= \d+", lines[0]), lines[0]
    assert not (tmp_path / "quickstart").exists()

    safe = int(re.search(r"allowed steps_per_period >= (\d+)", lines[0]).group(1))
    done = run_cli(*LOW_FREQUENCY, f"results_root={tmp_path}", f"solver.steps_per_period={safe}",
                   "solver.transient_periods=50", "stage=run")
    assert done.returncode == 0, done.stdout + done.stderr
    store = zarr.open_group(tmp_path / "quickstart" / "store.zarr", mode="r")
    assert store["status"][:].size == 40
    assert (store["status"][:] == 0).all()
    assert (store["period"][:] == 1).all()


def test_one_step_fewer_than_suggested_is_refused(tmp_path):
    refused = run_cli(*LOW_FREQUENCY, f"results_root={tmp_path}", "solver.steps_per_period=6572")
    assert refused.returncode == 2
    assert "allowed steps_per_period >= 6573" in refused.stderr


def test_a_model_without_fastest_rate_is_refused_naming_it():
    sdof = get_model("sdof")
    with pytest.raises(TypeError, match="model 'no_rate' does not declare fastest_rate"):
        Model(name="no_rate", description="", source="", states=sdof.states, params=sdof.params,
              rhs=sdof.rhs, constant_rows=sdof.constant_rows, constants=sdof.constants,
              table_rows=sdof.table_rows, tables=sdof.tables, switching_phases=sdof.switching_phases)


def _position_states(model):
    # states come as (position, rate) pairs in every model
    return range(0, len(model.states), 2)


def jacobian_rate(model, lanes, n_phases=97):
    """Largest |eigenvalue| of ``model.jacobian`` per lane, over phases of the mesh cycle (uniform and
    both sides of every switch) and every combination of positions inside and beyond each clearance."""
    n_lanes = lanes[model.frequency].size
    switches = model.switching_phases(lanes)
    switches = np.where(np.isfinite(switches), switches, 0.0)
    phase = np.concatenate([np.repeat(np.linspace(0.0, 1.0, n_phases, endpoint=False)[:, None], n_lanes, axis=1),
                            np.mod(switches - 1e-8, 1.0), np.mod(switches + 1e-8, 1.0)])
    tables = model.coefficients(lanes, phase)  # (n_tv, P, L)
    constants = model.kernel_constants(lanes)
    positions = list(_position_states(model))
    n = len(model.states)
    rate = np.zeros(n_lanes)
    for lane in range(n_lanes):
        p = tuple(float(v) for v in constants[:, lane])
        for i in range(phase.shape[0]):
            c = tuple(float(v) for v in tables[:, i, lane])
            # 0 is inside every clearance, 50 beyond every one of the test lanes (on either side)
            for sides in np.ndindex(*(3,) * len(positions)):
                y = np.zeros(n)
                y[positions] = np.array([0.0, 50.0, -50.0])[list(sides)]
                jac = np.array(model.jacobian(tuple(y), p, c)).reshape(n, n)
                rate[lane] = max(rate[lane], np.abs(np.linalg.eigvals(jac)).max())
    return rate


LANES = {
    "sdof": {"xi": np.array([0.02, 0.05, 0.05, 1.5, 0.05]), "Omega": np.array([0.3, 1.0, 1.0, 1.0, 2.0]),
             "stiffness": np.array(["fourier", "fourier", "rectangular", "fourier", "rectangular"], dtype=object),
             "kappa": np.array([[0.2], [0.3, 0.2], [0.2], [0.2], [0.2]], dtype=object),
             "stiffness_ratio": np.array([1.5, 1.5, 1.8, 1.5, 0.6]), "backlash_alpha": 0.2},
    "friction_sdof": {"xi": np.array([0.02, 0.05, 0.02, 1.2]), "Omega": np.array([0.5, 1.5, 2.5, 1.0]),
                      "friction": np.array(["buckingham", "buckingham", "none", "buckingham"], dtype=object),
                      "teeth_pinion": np.array([30.0, 20.0, 30.0, 30.0])},
    "multi_clearance": {"xi": np.array([0.03, 0.09, 0.03, 1.5]), "k1": np.array([1.2e9, 1.2e9, 1.2e12, 1.2e9]),
                        "kappa": np.array([[0.2], [0.2], [0.3, 0.1], [0.2]], dtype=object)},
}
LANES["sdof_contact_damping"] = LANES["sdof"]


# every model's bound is checked by tests/test_model_contract.py; these lanes (stiff supports,
# heavy damping, rectangular waves) also check that the shipped models' bounds are tight
@pytest.mark.parametrize("name", sorted(LANES))
def test_declared_fastest_rate_bounds_the_jacobian_eigenvalues(name):
    model = get_model(name)
    lanes = model.lane_arrays(LANES[name])
    declared = model.fastest_rate(lanes)
    numerical = jacobian_rate(model, lanes)
    assert np.all(declared >= numerical * (1.0 - 1e-9)), (declared, numerical)
    assert np.all(declared <= 2.0 * numerical), (declared, numerical)
