"""Adaptive refinement (study.refine) against a uniform grid at its finest spacing, same solver settings.

For each study: a coarse base grid refined level by level down to ``min_spacing``, and the uniform
grid at that spacing, both run as the pipeline runs them (LocalCluster, stage=run) from fresh
stores. Reported: integrated points and wall time of both; every change of the detected period
(or motion type) that the uniform grid finds, whether the refinement finds it and how far from
the uniform grid's place, by the length of the runs of equal period it separates (a change between
runs at least one base spacing long on both sides is alone in its base interval, which bisection
cannot miss; narrower windows and flicker between coexisting attractors can be); for seed002_periodic_orbits the located doublings against the
continuation's (README, "Seed 002 Table 2"), at the study's transient and at twice it.

    python benchmarks/bench_refine.py [study ...]        # default: both studies
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pipeline.cli import compose  # noqa: E402
from pipeline.config import apply_schema  # noqa: E402
from pipeline.refine import LEVEL_COORD, refined_union  # noqa: E402
from pipeline.run import run_study  # noqa: E402

#: the continuation's period doublings of seed002_periodic_orbits (from the Floquet multipliers)
DOUBLINGS = (1.573598, 1.464932, 1.458063)

CASES = {
    # 226 base points every 8e-4, five levels: 2.5e-5, the spacing of 7,201 uniform points
    "seed002_periodic_orbits": dict(span=(1.44, 1.62), base=226, levels=5, criteria=["period"],
                                    extra=["study.continuation.parameter=null"]),
    # 51 base points every 0.04, seven levels: 3.125e-4, the spacing of 6,401 uniform points
    "seed002_sdof_lyapunov": dict(span=(0.5, 2.5), base=51, levels=7, criteria=["period"],
                                  extra=["study.plots.table_points=[]", "study.plots.poincare_points=[]"]),
}


def config(root: Path, study: str, count: int, *extra: str):
    lo, hi = CASES[study]["span"]
    return apply_schema(compose([f"study={study}", f"results_root={root}", "stage=run", "progress=false",
                                 "executor.dashboard_address=null", f"study.axes.frequency.linspace=[{lo},{hi},{count}]",
                                 *CASES[study]["extra"], *extra]))


def timed_run(cfg) -> tuple[Path, float]:
    began = time.perf_counter()
    path = run_study(cfg)
    return path, time.perf_counter() - began


def classes(ds: xr.Dataset, criteria: list[str]) -> np.ndarray:
    return np.stack([ds[name].values.astype(np.int64) for name in criteria], axis=-1)


def changes(values: np.ndarray, of: np.ndarray) -> np.ndarray:
    """The midpoints of the intervals between neighbours whose classes differ."""
    at = np.flatnonzero((of[1:] != of[:-1]).any(axis=-1))
    return (values[at] + values[at + 1]) / 2


def run_lengths(of: np.ndarray) -> np.ndarray:
    """Per change of class along the axis, the shorter of the two runs of equal classes it separates."""
    at = np.flatnonzero((of[1:] != of[:-1]).any(axis=-1))
    edges = np.concatenate([[-1], at, [len(of) - 1]])
    lengths = np.diff(edges)
    return np.minimum(lengths[:-1], lengths[1:])


def compare(study: str, root: Path, *extra: str) -> dict:
    case = CASES[study]
    lo, hi = case["span"]
    finest = (hi - lo) / (case["base"] - 1) / 2 ** case["levels"]
    uniform_count = (case["base"] - 1) * 2 ** case["levels"] + 1
    refine = ["study.refine.axis=frequency", f"study.refine.max_level={case['levels']}",
              f"study.refine.criteria=[{','.join(case['criteria'])}]", "study.refine.max_points=100000"]
    refined_path, refined_seconds = timed_run(config(root / "refined", study, case["base"], *refine, *extra))
    uniform_path, uniform_seconds = timed_run(config(root / "uniform", study, uniform_count, *extra))
    union = refined_union(refined_path).load()
    uniform = xr.open_zarr(uniform_path).load()
    found = changes(union.frequency.values, classes(union, case["criteria"]))
    expected = changes(uniform.frequency.values, classes(uniform, case["criteria"]))
    base = union.frequency.values[union[LEVEL_COORD].values == 0]
    base_classes = classes(union, case["criteria"])[union[LEVEL_COORD].values == 0]
    distance = np.array([np.abs(found - c).min() if found.size else np.inf for c in expected])
    runs = run_lengths(classes(uniform, case["criteria"]))
    interval = np.searchsorted(base, expected) - 1
    told_apart = (base_classes[interval] != base_classes[interval + 1]).any(axis=-1)
    result = dict(study=study, finest=finest, refined_points=union.sizes["frequency"], uniform_points=uniform_count,
                  refined_seconds=refined_seconds, uniform_seconds=uniform_seconds, expected=expected.size,
                  found=int((distance <= finest * (1 + 1e-6)).sum()), exact=int((distance < 1e-9).sum()),
                  missed_agreeing_ends=int(((distance > finest * (1 + 1e-6)) & ~told_apart).sum()),
                  missed_differing_ends=int(((distance > finest * (1 + 1e-6)) & told_apart).sum()),
                  runs={k: (int((runs >= k).sum()), int(((runs >= k) & (distance < 1e-9)).sum()))
                        for k in sorted({2 ** case["levels"], 2 ** case["levels"] // 4, 8, 2, 1}, reverse=True)},
                  found_changes=found)
    return result


def report(r: dict) -> None:
    print(f"\n{r['study']}: finest spacing {r['finest']:.4g}")
    print(f"  refined: {r['refined_points']:,} points, {r['refined_seconds']:.1f} s;  uniform: {r['uniform_points']:,} "
          f"points, {r['uniform_seconds']:.1f} s;  {r['uniform_points'] / r['refined_points']:.1f}x fewer points, "
          f"{r['uniform_seconds'] / r['refined_seconds']:.1f}x less time")
    print(f"  changes of the uniform grid: {r['expected']}; found within min_spacing: {r['found']} ({r['exact']} at the "
          f"same pair of points); missed inside a base interval whose ends agree: {r['missed_agreeing_ends']}, "
          f"whose ends differ: {r['missed_differing_ends']}")
    for k, (total, found) in r["runs"].items():
        print(f"  changes between runs of >= {k} uniform point(s) on both sides: {total}, found at the same pair of "
              f"points: {found}")


def doublings(r: dict) -> list[float]:
    """The located changes nearest to each of the continuation's doublings, and how late they are."""
    return [float(r["found_changes"][np.abs(r["found_changes"] - d).argmin()]) for d in DOUBLINGS]


