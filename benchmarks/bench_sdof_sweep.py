"""One SDOF frequency sweep timed three ways, each on both cores of this machine.

The sweep: 2,000 points, Omega = linspace(0.05, 2, 2000), model defaults otherwise (xi 0.05,
b 1, f_m 0.1, f_h 0.1, kappa (0.2,)), 300 transient + 100 kept forcing periods, 256 RK4 steps per
period, initial state (0, 0).

1. scipy ``solve_ivp`` RK45 at rtol 1e-8, atol 1e-10, one point per call in a 2-process pool, on a
   subset of points spread over the sweep (full periods), extrapolated to the whole sweep as
   (summed per-point time) / 2 processes * (2000 / subset size).
2. A plain per-point numba loop (``per_point_numba.sweep``): scalar RK4, ``cos`` at every stage,
   points over numba's 2 threads.
3. The project's kernel: ``gearmodels.integrate_lanes`` on lane chunks in 2 threads (it is nogil).
   The single-threaded kernel is timed as well, for the 2.5 ns per lane-step target.

Compile time is excluded (everything is warmed up first); ways 2 and 3 report the best of
``--repeat`` runs. Costs are given as ns per RK4 step per lane: wall time over
points * periods * steps (for solve_ivp the same count, although its steps are its own). The
three ways are checked against each other on the Poincare x of the subset's periodic points.

Usage: PYTHONPATH=. python benchmarks/bench_sdof_sweep.py [--quick] [--repeat 2]
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numba
import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import per_point_numba  # noqa: E402

from gearmodels import RK4Settings, detect_period, get_model, integrate_lanes  # noqa: E402

WORKERS = 2
XI, B, F_M, F_H, KAPPA = 0.05, 1.0, 0.1, 0.1, 0.2
STEPS = 256
TARGET_IVP, TARGET_LOOP, TARGET_NS = 5000.0, 5.0, 2.5
# Poincare x agreement: the per-point loop takes the kernel's very steps (only rounding differs);
# RK45 at rtol 1e-8 differs by the error of RK4 at 256 steps per period, ~1e-5 where steps
# straddle the backlash kink (contact loss), where RK4 drops to low order
TOL_LOOP, TOL_IVP = 1e-9, 1e-4


def _ivp_rhs(t, y, omega):
    x, v = y
    k = 1.0 + KAPPA * math.cos(omega * t)
    elastic = x - B if x > B else (x + B if x < -B else 0.0)
    return [v, F_M + F_H * omega**2 * math.cos(omega * t) - 2.0 * XI * v - k * elastic]


def _ivp_point(job):
    omega, transient, kept = job
    ends = 2.0 * math.pi / omega * np.arange(transient + 1, transient + kept + 1)
    start = time.perf_counter()
    sol = solve_ivp(_ivp_rhs, (0.0, ends[-1]), [0.0, 0.0], method="RK45", rtol=1e-8, atol=1e-10,
                    t_eval=ends, args=(omega,))
    return time.perf_counter() - start, sol.y[0], sol.nfev


def _kernel_sweep(model, omega, settings, threads):
    chunks = np.array_split(np.arange(omega.size), max(threads, 1) * 4)

    def run(idx):
        return integrate_lanes(model, {"Omega": omega[idx]}, settings, np.zeros(2))

    with ThreadPoolExecutor(threads) as pool:
        parts = list(pool.map(run, chunks))
    return np.concatenate([r.poincare for r in parts]), np.concatenate(
        [r.x_max for r in parts]), np.concatenate([r.x_min for r in parts])


def _best(fn, repeat):
    best, out = math.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="400 points, 100 + 20 periods, 4 solve_ivp points")
    parser.add_argument("--repeat", type=int, default=2,
                        help="timed runs of ways 2 and 3 (best kept)")
    args = parser.parse_args()
    n_points, transient, kept, n_ivp = (400, 100, 20, 4) if args.quick else (2000, 300, 100, 12)
    omega = np.linspace(0.05, 2.0, n_points)
    lane_steps = n_points * (transient + kept) * STEPS
    numba.set_num_threads(WORKERS)
    model = get_model("sdof")
    settings = RK4Settings(steps_per_period=STEPS, transient_periods=transient, kept_periods=kept)
    subset = np.unique(np.linspace(0, n_points - 1, n_ivp).round().astype(int))

    print(f"sweep: {n_points} points x {transient} + {kept} periods x {STEPS} steps "
          f"= {lane_steps:.3g} lane-steps; {WORKERS} workers on {os.cpu_count()} cores")

    # 1. solve_ivp on the subset (spawned processes: numba's threads are not fork-safe)
    with ProcessPoolExecutor(WORKERS, mp_context=multiprocessing.get_context("spawn")) as pool:
        list(pool.map(_ivp_point, [(1.0, 1, 1)] * WORKERS))
        ivp = list(pool.map(_ivp_point, [(omega[i], transient, kept) for i in subset]))
    ivp_times = np.array([r[0] for r in ivp])
    ivp_x = np.array([r[1] for r in ivp])
    ivp_wall = ivp_times.sum() / WORKERS * n_points / subset.size

    # 2. per-point numba loop, warmed up on two points
    per_point_numba.sweep(omega[:2], XI, B, F_M, F_H, KAPPA, STEPS, 1, 1)
    loop_wall, (loop_poincare, _, _) = _best(
        lambda: per_point_numba.sweep(omega, XI, B, F_M, F_H, KAPPA, STEPS, transient, kept),
        args.repeat)

    # 3. the lane kernel, in 2 threads and in 1
    integrate_lanes(model, {"Omega": omega[:2]}, RK4Settings(transient_periods=1, kept_periods=1),
                    np.zeros(2))
    kernel_wall, (poincare, x_max, x_min) = _best(
        lambda: _kernel_sweep(model, omega, settings, WORKERS), args.repeat)
    single_wall, _ = _best(lambda: _kernel_sweep(model, omega, settings, 1), args.repeat)

    def ns(wall):
        return wall / lane_steps * 1e9

    print(f"\n{'way':44s} {'wall s':>10s} {'ns/lane-step':>13s} {'core-ns':>9s}")
    rows = [(f"1 solve_ivp RK45 (extrapolated from {subset.size} points)", ivp_wall, WORKERS),
            ("2 per-point numba loop, 2 threads", loop_wall, WORKERS),
            ("3 lane kernel, 2 threads", kernel_wall, WORKERS),
            ("3 lane kernel, 1 thread", single_wall, 1)]
    for name, wall, cores in rows:
        print(f"{name:44s} {wall:10.3f} {ns(wall):13.3f} {ns(wall) * cores:9.3f}")
    print(f"solve_ivp per point: mean {ivp_times.mean():.2f} s (min {ivp_times.min():.2f}, "
          f"max {ivp_times.max():.2f}), mean nfev {np.mean([r[2] for r in ivp]):.0f}")

    ratio_ivp, ratio_loop = ivp_wall / kernel_wall, loop_wall / kernel_wall
    print(f"\nsolve_ivp / kernel:      {ratio_ivp:10.0f}x  (target >= {TARGET_IVP:.0f}x: "
          f"{'met' if ratio_ivp >= TARGET_IVP else 'NOT met'})")
    print(f"per-point loop / kernel: {ratio_loop:10.1f}x  (target >= {TARGET_LOOP:.0f}x: "
          f"{'met' if ratio_loop >= TARGET_LOOP else 'NOT met'})")
    print(f"kernel single-threaded:  {ns(single_wall):10.3f} ns/lane-step (target <= {TARGET_NS} "
          f"ns: {'met' if ns(single_wall) <= TARGET_NS else 'NOT met'})")

    # agreement on the last kept Poincare x of the subset's periodic points
    period = detect_period(poincare[:, :, 0], x_max, x_min, max_period=8)
    print(f"\nagreement on Poincare x, last kept period (periodic points of the subset; "
          f"tolerances loop {TOL_LOOP:g}, solve_ivp {TOL_IVP:g}):")
    print(f"{'Omega':>7s} {'period':>6s} {'kernel x':>14s} {'|loop - kernel|':>16s} "
          f"{'|ivp - kernel|':>15s}")
    agree = True
    for j, i in enumerate(subset):
        x = poincare[i, -1, 0]
        d_loop = abs(loop_poincare[i, -1, 0] - x)
        d_ivp = abs(ivp_x[j, -1] - x)
        compared = period[i] > 0
        if compared:
            agree &= d_loop <= TOL_LOOP * max(1.0, abs(x)) and d_ivp <= TOL_IVP * max(1.0, abs(x))
        print(f"{omega[i]:7.3f} {period[i]:6d} {x:14.9f} {d_loop:16.2e} {d_ivp:15.2e}"
              + ("" if compared else "  (not periodic: not compared)"))
    print("the three ways agree" if agree else "DISAGREEMENT beyond tolerance")
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())
