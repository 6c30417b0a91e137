"""Cost of the tangent dynamics: the tangent lane kernel (state + n_state tangent vectors, QR every
period) against the plain state kernel, in ns per RK4 step per lane, one thread.

    PYTHONPATH=. python benchmarks/bench_tangent.py      # about a minute

Both run the same lanes, steps and periods through their public entry points
(``integrate_lanes`` with 1 kept period, ``lyapunov_spectrum`` averaging over the rest), so table
set-up is included in both. Compilation is excluded (warm-up calls first); best of three runs.
"""

import time

import numpy as np

from gearmodels import RK4Settings, get_model, integrate_lanes
from gearmodels.analysis.lyapunov import LyapunovSettings, lyapunov_spectrum

CASES = {
    # seed003_sdof_frequency's light load, Omega over its non-periodic band
    "sdof": ({"xi": 0.05, "f_h": 0.2, "f_m": 0.1, "kappa": (0.2,)}, 0.85, 1.75, 2048, 800),
    # seed 003's light load at xi = 0.03 (stiff supports: Omega from 0.5 for 256 steps)
    "multi_clearance": ({"xi": 0.03, "force_ratio": 0.5, "f_h": 0.2}, 0.5, 1.5, 512, 300),
}
STEPS = 256


def best_of(run, repeats=3):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    print(f"{'model':16s} {'lanes':>6s} {'periods':>8s} {'state ns':>9s} {'tangent ns':>11s} {'ratio':>6s}")
    for name, (params, low, high, n_lanes, periods) in CASES.items():
        model = get_model(name)
        lanes = {**params, "Omega": np.linspace(low, high, n_lanes)}
        y0 = np.zeros(len(model.states))
        state = RK4Settings(steps_per_period=STEPS, transient_periods=periods - 1, kept_periods=1)
        tangent = LyapunovSettings(steps_per_period=STEPS, transient_periods=1, averaging_periods=periods - 1)
        warm = {**params, "Omega": np.array([low, high])}
        integrate_lanes(model, warm, RK4Settings(steps_per_period=STEPS, transient_periods=1, kept_periods=1), y0)
        lyapunov_spectrum(model, warm, LyapunovSettings(steps_per_period=STEPS, transient_periods=1,
                                                        averaging_periods=1), y0)
        lane_steps = n_lanes * periods * STEPS
        t_state = best_of(lambda: integrate_lanes(model, lanes, state, y0)) / lane_steps * 1e9
        t_tangent = best_of(lambda: lyapunov_spectrum(model, lanes, tangent, y0)) / lane_steps * 1e9
        print(f"{name:16s} {n_lanes:6d} {periods:8d} {t_state:9.2f} {t_tangent:11.2f} {t_tangent / t_state:6.1f}")


if __name__ == "__main__":
    main()
