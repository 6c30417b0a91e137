import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from pipeline.cli import CONF_DIR, register_configs
from pipeline.config import apply_schema

ROOT = Path(__file__).resolve().parent.parent

#: a small study on the quickstart grid: 2 x 3 x 10 points in 6 chunks
TINY = ["study.axes.frequency.linspace=[0.6,1.8,10]", "solver.transient_periods=400",
        "solver.kept_periods=16", "solver.max_period=4", "chunk_points=10", "progress=false",
        "executor.n_workers=1", "executor.dashboard_address=null"]


def make_config(tmp_path, *overrides):
    """The validated Config that `python -m pipeline <overrides>` would run, rooted in tmp_path."""
    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"results_root={tmp_path}", *overrides])
    return apply_schema(cfg)


def run_cli(*args, cwd=None, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "pipeline", *args], capture_output=True, text=True,
                          cwd=cwd or ROOT, env=env, timeout=timeout)


@pytest.fixture
def tiny(tmp_path):
    return lambda *extra: make_config(tmp_path, *TINY, *extra)