def periods_reached(root: Path, omega: float, *extra: str) -> dict[int, int]:
    """How many of 41 initial states x in [-2, 2] (v = 0) end on each detected period at ``omega``."""
    cfg = config(root, "seed002_periodic_orbits", 1, "+study.axes.x0={param: initial.x, linspace: [-2, 2, 41]}",
                 f"study.axes.frequency.linspace=[{omega},{omega},1]", *extra)
    periods, counts = np.unique(xr.open_zarr(run_study(cfg)).period.values, return_counts=True)
    return dict(zip(periods.tolist(), counts.tolist()))


def first_doubling_seen(root: Path, *extra: str) -> float:
    """Where a uniform grid of 61 points over [1.573, 1.5745] sees the period-2 -> period-1 change."""
    cfg = config(root, "seed002_periodic_orbits", 61, "study.axes.frequency.linspace=[1.573,1.5745,61]", *extra)
    ds = xr.open_zarr(run_study(cfg)).load()
    return float(changes(ds.frequency.values, ds.period.values[:, None])[-1])


if __name__ == "__main__":
    studies = sys.argv[1:] or list(CASES)
    with tempfile.TemporaryDirectory() as tmp:
        for study in studies:
            r = compare(study, Path(tmp) / study)
            report(r)
            if study == "seed002_periodic_orbits":
                transient = 3000
                longer = compare(study, Path(tmp) / f"{study}-longer", f"solver.transient_periods={2 * transient}")
                report(longer)
                for d, a, b in zip(DOUBLINGS, doublings(r), doublings(longer)):
                    print(f"  doubling {d:.6f}: located {a:.6f} ({a - d:+.2e}) after {transient} transient periods, "
                          f"{b:.6f} ({b - d:+.2e}) after {2 * transient}")
                for transient, steps in ((3000, 256), (12000, 256), (3000, 512), (3000, 1024)):
                    seen = first_doubling_seen(Path(tmp) / f"zoom-{transient}-{steps}", f"solver.transient_periods={transient}",
                                               f"solver.steps_per_period={steps}")
                    print(f"  P2 -> P1 seen at {seen:.6f} ({seen - DOUBLINGS[0]:+.2e}) with {transient} transient periods, "
                          f"{steps} steps per period")
                # between the continuation's first doubling and the sweep's change, P2 is stable beside P1
                omega = 1.5737
                print(f"  at Omega = {omega}, periods reached from 41 initial states (12,000 transient periods, 512 "
                      f"steps): {periods_reached(Path(tmp) / 'coexisting', omega, 'solver.transient_periods=12000', 'solver.steps_per_period=512')}")
