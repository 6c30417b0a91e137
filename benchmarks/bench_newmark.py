"""The Newmark and the RK4 lane kernels on the same lanes, in ns per step per lane (single thread).

Two cases, each 256 lanes (Omega = linspace(0.3, 2, 256)), 256 steps per forcing period, 20
periods, compile time excluded, best of ``--repeat`` interleaved runs: ``sdof`` at its defaults,
and ``multi_clearance`` at its defaults (supports 1.2e9 N/m, where RK4 passes its step check at
256 steps). It measures the price of an implicit step; where Newmark is worth it (stiff supports)
RK4 needs many more steps per period instead (docs/models.md, "Newmark solver").

Usage: PYTHONPATH=. python benchmarks/bench_newmark.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gearmodels.integrate import RK4Settings, integrate_lanes
from gearmodels.models import get_model
from gearmodels.solvers import NewmarkSettings, integrate_newmark

LANES, STEPS, PERIODS = 256, 256, 20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    repeat = parser.parse_args().repeat
    params = dict(Omega=np.linspace(0.3, 2.0, LANES))
    for name in ("sdof", "multi_clearance"):
        model = get_model(name)
        initial = np.zeros(len(model.states))
        runs = {"rk4": (integrate_lanes, RK4Settings), "newmark": (integrate_newmark, NewmarkSettings)}
        best = dict.fromkeys(runs, np.inf)
        for attempt in range(repeat + 1):  # the first round compiles
            for solver, (integrate, settings) in runs.items():
                start = time.perf_counter()
                integrate(model, params, settings(steps_per_period=STEPS, transient_periods=PERIODS - 2,
                                                  kept_periods=2), initial)
                if attempt:
                    best[solver] = min(best[solver], time.perf_counter() - start)
        per_step = {s: 1e9 * t / (LANES * STEPS * PERIODS) for s, t in best.items()}
        print(f"{name}: rk4 {per_step['rk4']:.1f} ns, newmark {per_step['newmark']:.1f} ns per step per lane "
              f"({per_step['newmark'] / per_step['rk4']:.1f}x)")


if __name__ == "__main__":
    main()
