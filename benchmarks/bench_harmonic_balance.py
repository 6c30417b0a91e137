"""Harmonic balance (AFT) against shooting on the same branches: time per branch and accuracy.

1. The impacting primary resonance of ``seed002_sdof_hysteresis`` (SDOF, xi 0.05, f_m 0.1, f_h 0.1,
   kappa (0.2,), b 1), P1 continued from Omega = 0.5 up to 1.0 through its two folds (ds 0.02 up to
   0.05): shooting (``continue_orbits``, 256 event-located RK4 steps) and harmonic balance
   (``continue_harmonic_balance``) with H = 8 ... 64 harmonics on 8 H samples. Reported: wall time,
   points, the folds' distance from shooting's.
2. The cascade of ``seed002_periodic_orbits`` (f_h 0.4, kappa (0.3,)), P1 from Omega = 1.62 down to
   1.44 with branch switching up to P8: the doublings' distance from shooting's and the wall time.
3. The impacting orbit at Omega = 0.7 (case 1) by harmonic balance with H = 4 ... 256 harmonics
   (32 H samples) against shooting with 2048 steps: the error of the state at phase 0 and the
   fitted rate in H.

The numba kernels are compiled by a warm-up first. BLAS runs single-threaded (set before numpy is
imported): the solves are small, and threads only contend for the shared cores. Usage:
PYTHONPATH=. python benchmarks/bench_harmonic_balance.py
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import time  # noqa: E402

import numpy as np  # noqa: E402

from gearmodels.analysis.continuation import ContinuationSettings, continue_orbits  # noqa: E402
from gearmodels.analysis.harmonic_balance import (HarmonicBalanceSettings, balanced_orbit,  # noqa: E402
                                                  continue_harmonic_balance)
from gearmodels.analysis.orbits import Flow, shoot  # noqa: E402
from gearmodels.models import get_model  # noqa: E402

MODEL = get_model("sdof")
RESONANCE = {"xi": 0.05, "f_m": 0.1, "f_h": 0.1, "kappa": [0.2], "b": 1.0}
CASCADE = {"xi": 0.05, "f_m": 0.1, "f_h": 0.4, "kappa": [0.3], "b": 1.0}


def timed(method, *args, **kwargs):
    began = time.perf_counter()
    result = method(*args, **kwargs)
    return result, time.perf_counter() - began


def located(result, kind):
    return [(b.period, b.point.parameter) for b in result.bifurcations if b.kind == kind]


def compare(name, cases, kind, reference, shooting_seconds, n_points):
    print(f"\n{name}: shooting {shooting_seconds:.1f} s, {n_points} orbits; {kind} at "
          + ", ".join(f"P{p} {lam:.8f}" for p, lam in reference))
    print("| method | harmonics (Omega/1) | samples | wall time (s) | orbits | largest difference from shooting |")
    print("| --- | --- | --- | --- | --- | --- |")
    print(f"| shooting | - | - | {shooting_seconds:.1f} | {n_points} | - |")
    for (harmonics, samples), (result, seconds) in cases.items():
        found = located(result, kind)
        same = [p for p, _ in found] == [p for p, _ in reference]
        difference = (f"{np.abs(np.subtract([l for _, l in found], [l for _, l in reference])).max():.1e}" if same
                      else f"different {kind}s: {found}")
        points = sum(len(b.points) for b in result.branches)
        print(f"| harmonic balance | {harmonics} | {samples} | {seconds:.1f} | {points} | {difference} |")


def main():
    warm = Flow(MODEL, {**RESONANCE, "Omega": 0.5}).run([1.1, 0.0], 5)
    balanced_orbit(MODEL, {**RESONANCE, "Omega": 0.5}, warm.state, balance=HarmonicBalanceSettings(4, 32))

    start = Flow(MODEL, {**RESONANCE, "Omega": 0.5}).run([1.1, 0.0], 300, variational=False).state
    settings = ContinuationSettings(step=0.02, max_step=0.05, max_period=1)
    shooting, seconds = timed(continue_orbits, MODEL, RESONANCE, "Omega", 0.5, start, bounds=(0.5, 1.0),
                              settings=settings)
    cases = {(h, 8 * h): timed(continue_harmonic_balance, MODEL, RESONANCE, "Omega", 0.5, start, bounds=(0.5, 1.0),
                               settings=settings, balance=HarmonicBalanceSettings(h, 8 * h)) for h in (8, 16, 32, 64)}
    compare("1. impacting resonance (seed002_sdof_hysteresis, xi 0.05)", cases, "fold", located(shooting, "fold"),
            seconds, len(shooting.branches[0].points))

    start = Flow(MODEL, {**CASCADE, "Omega": 1.62}).run([0.1, 0.0], 300, variational=False).state
    settings = ContinuationSettings(step=0.01, max_step=0.02, max_period=8)
    shooting, seconds = timed(continue_orbits, MODEL, CASCADE, "Omega", 1.62, start, bounds=(1.44, 1.62),
                              direction=-1, settings=settings)
    cases = {(h, 8 * h): timed(continue_harmonic_balance, MODEL, CASCADE, "Omega", 1.62, start, bounds=(1.44, 1.62),
                               direction=-1, settings=settings, balance=HarmonicBalanceSettings(h, 8 * h))
             for h in (32, 64)}
    compare("2. period-doubling cascade (seed002_periodic_orbits), P1 to P8", cases, "period_doubling",
            located(shooting, "period_doubling"), seconds, sum(len(b.points) for b in shooting.branches))

    omega = 0.7
    resonance = continue_orbits(MODEL, RESONANCE, "Omega", 0.5,
                                Flow(MODEL, {**RESONANCE, "Omega": 0.5}).run([1.1, 0.0], 300, variational=False).state,
                                bounds=(0.5, 1.0), settings=ContinuationSettings(step=0.02, max_step=0.05, max_period=1))
    near = min((p for p in resonance.branches[0].points if p.n_events and p.stable),
               key=lambda p: abs(p.parameter - omega))
    exact = shoot(Flow(MODEL, {**RESONANCE, "Omega": omega}, 2048), near.state).state
    harmonics = np.array([4, 8, 16, 32, 64, 128, 256])
    print(f"\n3. impacting orbit at Omega = {omega} (2 impacts per period): max |y_HB(0) - y_shooting(0)|")
    print("| harmonics | samples | error | seconds |")
    print("| --- | --- | --- | --- |")
    errors = []
    for h in harmonics:
        orbit, seconds = timed(balanced_orbit, MODEL, {**RESONANCE, "Omega": omega}, exact,
                               balance=HarmonicBalanceSettings(int(h), int(32 * h)))
        errors.append(np.abs(orbit.point.state - exact).max())
        print(f"| {h} | {32 * h} | {errors[-1]:.2e} | {seconds:.3f} |")
    rate = -np.polyfit(np.log(harmonics[1:6]), np.log(errors[1:6]), 1)[0]
    print(f"fitted rate over H = 8 ... 128: error ~ H^-{rate:.2f}")


if __name__ == "__main__":
    main()
