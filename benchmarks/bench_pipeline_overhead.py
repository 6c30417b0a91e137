"""Pipeline overhead and memory against the bare kernel, on this machine's cores.

Runs the SDOF frequency study through ``python -m pipeline`` (the real CLI, against a Dask
LocalCluster started here so that worker memory can be read afterwards) at two grid sizes, 10x
apart, and integrates the same chunks with the bare kernel in as many threads as workers.

Reported:
* fixed cost: a one-chunk study end to end (imports, cluster start, warm-cache compilation,
  store creation, figures), once with a fresh LocalCluster and once against the running one;
* growing cost: pipeline wall time minus the fixed part, against the bare kernel time on the same
  points and against the integration time the run's own tasks report; and the marginal cost
  between the two sizes (target: overhead <= 10 % of the kernel time);
* peak RSS of every worker and of the client at both sizes (target: within 10 % of each other).

The study uses the default solver settings (256 steps, 300 transient + 100 kept periods), so
the store holds what a real study stores per unit of integration. This VM's speed drifts between
phases, so the bare kernel is timed before and after the large pipeline run and averaged.

Usage: python benchmarks/bench_pipeline_overhead.py [--points 500000] [--transient 300] [--kept 100]
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


from pipeline.cli import compose  # noqa: E402
from pipeline.config import ExecutorConfig, apply_schema  # noqa: E402
from pipeline.executor import open_client  # noqa: E402
from pipeline.plan import make_plan  # noqa: E402
from pipeline.tasks import compute_chunk  # noqa: E402


def study_overrides(points: int, transient: int, kept: int, root: Path, chunk_points: int) -> list[str]:
    n_freq = points // 10  # 2 load cases x 5 damping ratios x n_freq frequencies
    return [
        "study=seed003_sdof_frequency", f"study.name=bench{points}", f"results_root={root}",
        "study.axes.damping.values=[0.03,0.05,0.07,0.09,0.11]", f"study.axes.frequency.linspace=[0.05,2.0,{n_freq}]",
        "study.series=[]", f"solver.transient_periods={transient}", f"solver.kept_periods={kept}",
        "solver.max_period=8", f"chunk_points={chunk_points}", "progress=false",
    ]


def run_pipeline(overrides: list[str]) -> tuple[float, float, float]:
    """Wall time [s], the client's peak RSS [MiB] (sampled every 50 ms) and the integration
    seconds summed over the tasks (from the run's own log) of one CLI run."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "pipeline", *overrides], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    watched = psutil.Process(proc.pid)
    peak = 0
    while proc.poll() is None:
        try:
            peak = max(peak, watched.memory_info().rss)
        except psutil.NoSuchProcess:
            break
        time.sleep(0.05)
    wall = time.perf_counter() - start
    out = proc.stdout.read()
    if proc.returncode:
        raise RuntimeError(f"pipeline failed:\n{out}")
    found = re.search(r"integration ([0-9.]+) s", out)
    return wall, peak / 2**20, float(found.group(1)) if found else 0.0


def worker_peak_rss() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def bare_kernel_seconds(points: int, transient: int, kept: int, chunk_points: int, threads: int) -> float:
    """The same chunks through the kernel and period detection only: no Dask, no store."""
    cfg = apply_schema(compose(study_overrides(points, transient, kept, Path("/tmp"), chunk_points)))
    plan = make_plan(cfg)
    compute_chunk(plan, 0)  # warm the compiled kernel
    start = time.perf_counter()
    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(lambda cid: compute_chunk(plan, cid)[0]["period"].sum(), range(plan.grid.n_chunks)))
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=500_000)
    parser.add_argument("--transient", type=int, default=300)
    parser.add_argument("--kept", type=int, default=100)
    parser.add_argument("--chunk-points", type=int, default=4096)
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    args = parser.parse_args()

    root = Path(tempfile.mkdtemp(prefix="bench-pipeline-"))
    try:
        tiny = study_overrides(10, 2, 32, root, 10) + ["study.axes.load_case.cases={light:{force_ratio:0.5}}",
                                                   "study.axes.damping.values=[0.05]"]
        run_pipeline(tiny + ["study.name=warmup"])  # fills numba's cache for the workers
        fixed_local = run_pipeline(tiny + ["study.name=fixed_local"])[0]
        print(f"fixed part, fresh LocalCluster:  {fixed_local:6.1f} s  (target <= 10 s)")

        results = {}
        for points in (args.points // 10, args.points):
            # a fresh cluster per size, made as the pipeline makes its own, so worker peaks are per run
            with open_client(ExecutorConfig(n_workers=args.workers, dashboard_address=None)) as client:
                remote = ["executor=distributed", f"executor.address={client.scheduler.address}"]
                fixed_remote, _, _ = run_pipeline(tiny + remote + [f"study.name=fixed{points}"])
                if points == args.points:
                    kernel_before = bare_kernel_seconds(points, args.transient, args.kept, args.chunk_points, args.workers)
                wall, client_rss, integration = run_pipeline(
                    study_overrides(points, args.transient, args.kept, root, args.chunk_points) + remote)
                workers = sorted(client.run(worker_peak_rss).values())
            results[points] = (wall, fixed_remote, client_rss, workers, integration)
            print(f"{points:>9,d} points: pipeline {wall:6.1f} s (fixed part against the running cluster "
                  f"{fixed_remote:4.1f} s), client peak RSS {client_rss:6.0f} MiB, worker peak RSS "
                  + ", ".join(f"{w:.0f}" for w in workers) + " MiB")

        kernel_after = bare_kernel_seconds(args.points, args.transient, args.kept, args.chunk_points, args.workers)
        kernel = 0.5 * (kernel_before + kernel_after)
        wall, fixed_remote, _, _, integration = results[args.points]
        growing = wall - fixed_remote
        steps = args.points * (args.transient + args.kept) * 256
        print(f"bare kernel, {args.workers} threads: {kernel_before:6.1f} s before, {kernel_after:6.1f} s after "
              f"({kernel * args.workers / steps * 1e9:.2f} ns per lane-step per core)")
        in_run = integration / args.workers
        for name, reference in (("the bare kernel", kernel), ("the integration inside the same run", in_run)):
            overhead = (growing - reference) / reference
            print(f"growing part {growing:6.1f} s against {name} ({reference:.1f} s): overhead {100 * overhead:+.1f} % "
                  f"(target <= 10 %) -> {'met' if overhead <= 0.10 else 'NOT met'}")
        small, large = results[args.points // 10], results[args.points]
        # marginal cost between the two sizes: what grows with the work, with any per-figure or
        # per-run cost that does not grow cancelled out
        extra_wall = large[0] - small[0]
        extra_integration = (large[4] - small[4]) / args.workers
        marginal = (extra_wall - extra_integration) / extra_integration
        print(f"marginal cost of the 10x larger grid: wall +{extra_wall:.1f} s, integration +{extra_integration:.1f} s "
              f"per worker: overhead {100 * marginal:+.1f} % (target <= 10 %) -> {'met' if marginal <= 0.10 else 'NOT met'}")
        client_growth = large[2] / small[2] - 1
        worker_growth = max(large[3]) / max(small[3]) - 1
        print(f"peak RSS growth for a 10x grid: client {100 * client_growth:+.1f} %, worker {100 * worker_growth:+.1f} % "
              f"(target within 10 %) -> {'met' if max(client_growth, worker_growth) <= 0.10 else 'NOT met'}")
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
