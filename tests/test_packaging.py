"""A wheel of the project, installed into a fresh venv, runs studies from an unrelated directory."""

import os
import shutil
import subprocess
import sys

import numpy as np
import xarray as xr

from pipeline.store import done_mask
from tests.conftest import ROOT, TINY

#: a study of the user's own, in a folder of the user's own (one load case, the quickstart's physics)
USER_STUDY = """\
# @package _global_
study:
  name: mine
  axes:
    damping: {param: xi, values: [0.04, 0.06]}
    frequency: {param: Omega, linspace: [0.6, 1.8, 5]}
model:
  params: {force_ratio: 2.0}
"""


def build_and_install(tmp_path):
    """The wheel of a copy of the source tree (an in-tree build would leave build/ in the repo),
    installed into a venv that sees the system's packages for its dependencies only."""
    source = tmp_path / "source"
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    for name in ("conf", "gearmodels", "pipeline"):
        shutil.copytree(ROOT / name, source / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                    "-w", str(tmp_path / "wheel"), str(source)], check=True, capture_output=True)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)], check=True)
    # the system's pip, run by the venv's interpreter, installs into the venv (beside, not over, the
    # system's editable install of the same version)
    subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--no-deps", "--ignore-installed",
                    *(tmp_path / "wheel").glob("*.whl")], check=True, capture_output=True)
    return venv


def test_the_wheel_runs_studies_from_an_unrelated_directory(tmp_path):
    venv = build_and_install(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}

    def run(*command):
        return subprocess.run(command, cwd=elsewhere, env=env, capture_output=True, text=True, timeout=300)

    # the system's site-packages hold an editable install of this project: the venv must not use it
    where = run(str(venv / "bin" / "python"), "-c", "import pipeline, gearmodels; "
                "print(pipeline.__file__); print(gearmodels.__file__)")
    assert where.returncode == 0, where.stderr
    assert all(line.startswith(str(venv)) for line in where.stdout.split()), where.stdout

    shown = run(str(venv / "bin" / "gearsweep"), "--help")
    assert shown.returncode == 0, shown.stderr
    assert "study: quickstart, seed000_friction_backlash" in shown.stdout

    results = tmp_path / "results"
    ran = run(str(venv / "bin" / "gearsweep"), *TINY, f"results_root={results}")
    assert ran.returncode == 0, ran.stderr
    (tmp_path / "my_confs" / "study").mkdir(parents=True)
    (tmp_path / "my_confs" / "study" / "mine.yaml").write_text(USER_STUDY)
    ran = run(str(venv / "bin" / "python"), "-m", "pipeline", f"hydra.searchpath=[file://{tmp_path / 'my_confs'}]",
              "study=mine", *TINY[1:], f"results_root={results}")
    assert ran.returncode == 0, ran.stderr

    for name, sizes in (("quickstart", {"load_case": 2, "damping": 3, "frequency": 10}),
                        ("mine", {"damping": 2, "frequency": 5})):
        store = results / name / "store.zarr"
        assert done_mask(store).all()
        with xr.open_zarr(store) as ds:
            assert {d: ds.sizes[d] for d in sizes} == sizes
            assert (ds.status.values == 0).all() and np.isfinite(ds.poincare.values).all()
        assert (results / name / "figures" / "bifurcation.png").exists()
    assert not any(elsewhere.iterdir())
