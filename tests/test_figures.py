"""The figure stage drawn by several processes gives the files one process gives; the tiled figures' PNG writer."""

import json

import numpy as np
from PIL import Image

from pipeline import figures
from pipeline.figures.tiles import DPI, PanelTemplate, write_png
from pipeline.outputs import MANIFEST
from pipeline.run import run_study
from pipeline.store import create_or_open
from pipeline.plan import make_plan


def pixels(path):
    return np.asarray(Image.open(path).convert("RGBA"))


def test_figures_drawn_in_parallel_equal_the_serial_ones(tiny):
    cfg = tiny("stage=run", "study.plots.poincare_points=[{load_case:heavy,damping:0.05,frequency:1.0}]",
               "study.plots.intensity_threshold=1.0")
    path = run_study(cfg)
    plan = create_or_open(path, make_plan(cfg))
    assert figures.figure_processes(plan, cfg.study.plots) == 1  # a tiny study is drawn where it runs

    serial = figures.make_figures(path, plan, cfg.study.plots, processes=1)
    drawn = {p.name: pixels(p) if p.suffix == ".png" else p.read_text() for p in serial}
    manifest = json.loads((path.parent / MANIFEST).read_text())
    for p in serial:
        p.unlink()
    parallel = figures.make_figures(path, plan, cfg.study.plots, processes=3)

    assert [p.name for p in parallel] == [p.name for p in serial] == manifest["outputs"]
    assert {"bifurcation.png", "period_map.png", "series.png", "poincare_maps.png", "intensity_map.png"} <= set(drawn)
    for p in parallel:
        again = pixels(p) if p.suffix == ".png" else p.read_text()
        assert np.array_equal(again, drawn[p.name]), p.name
    assert json.loads((path.parent / MANIFEST).read_text()) == manifest
    assert not [p for p in (path.parent / "figures").iterdir() if p.name.startswith(".")]  # no partial files left


def test_the_tiled_figures_png_writer_round_trips_through_pil(tmp_path):
    rng = np.random.default_rng(3)
    blocks = [rng.integers(0, 256, (rows, 57, 4), dtype=np.uint8) for rows in (300, 1, 41)]  # runs of 256 rows
    write_png(tmp_path / "t.png", blocks)
    with Image.open(tmp_path / "t.png") as image:
        assert image.mode == "RGBA" and round(image.info["dpi"][0]) == DPI
        assert np.array_equal(np.asarray(image), np.concatenate(blocks))


def test_a_pasted_image_draws_the_pixels_matplotlib_draws(tmp_path):
    """PanelTemplate.paste (bins painted as pixels) against matplotlib drawing the same bins,
    uniform and uneven ones: the same colour inside the axes (where the two could round a bin
    boundary to neighbouring pixels)."""
    rng = np.random.default_rng(5)
    rgba = np.zeros((37, 23, 4), dtype=np.uint8)  # (x bins, y bins), empty bins transparent
    filled = rng.random((37, 23)) < 0.4
    rgba[filled] = np.concatenate([rng.integers(0, 256, (filled.sum(), 3)), np.full((filled.sum(), 1), 255)], axis=1)
    y_edges = np.linspace(-1.0, 2.0, 24)
    for x_edges in (np.linspace(0.5, 2.5, 38), np.sort(rng.uniform(0.5, 2.5, 38))):
        pasted = PanelTemplate((2.0,), 4.2, (x_edges[0], x_edges[-1]), "f")
        (ax,) = pasted.fresh()
        pasted.paste(ax, x_edges, y_edges, rgba)
        ours = pasted.render().copy()
        drawn = PanelTemplate((2.0,), 4.2, (x_edges[0], x_edges[-1]), "f")
        (ax,) = drawn.fresh()
        ax.pcolormesh(x_edges, y_edges, rgba.transpose(1, 0, 2), shading="flat")
        ax.set_ylim(y_edges[0], y_edges[-1])
        theirs = drawn.render()
        (x0, y0), (x1, y1) = ax.bbox.get_points()
        height = ours.shape[0]
        inside = (slice(int(height - y1) + 3, int(height - y0) - 3), slice(int(x0) + 3, int(x1) - 3))
        same = np.all(ours[inside] == theirs[inside], axis=-1)
        assert same.mean() > 0.99  # 1.0 here: a flipped axis gives 0.37


def test_calls_shared_out_between_a_pool_and_this_process_run_once_each_in_order():
    """stage._share_out: the pool takes calls from the front, this process from the back; calls
    that finish at once hand their worker the next one from inside the submitting thread."""
    import threading
    import time
    from concurrent.futures import ThreadPoolExecutor

    from pipeline.figures.stage import _share_out

    ran, lock, caller = [], threading.Lock(), threading.current_thread()

    def call(k):
        time.sleep(0.002 * (k % 2))  # some calls finish at once, some take a moment
        with lock:
            ran.append((k, threading.current_thread() is caller))
        return k * k

    with ThreadPoolExecutor(2) as pool:
        assert _share_out(pool, 2, [(call, k) for k in range(50)]) == [k * k for k in range(50)]
    assert sorted(k for k, _ in ran) == list(range(50))
    assert any(here for _, here in ran) and not all(here for _, here in ran)
    with ThreadPoolExecutor(1) as pool:
        pool.shutdown()
        assert _share_out(pool, 1, [(call, k) for k in range(3)]) == [0, 1, 4]  # all taken here
