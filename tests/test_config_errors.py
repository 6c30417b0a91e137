"""Bad configs are refused before any work: one line naming the key, exit 2, nothing created."""

import contextlib
import os
import shutil
import socket
import subprocess
from pathlib import Path
from types import SimpleNamespace

import pytest

from pipeline.config import ConfigError, check_writable, store_path
from pipeline.plan import make_plan
from pipeline.run import prepare
from pipeline.store import create_or_open
from tests.conftest import cli_per_case, make_config, run_cli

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
    (["study.series=[{load_case:medium,damping:0.05,frequency:1.0}]"], "study.series[0].load_case", "light, heavy"),
    (["study.plots.poincare_points=[{load_case:heavy,damping:0.05,speed:1.0}]"],
     "study.plots.poincare_points[0].speed", "not a grid axis"),
    (["study.axes.frequency.linspace=[0.1,2.0,1000000000]"], "study.axes", "GiB free"),
    (["solver.transient_periods=-1"], "solver.transient_periods", ">= 0"),
    (["solver.divergence_bound=0"], "solver.divergence_bound", "> 0"),
    (["solver.max_period=0"], "solver.max_period", ">= 1"),
    (["solver.method=euler"], "solver.method", "rk4"),
    (["model.params.xi=abc"], "model.params.xi", "not a number"),
    (["model.params.b=nan"], "model.params.b = nan is out of range", "b >= 0"),
    (["study.axes.damping.values=[0.03,inf]"], "study.axes.damping.values[1] = inf", "xi >= 0"),
    (["+model.params.zeta=1"], "model.params.zeta", "allowed xi, Omega"),
    (["model.params.stiffness=triangle"], "model.params.stiffness", "fourier, rectangular"),
    (["model.params.psi=[0.1,0.2,0.3]"], "model.params.psi", "one phase per stiffness harmonic"),
    (["+model.initial_state.z=1"], "model.initial_state.z", "x, v"),
    (["study.axes.frequency.param=Omegaa"], "study.axes.frequency.param", "Omega"),
    (["study.axes.load_case.cases.light.force_ratio=-1"], "study.axes.load_case.cases.light.force_ratio", ">= 0"),
    (["study.axes.damping.values=[0.03,0.03]"], "study.axes.damping.values", "distinct"),
    (["chunk_points=0"], "chunk_points", ">= 1"),
    (["stage=bogus"], "stage", "all, run, plot"),
    (["executor=distributed"], "executor.address", ""),
    (["executor.n_workers=0"], "executor.n_workers", ">= 1"),
    (["+study.axes.backlash={param: b, valuez: [0.5, 1.0]}"], "study.axes.backlash.valuez", "not in 'AxisConfig'"),
    (["+study.axes.backlash=3"], "study.axes.backlash", "a mapping with param"),
    (["results_root=/etc/passwd/results"], "results_root", "not a writable directory"),
    (["+solver.kept_period=100"], "solver.kept_period is not a setting", "allowed method, steps_per_period"),
    (["+study.foo=1"], "study.foo is not a setting", "allowed name, description, reproduces, axes"),
    (["+foo=1"], "foo is not a setting", "allowed model, study, solver"),
    (["+study.continued.axes=frequency"], "study.continued.axes is not a setting", "did you mean study.continued.axis?"),
    (["+executor.nworkers=2"], "executor.nworkers is not a setting", "kind, address"),
    (["study.axes.frequency.linspace=[0.3,inf,10]"], "study.axes.frequency.linspace = [0.3, inf, 10.0]", "a finite start and stop"),
    (["study.axes.frequency.linspace=[0.3,2.0,inf]"], "study.axes.frequency.linspace = [0.3, 2.0, inf]", "count >= 1"),
    (["study.axes.damping.values=[0.03,1,1.0]"], "study.axes.damping.values", "distinct"),
    (["study=broken"], "broken.yaml, line 5", "while parsing a flow node"),
    (["executor.memory_limit=1MB"], "executor.memory_limit = '1MB'", "allowed at least"),
    (["executor.memory_limit=lots"], "executor.memory_limit = 'lots'", "a size like 4GB"),
    (["executor.worker_timeout=-1"], "executor.worker_timeout = -1.0", "> 0"),
    (["study.metrics=maybe"], "study.metrics", "not a valid bool"),
    (["executor.n_workers=100000", "chunk_points=900"], "chunk_points = 900 with 100000 concurrent task(s)",
     "fewer executor.n_workers"),
]


def _with_unwritable_studies(folder):
    # an extra config directory holds studies that cannot be written as overrides
    (folder / "conf" / "study").mkdir(parents=True)
    (folder / "conf" / "study" / "empty.yaml").write_text("# @package _global_\nstudy:\n  name: empty\n  axes: {}\n")
    (folder / "conf" / "study" / "broken.yaml").write_text("# @package _global_\nstudy:\n  name: broken\n  axes: {a: [1,\n")
    return folder


