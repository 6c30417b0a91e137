"""Does every shipped study give the same store as a reference revision? (issue 9's check)

    python benchmarks/check_equivalence.py --reference 3c51bb9 --candidate .
    python benchmarks/check_equivalence.py --reference 3c51bb9 --candidate . --out /work/wt/equiv-ref-3c51bb9
    python benchmarks/check_equivalence.py --reference /work/wt/equiv-ref-3c51bb9 --candidate HEAD
    python benchmarks/check_equivalence.py ... --studies quickstart,seed000_lyapunov

``--reference`` and ``--candidate`` are each a git revision (checked out with ``git worktree add
--detach`` into a temporary directory, removed afterwards; two arguments naming the same commit
share one checkout), a source tree used as it is, or (reference only) a directory of stores an
earlier ``--out`` kept. Every study of :data:`REDUCED` runs at its reduced size in a fresh
``python -m pipeline`` with ``PYTHONPATH=<tree>`` (stage=run, then stage=continuation where the
study continues orbits), on one local Dask worker: the numbers do not depend on the worker count,
and on a shared 2-core machine one worker leaves a core to the rest.

Each pair of stores (and of ``continuation/branches.nc``) is compared in two steps:

1. **bitwise**: ``xarray.testing.assert_identical`` with the volatile attrs dropped
   (:data:`VOLATILE_ATTRS`: what differs between two runs of one commit);
2. otherwise the issue's **fallback**: ``status``, ``period`` and ``motion`` identical; where the
   kind of point agrees, at every point with a detected period the records over time (Poincare
   samples, ``x_max``, ``x_min``, local maxima; the series at series points) within
   :data:`PERIODIC_ATOL` and the per-point analyses (Lyapunov exponents) within
   :data:`ANALYSIS_ATOL`; at every other non-diverged ("chaotic": chaotic, quasi-periodic or of a
   period beyond ``max_period``) point the attractor statistics of each record (mean, std, 10 % and
   90 % quantiles per state) within :data:`STAT_Z` standard errors estimated by batch means, and the
   Lyapunov exponents within their finite-time error (:data:`LYAPUNOV_SE`). Continued orbits: the
   same branches, periods, stability and bifurcations; parameter, Poincare points and multipliers
   within :data:`ORBIT_ATOL`. A failed criterion says at how many points and by how much.

One line per study: ``bitwise``, ``periodic within 1e-12, chaotic by statistics (n points)`` or
``DIFFERS (...)``; exit status 1 if any differs. Attrs that differ but are not volatile (the config
text after a schema change, say) are a difference too; ``--ignore-attrs`` names those to drop
after checking that they are the only difference.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
from contextlib import ExitStack
from pathlib import Path

import numpy as np
import xarray as xr

from _trees import Sources  # benchmarks/, first on sys.path when the script runs

#: per study, the overrides that cut it to a few seconds while keeping its kinds of points (periodic,
#: not periodic, diverged where the full study has them) and every stage that writes to the store:
#: fewer grid values over the same ranges (grid values the tables name are kept where cheap), fewer
#: Lyapunov averaging periods; kept_periods stays >= 1000 where the motion is classified (the 0-1
#: test needs it)
REDUCED: dict[str, list[str]] = {
    "quickstart": ["study.axes.frequency.linspace=[0.3,2.0,30]"],
    "seed000_friction_backlash": ["study.axes.frequency.linspace=[0.5,2.5,41]", "solver.transient_periods=300",
                                  "solver.kept_periods=200"],
    "seed000_lyapunov": ["study.axes.frequency.linspace=[1.06,1.11,6]", "analysis.averaging_periods=1000",
                         "analysis.transient_periods=100"],
    "seed002_periodic_orbits": ["study.axes.frequency.linspace=[1.44,1.62,37]", "solver.transient_periods=1000",
                                "study.continuation.max_points=60"],
    "seed002_sdof_backlash": ["study.axes.backlash.linspace=[0.1,1.5,8]", "study.axes.frequency.linspace=[0.5,2.5,21]",
                              "analysis.averaging_periods=200", "analysis.transient_periods=50"],
    "seed002_sdof_basins": ["study.axes.x0.linspace=[-3.0,5.0,21]", "study.axes.v0.linspace=[-4.0,4.0,21]"],
    "seed002_sdof_hysteresis": ["study.axes.frequency.linspace=[0.4,1.6,61]"],
    "seed002_sdof_lyapunov": ["study.axes.frequency.linspace=[0.5,2.5,41]", "analysis.averaging_periods=300",
                              "analysis.transient_periods=50"],
    "seed003_backlash": ["study.axes.damping.values=[0.03,0.07,0.11]", "study.axes.backlash.linspace=[0.0,2.0,21]"],
    "seed003_backlash_zoom": ["study.axes.backlash.linspace=[0.05,0.65,61]", "solver.transient_periods=300",
                              "solver.kept_periods=200"],
    "seed003_bearing_clearance": ["study.axes.damping.values=[0.03,0.09]",
                                  "study.axes.bearing.linspace=[0.0,1.0,21]"],
    "seed003_frequency_damping": ["study.axes.damping.values=[0.03,0.09]",
                                  "study.axes.frequency.linspace=[0.05,2.0,40]"],
    "seed003_heavy_zoom": ["study.axes.frequency.linspace=[0.64,0.95,32]", "solver.transient_periods=300",
                           "solver.kept_periods=200"],
    "seed003_light_zoom": ["study.axes.frequency.linspace=[0.44,0.70,27]", "solver.transient_periods=300",
                           "solver.kept_periods=200"],
    "seed003_sdof_frequency": ["study.axes.damping.values=[0.03,0.09]",
                               "study.axes.frequency.linspace=[0.05,2.0,40]"],
}
#: studies with an orbit continuation (a stage of its own, written beside the store)
CONTINUED = {"seed002_periodic_orbits"}
#: the same for every run: one worker, no progress bar
COMMON = ["stage=run", "progress=false", "executor.n_workers=1"]

#: attrs that differ between two runs of one commit (found by running it twice): when and by which
#: checkout and libraries a store was made, and the continuation's wall time
VOLATILE_ATTRS = ("created", "git_commit", "versions", "project_version", "wall_seconds")
#: Poincare samples (and the other per-cycle records and the series) at periodic points: the issue's bound
PERIODIC_ATOL = 1e-12
#: Lyapunov exponents and 0-1 K at periodic points: averages over hundreds of periods of the tangent
#: kernel, whose rounding stays far below this (a reordered RK4 sum changes them by 2e-16)
ANALYSIS_ATOL = 1e-9
#: attractor statistics at chaotic (not periodic, not diverged) points: mean, std, 10 % and 90 %
#: quantiles of each state's Poincare samples (and of the other records over time) may differ by
#: STAT_Z standard errors, estimated by batch means over BATCHES stretches of the record, plus
#: STAT_FLOOR of the point's range (for records that barely move). Not min and max, nor a fixed
#: fraction of the range: a reordered RK4 sum (rounding only) moved the extremes of 64-200 chaotic
#: samples by up to 48 % of the range and their means by up to 5 % at the reduced sizes, while the
#: batch-means z of the statistics stayed below 5 except where a point went to another attractor
STAT_Z = 6.0
BATCHES = 8
STAT_FLOOR = 1e-3
#: Lyapunov exponents at chaotic points: finite-time estimates whose error falls as 1/sqrt(averaging
#: periods); a reordered RK4 sum moved them by up to 5.8/sqrt(N) of the spectrum's spread
LYAPUNOV_SE = 10.0
#: continued orbits: Newton converges to 1e-10 and bifurcations are located to 1e-9
ORBIT_ATOL = 1e-8
MANIFEST = "equivalence_manifest.json"


# --- where the stores come from ----------------------------------------------------------------

def run_study(tree: Path, study: str, root: Path) -> float:
    """Run one study at its reduced size from ``tree`` into ``root``; the wall seconds."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    stages = [COMMON] + ([["stage=continuation", "progress=false"]] if study in CONTINUED else [])
    start = time.perf_counter()
    for stage in stages:
        command = [sys.executable, "-m", "pipeline", f"study={study}", *REDUCED[study], f"results_root={root}",
                   *stage]
        done = subprocess.run(command, cwd=root, env=env, capture_output=True, text=True)
        if done.returncode:
            raise RuntimeError(f"{' '.join(command)} failed ({done.returncode}):\n{done.stdout[-2000:]}"
                               f"{done.stderr[-4000:]}")
    return time.perf_counter() - start


