"""Every shipped study config composes, validates and integrates in a reduced size."""

import dataclasses

import numpy as np
import pytest

from pipeline.cli import shipped_studies
from pipeline.plan import make_plan
from pipeline.tasks import compute_chunk
from tests.conftest import make_config

STUDIES = shipped_studies()


@pytest.mark.parametrize("study", STUDIES)
def test_shipped_study_runs_reduced(tmp_path, study):
    # the classification needs 1,000 kept periods (the 0-1 test), so the reduced run keeps only the
    # Lyapunov exponents of the studies that ask for analyses, over a short average
    reduced = (f"study={study}", "solver.kept_periods=8", "solver.max_period=4", "analysis.classify=false",
               "analysis.transient_periods=2", "analysis.averaging_periods=4", "analysis.renormalize_every=1",
               # a controlled point is captured when it stays for hold_periods within the 13 periods
               "study.control.hold_periods=2", "study.control.search_periods=200")
    # transient records (seed 004) keep the response from t = 0, their windows inside the 8 periods
    transient = make_config(tmp_path, *reduced).study.transient.outputs
    cfg = make_config(tmp_path, *reduced, *(("solver.transient_periods=0", "study.transient.periods=2",
                                             "study.transient.spectrum_after=0") if transient else
                                            ("solver.transient_periods=5",)))
    full = make_plan(cfg)
    for axis in cfg.study.axes.values():
        if axis.linspace is not None:
            axis.linspace = [axis.linspace[0], axis.linspace[1], 3]
        elif axis.values is not None:
            axis.values = axis.values[:2]
    plots = dataclasses.replace(cfg.study.plots, poincare_points=[], table_points=[])
    cfg = dataclasses.replace(cfg, study=dataclasses.replace(cfg.study, series=[], plots=plots))
    plan = make_plan(cfg)
    assert plan.grid.dims == full.grid.dims and plan.grid.size <= full.grid.size
    data, _ = compute_chunk(plan, 0)
    assert (data["status"] == 0).all() and np.isfinite(data["poincare"]).all()
    assert ("lyapunov" in data) == cfg.analysis.lyapunov
    if cfg.analysis.lyapunov:
        assert np.isfinite(data["lyapunov"]).all()