#: the cases also run as ``python -m pipeline`` processes: the exit code and the one line on stderr of
#: the real command (composition, parsing, schema, a path, an executor); every case runs in-process
#: through the command line's own preflight
CLI_CASES = {("model=nonexistent",), ("study=broken",), ("+foo=1",), ("solver.steps_per_period=abc",),
             ("results_root=/etc/passwd/results",), ("executor=distributed",)}


def _command(folder, overrides):
    conf = _with_unwritable_studies(folder) / "conf"
    return (f"results_root={folder / 'results'}", f"hydra.searchpath=[file://{conf}]", *overrides)


@pytest.fixture(scope="module")
def refusals(request, tmp_path_factory):
    """Each CLI case's run of the command line, all run at once: ``{tuple(overrides): (result, folder)}``."""
    return cli_per_case(request, tmp_path_factory, "test_bad_config_is_refused_by_the_command_line", _command)


def _assert_refused(returncode, stderr, folder, key, allowed):
    lines = stderr.strip().splitlines()
    assert returncode == 2, stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr
    assert key in lines[0] and allowed in lines[0], lines[0]
    assert not (folder / "results").exists()


@pytest.mark.parametrize("overrides, key, allowed", BAD, ids=[b[0][0][:40] for b in BAD])
def test_bad_config_is_refused_with_one_line(tmp_path, capsys, overrides, key, allowed):
    from pipeline.cli import preflight

    with pytest.raises(SystemExit) as exited:
        preflight(list(_command(tmp_path, overrides)))
    _assert_refused(exited.value.code, capsys.readouterr().err, tmp_path, key, allowed)


CLI_BAD = [case for case in BAD if tuple(case[0]) in CLI_CASES]


@pytest.mark.parametrize("overrides, key, allowed", CLI_BAD, ids=[b[0][0][:40] for b in CLI_BAD])
def test_bad_config_is_refused_by_the_command_line(refusals, overrides, key, allowed):
    result, folder = refusals[tuple(overrides)]
    _assert_refused(result.returncode, result.stderr, folder, key, allowed)


def test_a_step_beyond_rk4_stability_is_refused_before_any_work(tmp_path):
    cfg = make_config(tmp_path, "study=seed003_frequency_damping",
                      "model.params.k1=1.2e12", "model.params.k2=1.2e12")
    with pytest.raises(ConfigError, match=r"solver.steps_per_period = 256 is too small for model multi_clearance"
                                          r" at Omega = 0.05.*allowed steps_per_period >= \d+"):
        make_plan(cfg)


def assert_refused(result, *parts):
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert all(part in lines[0] for part in parts), lines[0]


def files_under(root):
    return sorted(p.relative_to(root) for p in root.rglob("*"))


@contextlib.contextmanager
def read_only(*directories):
    """Directories no one can create files in: root ignores permission bits, not the immutable flag."""
    as_root = os.geteuid() == 0
    for d in directories:
        subprocess.run(["chattr", "+i", str(d)], check=True) if as_root else d.chmod(0o555)
    try:
        yield
    finally:
        for d in directories:
            subprocess.run(["chattr", "-i", str(d)], check=True) if as_root else d.chmod(0o755)


def test_a_scheduler_without_workers_is_refused_before_any_work(tmp_path, dask_processes):
    address = dask_processes.address
    result = run_cli("study=quickstart", f"results_root={tmp_path / 'results'}", "executor=distributed",
                     f"executor.address={address}", "executor.worker_timeout=2", timeout=120)
    assert_refused(result, f"executor.address = '{address}' has no workers", "dask worker")
    assert not (tmp_path / "results").exists()


def test_an_address_without_a_scheduler_is_refused_before_any_work(tmp_path):
    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        address = "tcp://127.0.0.1:%d" % probe.getsockname()[1]
    result = run_cli("study=quickstart", f"results_root={tmp_path / 'results'}", "executor=distributed",
                     f"executor.address={address}", timeout=120)
    assert_refused(result, f"executor.address = '{address}'", "no dask scheduler answers")
    assert not (tmp_path / "results").exists()


def test_a_symlink_loop_in_results_root_is_refused(tmp_path):
    (tmp_path / "loop").symlink_to("loop")
    result = run_cli("study=quickstart", f"results_root={tmp_path / 'loop' / 'results'}")
    assert_refused(result, "results_root", "symlink loop")
    assert files_under(tmp_path) == [Path("loop")]


def test_a_read_only_store_is_refused_before_any_work(tmp_path):
    cfg = make_config(tmp_path, "study=quickstart")
    path = store_path(cfg)
    plan, _ = prepare(cfg)
    create_or_open(path, plan)
    before = files_under(tmp_path)
    with read_only(path.parent, path):
        result = run_cli("study=quickstart", f"results_root={tmp_path}", "stage=run")
    assert_refused(result, "results_root", "read-only")
    assert files_under(tmp_path) == before


def test_a_small_store_on_a_full_disk_is_sized_in_mib(tmp_path, monkeypatch):
    monkeypatch.setattr(shutil, "disk_usage", lambda path: SimpleNamespace(free=2**20))
    with pytest.raises(ConfigError, match=r"up to 3\.0 MiB but results_root has 1\.0 MiB free"):
        check_writable(tmp_path / "results", 3 * 2**20)