def produce(spec: str, sources: Sources, studies: list[str], root: Path, label: str) -> dict:
    """The stores of ``studies`` made from ``spec`` under ``root`` (or, for a directory of stores,
    that directory checked against the overrides table); the manifest describing them."""
    given = Path(spec).expanduser()
    if (given / MANIFEST).is_file():
        manifest = json.loads((given / MANIFEST).read_text())
        for study in studies:
            made = manifest["studies"].get(study)
            if made is None:
                sys.exit(f"error: {given} holds no store of {study}")
            if made["overrides"] != REDUCED[study]:
                sys.exit(f"error: {given}/{study} was made with overrides {made['overrides']}, the table now has "
                         f"{REDUCED[study]}: make a new reference set")
        return {**manifest, "root": str(given.resolve())}
    tree, source = sources.tree(spec, f"a source tree, a directory of stores ({MANIFEST})")
    root.mkdir(parents=True, exist_ok=True)
    manifest = {"source": source, "root": str(root), "studies": {}}
    for study in studies:
        seconds = run_study(tree, study, root)
        print(f"  {label}: {study} in {seconds:.1f} s", flush=True)
        manifest["studies"][study] = {"overrides": REDUCED[study], "seconds": round(seconds, 1)}
    (root / MANIFEST).write_text(json.dumps(manifest, indent=1))
    return manifest


