"""Time the figure stage (``make_figures``) on a study's existing store, in one process and in parallel.

    PYTHONPATH=. python benchmarks/bench_figures.py seed002_sdof_backlash [--results-root results] [--repeat 1]

The study must have been run (``python -m pipeline study=<name> stage=run``); the figures are
redrawn into its ``figures/`` directory. The two ways are interleaved (serial, parallel, serial,
...) so that a change in the machine's load shows in both; every time, the median and the spread
are printed, and the time of each output drawn alone in this process (which of them dominate).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.figures import stage  # noqa: E402
from pipeline.cli import compose  # noqa: E402
from pipeline.config import apply_schema  # noqa: E402
from pipeline.run import prepare  # noqa: E402
from pipeline.store import create_or_open  # noqa: E402


def timed(function, *args, **kwargs) -> float:
    start = time.perf_counter()
    function(*args, **kwargs)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study")
    parser.add_argument("--results-root", default=str(ROOT / "results"))
    parser.add_argument("--repeat", type=int, default=1, help="serial / parallel pairs")
    parser.add_argument("--processes", type=int, default=os.cpu_count() or 1, help="of the parallel way")
    args = parser.parse_args()

    cfg = apply_schema(compose([f"study={args.study}", f"results_root={args.results_root}", "stage=plot"]))
    plan, path = prepare(cfg)
    plan = create_or_open(path, plan)
    out = path.parent / "figures"
    out.mkdir(exist_ok=True)  # a store of stage=run has none yet
    grid = " x ".join(f"{a.name} {len(a)}" for a in plan.grid.axes)
    print(f"{args.study}: {grid} = {plan.grid.size:,} points, {plan.solver.kept_periods} kept periods "
          f"({plan.grid.size * plan.solver.kept_periods:,} Poincare samples); "
          f"make_figures' own choice: {stage.figure_processes(plan, cfg.study.plots)} process(es) "
          f"(estimated {stage.drawing_seconds(plan, cfg.study.plots):.1f} s in one)")

    for name in stage._OUTPUTS:
        start = time.perf_counter()
        made = stage._draw(path, plan, cfg.study.plots, out, [name])
        if made:
            print(f"  {name:<22} {time.perf_counter() - start:7.2f} s  {', '.join(p.name for p in made)}")

    serial, parallel = [], []
    for _ in range(args.repeat):
        serial.append(timed(stage.make_figures, path, plan, cfg.study.plots, processes=1))
        parallel.append(timed(stage.make_figures, path, plan, cfg.study.plots, processes=args.processes))
    for way, times in (("serial", serial), (f"{args.processes} processes", parallel)):
        print(f"make_figures, {way:<12}: median {statistics.median(times):7.2f} s, "
              f"range {min(times):.2f}-{max(times):.2f} s over {len(times)}")
    ratios = [s / p for s, p in zip(serial, parallel)]
    print(f"serial / parallel: median {statistics.median(ratios):.2f}x, range {min(ratios):.2f}-{max(ratios):.2f}x")


if __name__ == "__main__":  # the parallel way spawns processes that import this file
    main()
