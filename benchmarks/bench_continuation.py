"""The cost of a continuation run against a brute-force sweep of the same window.

The window is the study ``seed002_periodic_orbits``: SDOF, xi 0.05, f_m 0.1, f_h 0.4, kappa (0.3,),
b 1, Omega from 1.62 down to 1.44 (the P1 -> P2 -> P4 -> P8 cascade).

1. Continuation (``gearmodels.analysis.continuation.continue_orbits``): P1 from Omega = 1.62, branch
   switching at every period doubling up to P8, 256 event-located RK4 steps per period, one core.
   Reported: wall time, orbits on the branches, forcing periods integrated (state + variational
   equations, counted from the flows), and where it puts the doublings (to ~1e-8).
2. Brute force (``gearmodels.integrate_lanes``, one call, one core): the same window at the study's
   721 frequencies (step 2.5e-4) and at 7,201 (2.5e-5), 3,000 transient + 64 kept periods, 256
   steps, period detection as in the study. Reported: wall time and the doublings it resolves (the
   highest frequency showing P2, P4, P8: only to the grid step, and above the true doubling where
   the transient has not died out near a multiplier of -1).

Compile time is excluded (a warm-up of both first). Usage:
PYTHONPATH=. python benchmarks/bench_continuation.py
"""

from __future__ import annotations

import time

import numpy as np

from gearmodels.analysis import orbits
from gearmodels.analysis.continuation import ContinuationSettings, continue_orbits
from gearmodels.integrate import RK4Settings, integrate_lanes
from gearmodels.models import get_model
from gearmodels.analysis.periodicity import detect_period

MODEL = get_model("sdof")
PARAMS = {"xi": 0.05, "f_m": 0.1, "f_h": 0.4, "kappa": [0.3], "b": 1.0}
BOUNDS = (1.44, 1.62)


def continuation():
    periods = 0
    run = orbits.Flow.run

    def counted(self, y0, n_periods=1, variational=True):
        nonlocal periods
        periods += n_periods
        return run(self, y0, n_periods, variational)

    orbits.Flow.run = counted
    try:
        start = orbits.Flow(MODEL, {**PARAMS, "Omega": 1.62}, 256).run([0.1, 0.0], 300, variational=False).state
        began = time.perf_counter()
        result = continue_orbits(MODEL, PARAMS, "Omega", 1.62, start, 1, BOUNDS, -1.0,
                                 ContinuationSettings(step=0.01, max_step=0.02, max_period=8))
        seconds = time.perf_counter() - began
    finally:
        orbits.Flow.run = run
    points = sum(len(b.points) for b in result.branches)
    doublings = [b.point.parameter for b in result.bifurcations if b.kind == "period_doubling"]
    return seconds, points, periods - 300, doublings


def brute_force(n_points: int):
    omega = np.linspace(*BOUNDS, n_points)
    began = time.perf_counter()
    r = integrate_lanes(MODEL, {**PARAMS, "Omega": omega}, RK4Settings(transient_periods=3000, kept_periods=64),
                        np.array([0.1, 0.0]))
    seconds = time.perf_counter() - began
    period = detect_period(r.poincare[:, :, 0], r.x_max, r.x_min, max_period=16, rtol=1e-5)
    # the brute-force doubling into P2, P4, P8: the highest frequency showing that period
    transitions = [omega[period == p].max() if (period == p).any() else np.nan for p in (2, 4, 8)]
    return seconds, n_points * 3064, transitions


def main():
    continuation()
    brute_force(16)
    seconds, points, periods, doublings = continuation()
    print(f"continuation: {seconds:.2f} s, {points} orbits, {periods} forcing periods integrated; "
          f"doublings at {', '.join(f'{d:.8f}' for d in doublings)}")
    for n in (721, 7201):
        seconds, periods, transitions = brute_force(n)
        print(f"brute force, {n} frequencies: {seconds:.2f} s, {periods} forcing periods per lane-sweep; "
              f"highest frequency with P2, P4, P8: {', '.join(f'{t:.5f}' for t in transitions)}")


if __name__ == "__main__":
    main()