# --- comparison --------------------------------------------------------------------------------

class Differs(Exception):
    pass


def _open_store(path: Path) -> xr.Dataset:
    return xr.open_zarr(path, chunks=None).load()


def _without(ds: xr.Dataset, names) -> xr.Dataset:
    ds = ds.copy()
    for attrs in [ds.attrs, *(v.attrs for v in ds.variables.values())]:
        for name in names:
            attrs.pop(name, None)
    return ds


def _attr_differences(a: xr.Dataset, b: xr.Dataset) -> list[str]:
    found = []
    for where, x, y in [("", a.attrs, b.attrs)] + [(f"{n}.", a[n].attrs, b[n].attrs)
                                                  for n in a.variables if n in b.variables]:
        for key in sorted(x.keys() | y.keys()):
            if key not in x or key not in y or not np.array_equal(np.asarray(x[key]), np.asarray(y[key])):
                found.append(where + key)
    return found


def _structure(a: xr.Dataset, b: xr.Dataset) -> None:
    if set(a.variables) != set(b.variables):
        raise Differs(f"variables only in reference {sorted(set(a.variables) - set(b.variables))}, "
                      f"only in candidate {sorted(set(b.variables) - set(a.variables))}")
    for name in a.variables:
        if a[name].dims != b[name].dims or a[name].shape != b[name].shape:
            raise Differs(f"{name}: dims {a[name].dims}{a[name].shape} vs {b[name].dims}{b[name].shape}")
    for name in a.coords:
        if not a[name].equals(b[name]):
            raise Differs(f"coordinate {name} differs")


def _samples(values: np.ndarray, dims: tuple[str, ...], lead: int) -> np.ndarray:
    """``values`` of the selected points as (point, component, time): the time axis is ``cycle``
    (with ``peak`` folded in, in cycle order) or ``sample``; state or output are the components."""
    dims = ("point",) + dims[lead:]
    time_dims = [d for d in ("cycle", "peak", "sample") if d in dims]
    component = [d for d in dims[1:] if d not in time_dims]
    order = [0] + [dims.index(d) for d in component] + [dims.index(d) for d in time_dims]
    moved = np.transpose(values, order)
    return moved.reshape(moved.shape[0], -1 if component else 1, int(np.prod(moved.shape[1 + len(component):])))


