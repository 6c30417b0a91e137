"""The command line behaves as a Hydra app."""

import yaml

from pipeline.cli import shipped_configs
from tests.conftest import run_cli


def test_help_lists_the_config_groups_and_options():
    result = run_cli("--help")
    assert result.returncode == 0
    for group in ("model", "solver", "executor", "study"):
        options = ", ".join(shipped_configs(group))
        assert f"{group}: {options}" in result.stdout


def test_cfg_job_prints_the_composed_config_with_the_model_defaults(tmp_path):
    result = run_cli("--cfg", "job", "study=seed003_sdof_frequency", "model.params.b=0.5", f"results_root={tmp_path}")
    assert result.returncode == 0, result.stderr
    cfg = yaml.safe_load(result.stdout)
    assert cfg["study"]["name"] == "seed003_sdof_frequency"
    assert cfg["study"]["axes"]["damping"]["values"] == [0.03, 0.05, 0.07, 0.09]
    assert cfg["model"]["params"]["b"] == 0.5 and cfg["model"]["params"]["contact_ratio"] == 1.6
    assert not any(tmp_path.iterdir())
