"""The figure stage drawn by several processes gives the files one process gives; the tiled figures' PNG writer."""

import json

import numpy as np
from PIL import Image

from pipeline import figures
from pipeline.figures.tiles import DPI, write_png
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
    assert figures.figure_processes(plan) == 1  # a tiny study is drawn where it runs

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
