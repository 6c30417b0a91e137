"""Bad configs are refused before any work: one line naming the key, exit 2, nothing created."""

import pytest

from tests.conftest import run_cli

BAD = [
    (["model.params.xi=-0.1"], "model.params.xi", "xi >= 0"),
    (["study.axes.damping.values=[0.03,-0.05]"], "study.axes.damping.values[1]", "xi >= 0"),
    (["study.axes.frequency.linspace=[0,2,10]"], "study.axes.frequency.linspace point[0]", "Omega > 0"),
    (["model.params.Omega=-1"], "model.params.Omega", "Omega > 0"),
    (["model.params.contact_ratio=2.0"], "model.params.contact_ratio", "[1, 2)"),
    (["model=nonexistent"], "model/nonexistent", "sdof"),
    (["model.name=nonexistent"], "model.name", "sdof"),
    (["study=empty"], "study.axes", "at least one axis"),
    (["study.axes.frequency.linspace=[0.5,2,0]"], "study.axes.frequency.linspace", "count >= 1"),
    (["solver.steps_per_period=4"], "solver.steps_per_period", ">= 8"),
    (["solver.steps_per_period=abc"], "solver.steps_per_period", "Integer"),
    (["solver.no_such_setting=3"], "solver.no_such_setting", ""),
    (["study.name=../escape"], "study.name", "no path separators"),
    (["model.params.kappa=[0.6,0.5]"], "model.params.kappa", "sum(kappa) < 1"),
    (["solver.kept_periods=10"], "solver.kept_periods", ">= 32"),
    (["study.series=[{load_case:heavy,damping:0.05,frequency:7.0}]"], "study.series[0].frequency", "outside the sweep"),
]


@pytest.mark.parametrize("overrides, key, allowed", BAD, ids=[b[0][0][:40] for b in BAD])
def test_bad_config_is_refused_with_one_line(tmp_path, overrides, key, allowed):
    # an extra config directory holds studies that cannot be written as overrides
    (tmp_path / "conf" / "study").mkdir(parents=True)
    (tmp_path / "conf" / "study" / "empty.yaml").write_text("# @package _global_\nstudy:\n  name: empty\n  axes: {}\n")
    result = run_cli(f"results_root={tmp_path / 'results'}", f"hydra.searchpath=[file://{tmp_path / 'conf'}]", *overrides)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert key in lines[0] and allowed in lines[0], lines[0]
    assert not (tmp_path / "results").exists()
