"""OGY control of seed002_ogy_control's orbit from many initial states, timed three ways in one
process (one core).

The problem: the SDOF pair at Omega = 1.44 (xi 0.05, f_m 0.1, f_h 0.4, kappa (0.3,), b 1), its
period-1 UPO held by perturbing f_m by at most 0.01 within a capture radius of 0.05, 256 RK4 steps
per period, ``--points`` initial states on x0 in [-1.5, 1.5] (v0 = 0), ``--periods`` forcing periods.

1. The project's way: :func:`gearmodels.analysis.control.control_lanes`, every point a lane of one
   kernel call per period (the law evaluated for all lanes at once between calls).
2. A plain per-point loop: the same function one point at a time, on ``--loop-points`` points,
   extrapolated to all points.
3. scipy ``solve_ivp`` RK45 (rtol 1e-10, atol 1e-12), one call per point and period with the
   period's f_m, on ``--ivp-points`` points, extrapolated. The law is the one found on the kernel's
   map: the RK45 trajectory's own orbit lies about 1e-6 away, so it is held near, not on, the
   kernel's orbit, with a perturbation that settles at a small constant instead of decaying.

Reported: wall time, microseconds per point-period, points captured, and the largest final
distance from the kernel's orbit and final |perturbation| of the captured points.

Usage: PYTHONPATH=. python benchmarks/bench_control.py [--points 256] [--periods 1500]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from gearmodels import RK4Settings, get_model
from gearmodels.analysis.control import LaneMap, control_lanes, control_law, control_map, find_orbit

MODEL = get_model("sdof")
PARAMS = {"xi": 0.05, "f_m": 0.1, "f_h": 0.4, "kappa": [0.3], "b": 1.0, "Omega": 1.44}
STEPS, RADIUS, DP_MAX, HOLD = 256, 0.05, 0.01, 100


def ivp_period(states: np.ndarray, f_m: np.ndarray) -> np.ndarray:
    """One forcing period of every column of ``states`` by RK45, each with its own f_m."""
    omega, xi, b, f_h, kappa = PARAMS["Omega"], PARAMS["xi"], PARAMS["b"], PARAMS["f_h"], PARAMS["kappa"][0]

    def rhs(t, y, mean):
        x, v = y
        elastic = x - b if x > b else (x + b if x < -b else 0.0)
        return [v, mean + f_h * omega**2 * math.cos(omega * t) - 2.0 * xi * v - (1.0 + kappa * math.cos(omega * t)) * elastic]

    ends = np.empty_like(states)
    for lane in range(states.shape[1]):
        sol = solve_ivp(rhs, (0.0, 2.0 * math.pi / omega), states[:, lane], args=(f_m[lane],), rtol=1e-10, atol=1e-12)
        ends[:, lane] = sol.y[:, -1]
    return ends


def report(name: str, seconds: float, points: int, periods: int, summary: dict) -> None:
    held = summary["captured"] == 1
    distance = summary["final_distance"][held].max() if held.any() else float("nan")
    final_dp = np.nanmax(summary["final_perturbation"][held]) if held.any() else float("nan")
    print(f"{name:<34} {seconds:9.2f} s {seconds / points / periods * 1e6:9.1f} us/point-period "
          f"captured {held.sum():>4}/{held.size:<4} final distance {distance:.2e}  final |dp| {final_dp:.2e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=256)
    parser.add_argument("--periods", type=int, default=1500)
    parser.add_argument("--loop-points", type=int, default=16)
    parser.add_argument("--ivp-points", type=int, default=4)
    args = parser.parse_args()
    lane_map = LaneMap(MODEL, PARAMS, "f_m", STEPS, 1e3)
    orbit = find_orbit(lane_map, np.array([0.1, 0.0]), 1, search_periods=1000)
    law = control_law(orbit.orbit, orbit.jacobians, orbit.sensitivity, RADIUS, DP_MAX)
    print(f"orbit {orbit.orbit[0]}, multipliers {orbit.multipliers}, gain {law.gain}")
    start = np.vstack([np.linspace(-1.5, 1.5, args.points), np.zeros(args.points)])
    settings = RK4Settings(steps_per_period=STEPS, transient_periods=0, kept_periods=args.periods,
                           divergence_bound=1e3)

    def lanes(columns):
        return control_lanes(MODEL, MODEL.with_lanes(PARAMS, columns.shape[1]), settings, columns, law, "f_m", HOLD)[1]

    lanes(start[:, :2])  # compile
    began = time.perf_counter()
    run = lanes(start)
    report("kernel, all points as lanes", time.perf_counter() - began, args.points, args.periods, run.summary)
    picked = np.linspace(0, args.points - 1, args.loop_points).astype(int)
    began = time.perf_counter()
    single = [lanes(start[:, [p]]).summary for p in picked]
    seconds = (time.perf_counter() - began) * args.points / args.loop_points
    summary = {k: np.concatenate([s[k] for s in single]) for k in single[0]}
    report(f"per-point loop ({args.loop_points} pts, extrap.)", seconds, args.points, args.periods, summary)
    for name in ("captured", "capture_period"):
        assert np.array_equal(summary[name], run.summary[name][picked]), name  # the same lanes, the same code
    picked = np.linspace(0, args.points - 1, args.ivp_points).astype(int)
    began = time.perf_counter()
    ivp = control_map(ivp_period, law, PARAMS["f_m"], start[:, picked], args.periods, HOLD)
    seconds = (time.perf_counter() - began) * args.points / args.ivp_points
    report(f"solve_ivp RK45 ({args.ivp_points} pts, extrap.)", seconds, args.points, args.periods, ivp.summary)


if __name__ == "__main__":
    main()
