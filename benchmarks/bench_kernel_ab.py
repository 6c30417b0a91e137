"""A/B speed of the state and the tangent kernels of sdof and multi_clearance (issue 9: unchanged
within 3 %).

    python benchmarks/bench_kernel_ab.py --a 3c51bb9 --b .            # about 6 min at 7 repeats
    python benchmarks/bench_kernel_ab.py --a main --b HEAD --repeats 9

``--a`` and ``--b``: a git revision (checked out into a temporary worktree, removed afterwards) or
a source tree. Every measurement is a fresh ``python`` with ``PYTHONPATH=<tree>`` that imports the
public entry points (wherever the tree keeps them), makes one small warm-up call so that
compilation (or loading numba's cache) is excluded, then times :data:`CALLS` calls of one kernel
and reports the fastest. Measurements are interleaved per repeat and case, A B in even repeats and
B A in odd ones, so a drift of the machine's speed (this VM drifts by up to 1.5x over minutes)
falls on both sides alike; the per-pair ratios B/A then cancel most of it.

Reported per kernel and model: median time of A and of B, the ratio of the medians, the ratio of
the fastest measurements (the least disturbed on a shared machine), the median and the min-max of
the per-pair ratios, and the verdict on the 3 % bound: within, slower/faster by x % (exit status
1), or inconclusive where the middle half of the pair ratios is wider than 6 % (exit status 2).
Each side's result checksum is compared too: a difference is flagged (a reordered sum changes
it; other work would make the timings incomparable).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from contextlib import ExitStack

from _trees import Sources  # benchmarks/, first on sys.path when the script runs

BOUND = 0.03
CALLS = 3  # timed calls per measurement, the fastest kept
#: kernel, model -> lane parameters, Omega range, lanes, periods: about 0.5 s per call on this VM
#: (measured 2.7 / 2.7 / 8.8 / 85 ns per lane-step), so 1.5 s of kernel time per measurement
CASES = {
    # seed003_sdof_frequency's light load over its non-periodic band (as benchmarks/bench_tangent.py)
    ("state", "sdof"): ({"xi": 0.05, "f_h": 0.2, "f_m": 0.1, "kappa": [0.2]}, 0.85, 1.75, 512, 2000),
    ("tangent", "sdof"): ({"xi": 0.05, "f_h": 0.2, "f_m": 0.1, "kappa": [0.2]}, 0.85, 1.75, 512, 900),
    # seed 003's light load at xi = 0.03 (stiff supports: Omega from 0.5 for 256 steps)
    ("state", "multi_clearance"): ({"xi": 0.03, "force_ratio": 0.5, "f_h": 0.2}, 0.5, 1.5, 512, 550),
    ("tangent", "multi_clearance"): ({"xi": 0.03, "force_ratio": 0.5, "f_h": 0.2}, 0.5, 1.5, 512, 56),
}
STEPS = 256

#: run in the measured tree; argv: kernel, model, case as JSON, calls
SNIPPET = r"""
import importlib, json, sys, time
import numpy as np

def find(name, *modules):
    for module in ("gearmodels",) + modules:
        try:
            found = getattr(importlib.import_module(module), name, None)
        except ImportError:
            continue
        if found is not None:
            return found
    raise ImportError(f"{name} in none of gearmodels, {', '.join(modules)}")

kernel, model_name, (params, low, high, lanes, periods), calls = sys.argv[1], sys.argv[2], json.loads(sys.argv[3]), int(sys.argv[4])
steps = %(steps)d
model = find("get_model", "gearmodels.models")(model_name)
y0 = np.zeros(len(model.states))
warm = {**params, "Omega": np.array([low, high])}
lanes_params = {**params, "Omega": np.linspace(low, high, lanes)}
if kernel == "state":
    integrate_lanes = find("integrate_lanes", "gearmodels.integrate")
    settings = find("RK4Settings", "gearmodels.settings", "gearmodels.integrate")
    integrate_lanes(model, warm, settings(steps_per_period=steps, transient_periods=1, kept_periods=1), y0)
    timed = settings(steps_per_period=steps, transient_periods=periods - 1, kept_periods=1)
    run = lambda: integrate_lanes(model, lanes_params, timed, y0).poincare
else:
    where = ("gearmodels.analysis.lyapunov", "gearmodels.lyapunov")
    spectrum, settings = find("lyapunov_spectrum", *where), find("LyapunovSettings", *where)
    spectrum(model, warm, settings(steps_per_period=steps, transient_periods=1, averaging_periods=1), y0)
    timed = settings(steps_per_period=steps, transient_periods=1, averaging_periods=periods - 1)
    run = lambda: spectrum(model, lanes_params, timed, y0).exponents