def _statistics(x: np.ndarray) -> np.ndarray:
    """mean, std, 10 % and 90 % quantiles over the last axis (NaN-aware: local maxima are padded)."""
    return np.stack([np.nanmean(x, -1), np.nanstd(x, -1), np.nanquantile(x, 0.1, -1), np.nanquantile(x, 0.9, -1)])


def _standard_errors(x: np.ndarray) -> np.ndarray:
    """Standard error of each of :func:`_statistics` by batch means: the spread of the statistic
    over BATCHES consecutive stretches of the record, over sqrt(BATCHES); consecutive Poincare
    samples of a chaotic attractor are correlated, which the stretches absorb."""
    usable = x.shape[-1] // BATCHES * BATCHES
    batches = x[..., :usable].reshape(x.shape[:-1] + (BATCHES, usable // BATCHES))
    return np.nanstd(_statistics(batches), axis=-1, ddof=1) / np.sqrt(BATCHES)


class Findings:
    """Every criterion that failed, with how many points and how far; the chaotic points compared."""

    def __init__(self):
        self.failed: list[str] = []
        self.chaotic = 0

    def record(self, name: str, a: np.ndarray, b: np.ndarray, dims: tuple[str, ...], lead: int,
               periodic: np.ndarray, chaotic: np.ndarray) -> None:
        """A record over time (``cycle`` or ``sample``): within PERIODIC_ATOL at periodic points,
        by its statistics at chaotic ones."""
        if periodic.any():
            pa, pb = _samples(a[periodic], dims, lead), _samples(b[periodic], dims, lead)
            with np.errstate(invalid="ignore"):
                diff = np.where(np.isnan(pa) & np.isnan(pb), 0.0, np.abs(pa - pb))
            worst = np.nan_to_num(diff, nan=np.inf).max(axis=(1, 2))
            bad = worst > PERIODIC_ATOL
            if bad.any():
                self.failed.append(f"{name}: {bad.sum()} of {bad.size} periodic points beyond {PERIODIC_ATOL:g} "
                                   f"(max {worst.max():.1e})")
        if chaotic.any():
            ca, cb = _samples(a[chaotic], dims, lead), _samples(b[chaotic], dims, lead)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN slices of padded local maxima
                sa, sb = _statistics(ca), _statistics(cb)
                floor = STAT_FLOOR * (np.nanmax(ca, -1) - np.nanmin(ca, -1))
                diff = np.where(np.isnan(sa) & np.isnan(sb), 0.0, np.abs(sa - sb))
                scale = np.hypot(_standard_errors(ca), _standard_errors(cb)) + floor
                # a statistic that is constant on both sides (a contact indicator, say) must be equal
                z = np.divide(diff, scale, out=np.where(diff > 0, np.inf, 0.0), where=scale > 0)
                z = np.nan_to_num(z, nan=np.inf).max(axis=(0, 2))
            bad = z > STAT_Z
            if bad.any():
                self.failed.append(f"{name}: {bad.sum()} of {bad.size} chaotic points' statistics beyond "
                                   f"{STAT_Z:g} standard errors (max {z.max():.1f})")

    def analysis(self, name: str, a: np.ndarray, b: np.ndarray, averaging: float | None,
                 periodic: np.ndarray, chaotic: np.ndarray) -> None:
        """Lyapunov exponents and 0-1 K: within ANALYSIS_ATOL at periodic points; at chaotic points
        the exponents within LYAPUNOV_SE / sqrt(averaging periods) of the spectrum's spread (K, a
        noisy estimate, only through the identical ``motion``)."""
        compared = periodic | chaotic
        if not np.array_equal(np.isnan(a[compared]), np.isnan(b[compared])):
            self.failed.append(f"{name}: NaN at other points")
            return
        if periodic.any():
            worst = np.nanmax(np.abs(a[periodic] - b[periodic]), initial=0.0)
            if worst > ANALYSIS_ATOL:
                self.failed.append(f"{name}: periodic points beyond {ANALYSIS_ATOL:g} (max {worst:.1e})")
        if chaotic.any() and averaging and a.ndim > periodic.ndim:
            ca, cb = a[chaotic], b[chaotic]
            relative = np.abs(ca - cb).max(-1) / np.ptp(ca, axis=-1)
            bad = relative > LYAPUNOV_SE / np.sqrt(averaging)
            if bad.any():
                self.failed.append(f"{name}: {bad.sum()} of {bad.size} chaotic points beyond "
                                   f"{LYAPUNOV_SE:g}/sqrt({averaging:g}) of the spread (max {relative.max():.2f})")


def _series_kinds(ds: xr.Dataset, periodic: np.ndarray, chaotic: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """periodic / chaotic per series point, from the grid point each one is."""
    index = []
    for dim in ds["period"].dims:
        picked, values = ds[f"series_{dim}"].values, ds[dim].values
        index.append(np.array([int(np.flatnonzero(values == p)[0]) if values.dtype.kind in "OUT"
                               else int(np.argmin(np.abs(values - p))) for p in picked]))
    where = tuple(index)
    return periodic[where], chaotic[where]


def fallback(a: xr.Dataset, b: xr.Dataset) -> Findings:
    """The issue's criteria where the stores are not bitwise identical."""
    _structure(a, b)
    findings = Findings()
    same = np.ones(a["period"].shape, dtype=bool)
    for name in ("status", "period", "motion"):
        if name in a:
            differ = a[name].values != b[name].values
            same &= ~differ
            if differ.any():
                findings.failed.append(f"{name} at {differ.sum()} of {differ.size} points")
    grid_dims, period, ok = a["period"].dims, a["period"].values, a["status"].values == 0
    # points whose kind differs are counted above; the values are compared where the kind agrees
    periodic, chaotic = same & (period >= 1), same & (period == 0) & ok
    findings.chaotic = int(chaotic.sum())
    for name in a.data_vars:
        if name in ("status", "period", "motion") or not np.issubdtype(a[name].dtype, np.floating):
            continue
        dims, va, vb = a[name].dims, a[name].values, b[name].values
        if dims[0] == "series_point":
            findings.record(name, va, vb, dims, 1, *_series_kinds(a, periodic, chaotic))
        elif dims[:len(grid_dims)] != grid_dims:
            raise Differs(f"{name}: no rule for dims {dims}")
        elif "cycle" in dims:
            findings.record(name, va, vb, dims, len(grid_dims), periodic, chaotic)
        else:
            findings.analysis(name, va, vb, a[name].attrs.get("averaging_periods"), periodic, chaotic)
    return findings


def compare_stores(a_path: Path, b_path: Path, ignore_attrs: tuple[str, ...]) -> Findings | None:
    """None where bitwise identical, else the fallback's findings; raises Differs on other attrs
    or another layout."""
    a, b = _without(_open_store(a_path), VOLATILE_ATTRS), _without(_open_store(b_path), VOLATILE_ATTRS)
    attrs = _attr_differences(a, b)
    unexpected = [k for k in attrs if k.rsplit(".", 1)[-1] not in ignore_attrs]
    if unexpected:
        raise Differs(f"attrs {', '.join(unexpected[:6])}" + (" ..." if len(unexpected) > 6 else ""))
    a, b = _without(a, ignore_attrs), _without(b, ignore_attrs)
    try:
        xr.testing.assert_identical(a, b)
        return None
    except AssertionError:
        return fallback(a, b)


def compare_branches(a_path: Path, b_path: Path, ignore_attrs: tuple[str, ...]) -> str:
    with xr.open_dataset(a_path) as a_file, xr.open_dataset(b_path) as b_file:
        a = _without(a_file.load(), VOLATILE_ATTRS + ignore_attrs)
        b = _without(b_file.load(), VOLATILE_ATTRS + ignore_attrs)
    attrs = _attr_differences(a, b)
    if attrs:
        raise Differs(f"continuation attrs {', '.join(attrs)}")
    try:
        xr.testing.assert_identical(a, b)
        return "bitwise"
    except AssertionError:
        pass
    _structure(a, b)
    for name in a.data_vars:
        va, vb = a[name].values, b[name].values
        if np.issubdtype(va.dtype, np.floating):
            worst = np.nanmax(np.abs(va - vb), initial=0.0)
            if worst > ORBIT_ATOL or not np.array_equal(np.isnan(va), np.isnan(vb)):
                raise Differs(f"continuation {name}: max |diff| {worst:.2e} > {ORBIT_ATOL:g}")
        elif not np.array_equal(va, vb):
            raise Differs(f"continuation {name} differs")
    return f"within {ORBIT_ATOL:g}"


def verdict(study: str, reference: Path, candidate: Path, ignore_attrs: tuple[str, ...]) -> tuple[bool, str]:
    store = Path(study) / "store.zarr"
    try:
        findings = compare_stores(reference / store, candidate / store, ignore_attrs)
        if findings is not None and findings.failed:
            raise Differs("; ".join(findings.failed))
        line = "bitwise" if findings is None else (f"periodic within {PERIODIC_ATOL:g}, chaotic by statistics "
                                                   f"({findings.chaotic} points)")
        if study in CONTINUED:
            branches = Path(study) / "continuation" / "branches.nc"
            line += f"; continuation {compare_branches(reference / branches, candidate / branches, ignore_attrs)}"
        return True, line
    except Differs as exc:
        return False, f"DIFFERS ({exc})"


def point_census(store: Path) -> str:
    """periodic / not periodic / diverged point counts, to see that the reduced grid keeps each kind."""
    ds = xr.open_zarr(store, chunks=None)
    period = ds["period"].values
    text = f"{int((period >= 1).sum())} periodic, {int((period == 0).sum())} not periodic, {int((period == -1).sum())} diverged"
    if "motion" in ds:
        codes = dict(zip(np.asarray(ds["motion"].attrs["flag_values"]).tolist(),
                         ds["motion"].attrs["flag_meanings"].split()))
        values, counts = np.unique(ds["motion"].values, return_counts=True)
        text += "; motion " + ", ".join(f"{codes.get(int(v), v)} {c}" for v, c in zip(values, counts))
    return text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference", required=True, help="git revision, source tree or directory of stores")
    parser.add_argument("--candidate", required=True, help="git revision or source tree")
    parser.add_argument("--studies", help=f"comma-separated subset of: {', '.join(REDUCED)}")
    parser.add_argument("--out", type=Path, help="keep the reference stores here (reusable as --reference)")
    parser.add_argument("--keep-candidate", type=Path, help="keep the candidate stores here")
    parser.add_argument("--ignore-attrs", default="", help="comma-separated non-volatile attrs allowed to differ")
    parser.add_argument("--census", action="store_true", help="also print the kinds of points of each reference store")
    args = parser.parse_args()
    studies = args.studies.split(",") if args.studies else list(REDUCED)
    unknown = [s for s in studies if s not in REDUCED]
    if unknown:
        sys.exit(f"error: no reduced size for {', '.join(unknown)}: allowed {', '.join(REDUCED)}")
    ignore = tuple(filter(None, args.ignore_attrs.split(",")))
    began = time.perf_counter()
    with ExitStack() as stack:
        scratch = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="equiv-stores-")))
        sources = Sources(stack)
        reference = produce(args.reference, sources, studies, args.out or scratch / "reference", "reference")
        candidate = produce(args.candidate, sources, studies, args.keep_candidate or scratch / "candidate", "candidate")
        print(f"reference {reference['source']}, candidate {candidate['source']}")
        failures = 0
        for study in studies:
            ok, line = verdict(study, Path(reference["root"]), Path(candidate["root"]), ignore)
            failures += not ok
            print(f"{study}: {line}")
            if args.census:
                print(f"    reference points: {point_census(Path(reference['root']) / study / 'store.zarr')}")
    print(f"{len(studies)} studies, {failures} differ; {time.perf_counter() - began:.0f} s")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
