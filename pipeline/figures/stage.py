"""The figure stage: every figure and table the study's grid supports, drawn from the store into
``<study dir>/figures`` by one process, or by one per core for a study with many samples: the
outputs are independent files, and the panels of the many-panel figures are independent tiles,
which the processes draw into the figures' pixel files before the figures are written; then the
outputs are recorded in the manifest."""

from __future__ import annotations

import math
import multiprocessing
import os
import threading
from collections import deque
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path

import xarray as xr

from pipeline.config import PlotConfig
from pipeline.figures import bifurcation
from pipeline.figures.basins import basins_outputs
from pipeline.figures.control import control_outputs
from pipeline.figures.bifurcation import BifurcationFigures, bifurcation_figures
from pipeline.figures.maps import intensity_map_figure, period_map_figure
from pipeline.figures.metrics import tsi_map_figure
from pipeline.figures.sections import sections_figure
from pipeline.figures.series import cycle_curves_figure, poincare_maps_figure, series_figure
from pipeline.figures.transient import bearing_stiffness_figure, transient_figure, transient_spectra_figure
from pipeline.outputs import record_figures
from pipeline.plan import StudyPlan
from pipeline.refine import refined_union, stored_levels, union_plan
from pipeline.store import done_mask
from pipeline.views import frequency_axis
from pipeline.tables import (flash_temperature_table, metrics_summary, motion_summary, points_table, sections_tables,
                             transient_table)


#: what make_figures writes, in this order, each called as (store dataset, plan, plot config, figures
#: directory); the names are looked up when called, so a test may replace one
_OUTPUTS = {
    "bifurcation_figures": lambda ds, plan, plots, out: bifurcation_figures(ds, plan, plots, out),
    "period_map_figure": lambda ds, plan, plots, out: period_map_figure(ds, plan, plots, out),
    "tsi_map_figure": lambda ds, plan, plots, out: tsi_map_figure(ds, plan, plots, out),
    "series_figure": lambda ds, plan, plots, out: series_figure(ds, plan, out),
    "poincare_maps_figure": lambda ds, plan, plots, out: poincare_maps_figure(ds, plan, out),
    "cycle_curves_figure": lambda ds, plan, plots, out: cycle_curves_figure(plan, out),
    "intensity_map_figure": lambda ds, plan, plots, out: intensity_map_figure(ds, plan, plots, out),
    "points_table": lambda ds, plan, plots, out: points_table(ds, plan, out),
    "motion_summary": lambda ds, plan, plots, out: motion_summary(ds, plan, plots, out),
    "metrics_summary": lambda ds, plan, plots, out: metrics_summary(ds, plan, plots, out),
    "flash_temperature_table": lambda ds, plan, plots, out: flash_temperature_table(ds, plan, plots, out),
    "sections_figure": lambda ds, plan, plots, out: sections_figure(ds, plan, plots, out),
    "sections_tables": lambda ds, plan, plots, out: sections_tables(ds, plan, plots, out),
    "basins_outputs": lambda ds, plan, plots, out: basins_outputs(ds, plan, plots, out),
    "control_outputs": lambda ds, plan, plots, out: control_outputs(ds, plan, plots, out),
    "transient_figure": lambda ds, plan, plots, out: transient_figure(ds, plan, out),
    "transient_spectra_figure": lambda ds, plan, plots, out: transient_spectra_figure(ds, plan, out),
    "transient_table": lambda ds, plan, plots, out: transient_table(ds, plan, out),
    "bearing_stiffness_figure": lambda ds, plan, plots, out: bearing_stiffness_figure(plan, out),
}
#: the outputs drawn panel by panel, whose panels several processes share out
_PANELLED = {"bifurcation_figures": BifurcationFigures}
#: the other outputs that read every Poincare sample: started first when drawn in parallel
_READ_EVERY_SAMPLE = ("basins_outputs",)
#: what drawing costs, as measured on a 2-core machine: a panel of the many-panel figures (per
#: figure), a Poincare sample read and binned, and the start of another drawing process (importing
#: matplotlib, xarray, zarr and the models, then opening the store): the figures are drawn in
#: parallel when one process would take more than twice that start
PANEL_SECONDS, SAMPLE_SECONDS, PROCESS_START_SECONDS = 0.06, 6e-8, 3.0
#: slices of a panelled output's panels per drawing process: small enough that a process which
#: starts late (or draws slower panels) leaves little for the others to wait for
SLICES_PER_PROCESS = 4


def _open(store: Path) -> xr.Dataset:
    """The store's dataset, with its refined points where it has any (pipeline.refine)."""
    if stored_levels(store):
        return refined_union(store)
    # chunks=None: plain lazy indexing, each read goes straight to zarr without a dask graph
    return xr.open_dataset(store, engine="zarr", chunks=None, cache=False)


def _draw(store: Path, plan: StudyPlan, plots: PlotConfig, out: Path, names: list[str]) -> list[Path]:
    """The outputs ``names`` (entries of _OUTPUTS) drawn from ``store``."""
    made = []
    with _open(store) as ds:
        for name in names:
            result = _OUTPUTS[name](ds, plan, plots, out)
            made += [p for p in (result if isinstance(result, list) else [result]) if p is not None]
    return made


def _worker_start(load_threads: int) -> None:
    bifurcation.LOAD_THREADS = load_threads


def drawing_seconds(plan: StudyPlan, plots: PlotConfig) -> float:
    """The figure stage's time in one process, estimated from its panels and samples."""
    faxis = frequency_axis(plan, plots)
    panels = 0
    if faxis is not None:
        pooled = [len(a) for a in plan.grid.axes if a.initial_state is not None and a is not faxis]
        panels = plan.grid.size // (len(faxis) * math.prod(pooled)) * (1 + plan.analysis.lyapunov)
    return PANEL_SECONDS * panels + SAMPLE_SECONDS * plan.grid.size * plan.solver.kept_periods