best = float("inf")
for _ in range(calls):
    start = time.perf_counter()
    result = run()
    best = min(best, time.perf_counter() - start)
print(json.dumps({"seconds": best, "checksum": float(np.nansum(np.asarray(result, dtype=float)))}))
""" % {"steps": STEPS}


def measure(tree, kernel: str, model: str) -> dict:
    # one thread: the kernels are single-threaded, and the other core is left to the machine's other load
    env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, "-c", SNIPPET, kernel, model, json.dumps(CASES[kernel, model]), str(CALLS)],
                          env=env, capture_output=True, text=True)
    if done.returncode:
        raise RuntimeError(f"{kernel} kernel of {model} in {tree} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def summary(a: list[float], b: list[float]) -> tuple[str, str]:
    """The table's columns for one case and its verdict: 'within', 'outside' or 'inconclusive'."""
    pairs = [y / x for x, y in zip(a, b)]
    ratio = statistics.median(pairs)
    quartiles = statistics.quantiles(pairs, n=4)
    change, spread = ratio - 1.0, quartiles[2] - quartiles[0]
    # the middle half of the pair ratios must be narrower than the band the bound allows
    if spread > 2 * BOUND:
        verdict, text = "inconclusive", (f"inconclusive: middle half of the pair ratios {quartiles[0]:.3f}-"
                                         f"{quartiles[2]:.3f}, wider than 2 x 3 %; rerun on a quiet machine")
    elif abs(change) <= BOUND:
        verdict, text = "within", "within 3 %"
    else:
        verdict, text = "outside", f"{'slower' if change > 0 else 'faster'} by {abs(change):.1%}"
    line = (f"{statistics.median(a):7.3f} {statistics.median(b):7.3f} {statistics.median(b) / statistics.median(a):7.3f}"
            f" {min(b) / min(a):7.3f} {ratio:7.3f} {min(pairs):6.3f}-{max(pairs):5.3f}  {text}")
    return line, verdict


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--a", required=True, help="git revision or source tree (the baseline)")
    parser.add_argument("--b", required=True, help="git revision or source tree")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    if args.repeats < 5:
        parser.error("--repeats: at least 5 (issue 9)")
    with ExitStack() as stack:
        sources = Sources(stack)
        (tree_a, name_a), (tree_b, name_b) = sources.tree(args.a), sources.tree(args.b)
        print(f"A {name_a}\nB {name_b}")
        print(f"load average at the start {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores: other processes share "
              "this machine, so these figures hold only as far as their spread says", flush=True)
        for kernel, model in CASES:  # compile (or load the cache) outside the timings
            measure(tree_a, kernel, model), measure(tree_b, kernel, model)
        times = {case: ([], []) for case in CASES}
        checksums = {case: set() for case in CASES}
        began = time.perf_counter()
        for repeat in range(args.repeats):
            for case in CASES:
                order = (0, 1) if repeat % 2 == 0 else (1, 0)
                for side in order:
                    result = measure((tree_a, tree_b)[side], *case)
                    times[case][side].append(result["seconds"])
                    checksums[case].add((side, result["checksum"]))
            print(f"  repeat {repeat + 1}/{args.repeats} done", flush=True)
    print(f"load average at the end {os.getloadavg()[0]:.2f}; {time.perf_counter() - began:.0f} s of measurements")
    print(f"{'kernel':8s} {'model':16s} {'lanes x periods':>16s} {'A s':>7s} {'B s':>7s} {'B/A':>7s} {'best':>7s} "
          f"{'pairs':>7s} {'min-max':>11s}  verdict ({args.repeats} interleaved repeats, fastest of {CALLS} calls each)")
    verdicts = set()
    for (kernel, model), (a, b) in times.items():
        _, _, _, lanes, periods = CASES[kernel, model]
        line, verdict = summary(a, b)
        verdicts.add(verdict)
        same = len({c for _, c in checksums[kernel, model]}) == 1
        print(f"{kernel:8s} {model:16s} {f'{lanes} x {periods}':>16s} {line}"
              + ("" if same else "  [A and B results differ]"))
    print("A s, B s: medians; B/A: their ratio; best: ratio of the fastest measurements; pairs: median of the "
          "per-repeat ratios B/A (the verdict's figure), min-max: their spread")
    return 1 if "outside" in verdicts else 2 if "inconclusive" in verdicts else 0


if __name__ == "__main__":
    sys.exit(main())