def figure_processes(plan: StudyPlan, plots: PlotConfig) -> int:
    """How many processes draw the figures: one per core where that repays their start, else one."""
    cores = os.cpu_count() or 1
    return cores if drawing_seconds(plan, plots) > 2 * PROCESS_START_SECONDS else 1


#: in each drawing process, the panelled outputs it has opened, by (store, output): their store
#: datasets and pixel files stay open for the process's next slices
_opened: dict[tuple[str, str], object] = {}


def _panelled(store: Path, plan: StudyPlan, plots: PlotConfig, out: Path, name: str):
    key = (str(store), name)
    if key not in _opened:
        _opened[key] = _PANELLED[name](_open(store), plan, plots, out, files=True, create=False)
    return _opened[key]


def _draw_panels(store: Path, plan: StudyPlan, plots: PlotConfig, out: Path, name: str, panels: range) -> set[int]:
    return _panelled(store, plan, plots, out, name).draw(panels)


def _save_panelled(store: Path, plan: StudyPlan, plots: PlotConfig, out: Path, name: str, image: str,
                   shown: set[int]) -> list[Path]:
    return _panelled(store, plan, plots, out, name).save(shown, [image])


def _share_out(pool: Executor, workers: int, calls: list[tuple]) -> list:
    """The results of ``calls`` (function, arguments...), each computed once: by the pool's
    ``workers`` processes from the first call on, one call each at a time (a finished call hands its
    process the next), and by this process from the last one back."""
    queue, futures, lock = deque(enumerate(calls)), {}, threading.Lock()

    def feed(_=None) -> None:
        with lock:
            if not queue:
                return
            k, call = queue.popleft()
            try:
                futures[k] = future = pool.submit(*call)
            except RuntimeError:  # the pool is broken or shut down: this process takes the call
                queue.appendleft((k, call))
                return
        # outside the lock: a call already finished runs its callback here and now
        future.add_done_callback(feed)

    for _ in range(workers):
        feed()
    results = {}
    while True:
        with lock:
            if not queue:
                break
            k, call = queue.pop()
        results[k] = call[0](*call[1:])
    with lock:
        submitted = dict(futures)
    results.update((k, future.result()) for k, future in submitted.items())
    return [results[k] for k in range(len(calls))]


def _draw_in_parallel(store: Path, plan: StudyPlan, plots: PlotConfig, out: Path, names: list[str],
                      processes: int) -> dict[str, list[Path]]:
    """The outputs ``names`` drawn by ``processes`` processes, this one included: the panels of the
    panelled outputs in slices, then the others whole (the largest first), then the panelled
    outputs' figures written from their pixel files."""
    panelled = [name for name in names if name in _PANELLED]
    args = (store, plan, plots, out)
    load_threads = max(1, (os.cpu_count() or 1) // processes)
    # spawned, not forked: the caller may hold threads (Dask's, zarr's) that a fork would copy mid-state
    with ProcessPoolExecutor(processes - 1, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_start,
                             initargs=(load_threads,)) as pool:
        # the processes start now (2-3 s of imports) while this one makes the pixel files
        for _ in range(processes - 1):
            pool.submit(_worker_start, load_threads)
        try:
            for name in panelled:  # their pixel files made here, before any process draws into them
                _opened[(str(store), name)] = _PANELLED[name](_open(store), plan, plots, out, files=True, create=True)
            slices = []
            for name in panelled:
                n = len(_opened[(str(store), name)].panels)
                step = max(1, math.ceil(n / (SLICES_PER_PROCESS * processes)))
                slices += [(name, range(a, min(a + step, n))) for a in range(0, n, step)]
            whole = sorted((name for name in names if name not in _PANELLED),
                           key=lambda name: (_READ_EVERY_SAMPLE + (name,)).index(name))
            results = _share_out(pool, processes - 1, [(_draw_panels, *args, name, panels) for name, panels in slices]
                                 + [(_draw, *args, [name]) for name in whole])
            shown = {name: set() for name in panelled}
            for (name, _), codes in zip(slices, results):
                shown[name] |= codes
            images = [(name, image) for name in panelled for image in _opened[(str(store), name)].images]
            saved = _share_out(pool, processes - 1, [(_save_panelled, *args, name, image, shown[name])
                                                     for name, image in images])
        finally:
            for name in panelled:
                figures = _opened.pop((str(store), name), None)
                if figures is not None:
                    figures.ds.close()
                    for image in figures.images.values():
                        image.discard()
    made = dict(zip(whole, results[len(slices):]))
    for name in panelled:
        made[name] = [p for (owner, _), paths in zip(images, saved) if owner == name for p in paths]
    return made


def make_figures(store: Path, plan: StudyPlan, plots: PlotConfig, processes: int | None = None) -> list[Path]:
    """Draw every figure the study's grid supports into ``<study dir>/figures``, then record them
    in its manifest (so a drawing interrupted half-way is redrawn by the next run). The figures are
    independent files: with ``processes`` > 1 (default: :func:`figure_processes`) that many
    processes draw them."""
    out = store.parent / "figures"
    out.mkdir(exist_ok=True)
    with _open(store) as ds:
        plan = union_plan(plan, ds)
    names = list(_OUTPUTS)
    processes = figure_processes(plan, plots) if processes is None else processes
    if processes > 1:
        drawn = _draw_in_parallel(store, plan, plots, out, names, processes)
        made = [p for name in names for p in drawn[name]]
    else:
        made = _draw(store, plan, plots, out, names)
    record_figures(out, plan.config_hash, done_mask(store), made)
    return made

