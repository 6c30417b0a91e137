"""A study's report: one self-contained HTML page beside its store (``report.html``).

Everything on the page comes from the store and the files drawn from it: the study's title and
its "what this study reproduces" text (``study.reproduces``, as the store's config holds it), the
store's state (points, chunks done, the motion found), every figure (PNG, embedded as data URIs
so the page travels alone), every table (from its CSV), the resolved config and the provenance
(project version, git commit, library versions, creation time). ``stage=report`` draws the figures
first where they are not current, so the page can always be rebuilt from the store alone.
"""

from __future__ import annotations

import base64
import csv
import html
import json
from pathlib import Path

import numpy as np
import xarray as xr
from omegaconf import OmegaConf

from pipeline.outputs import MANIFEST, write_text
from pipeline.refine import computed_points, refined_union
from pipeline.store import done_mask, stored_plan
from pipeline.views import period_label

REPORT = "report.html"

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 80em; padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ccc; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.9em; color: #555; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; } th { background: #f4f4f4; }
td:first-child, th:first-child { text-align: left; }
table[data-source="store"] td, table[data-source="provenance"] td { text-align: left; }
pre { background: #f8f8f8; padding: 1em; overflow-x: auto; font-size: 0.85em; }
nav a { margin-right: 1em; }
"""


def _paragraphs(text: str) -> str:
    blocks = [" ".join(block.split()) for block in text.strip().split("\n\n") if block.strip()]
    return "".join(f"<p>{html.escape(block)}</p>\n" for block in blocks)


def _table(rows: list[list[str]], caption: str) -> str:
    header, body = rows[0], rows[1:]
    head = "".join(f"<th>{html.escape(cell)}</th>" for cell in header)
    lines = "".join("<tr>" + "".join(f"<td>{html.escape(cell)}</td>" for cell in row) + "</tr>\n" for row in body)
    return f'<table data-source="{html.escape(caption)}">\n<caption>{html.escape(caption)}</caption>\n' \
           f"<thead><tr>{head}</tr></thead>\n<tbody>\n{lines}</tbody></table>\n"


def _name(path: Path) -> str:
    """A drawn file's name as the report shows it: the continuation's under its folder."""
    return path.name if path.parent.name == "figures" else f"{path.parent.name}/{path.name}"


def _figure(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    name = html.escape(_name(path))
    return (f'<figure id="{name}"><img alt="{name}" src="data:image/png;base64,{data}">'
            f"<figcaption>{name}</figcaption></figure>\n")


def drawn_outputs(study: Path) -> list[Path]:
    """The files of the last complete drawing in ``study/figures`` (its manifest's order), then any
    others there and the continuation's (``study/continuation``), each once."""
    figures = study / "figures"
    try:
        listed = [figures / name for name in json.loads(figures.with_name(MANIFEST).read_text())["outputs"]]
    except (OSError, ValueError, KeyError):
        listed = []
    others = sorted(p for folder in (figures, study / "continuation") for p in folder.glob("*")
                    if p.suffix in (".png", ".csv") and p not in listed)
    return [p for p in listed + others if p.is_file()]


def _state(ds: xr.Dataset, done: np.ndarray) -> list[list[str]]:
    computed = computed_points(ds).values
    rows = [["dimensions", ", ".join(f"{d} {n}" for d, n in ds["status"].sizes.items())],
            ["points", f"{int(computed.sum()):,}"], ["chunks done", f"{int(done.sum())} of {done.size}"]]
    if "refinement" in ds.attrs:
        rows.append(["refinement", ds.attrs["refinement"]])
    if "period" in ds:
        period = ds["period"].values[computed]
        counts = sorted(zip(*np.unique(period, return_counts=True)))
        rows.append(["detected period", ", ".join(f"{period_label(p)}: {int(n)}" for p, n in counts)])
    return rows


def write_report(store: Path) -> Path:
    """``report.html`` beside ``store`` from the store and the files drawn from it."""
    store = Path(store)
    with refined_union(store) as ds:
        attrs = dict(ds.attrs)
        state = _state(ds, done_mask(store))
    config = attrs.get("config_yaml", "")
    description, reproduces = _study_texts(config)
    outputs = drawn_outputs(store.parent)
    images = [p for p in outputs if p.suffix == ".png"]
    tables = [p for p in outputs if p.suffix == ".csv"]
    provenance = [["project version", str(attrs.get("project_version", ""))],
                  ["git commit", str(attrs.get("git_commit", ""))], ["created", str(attrs.get("created", ""))],
                  ["config hash", str(attrs.get("config_hash", ""))]]
    versions = attrs.get("versions", "{}")
    provenance += [[name, version] for name, version in
                   (json.loads(versions) if isinstance(versions, str) else versions).items()]
    title = html.escape(attrs.get("title", store.parent.name))
    sections = [
        f"<h1>{title}</h1>\n<p>{html.escape(description)}</p>\n"
        f"<p>Model: {html.escape(attrs.get('model_description', ''))} ({html.escape(attrs.get('model_source', ''))})"
        "</p>\n",
        '<nav><a href="#reproduces">reproduces</a><a href="#store">store</a><a href="#figures">figures</a>'
        '<a href="#tables">tables</a><a href="#config">config</a><a href="#provenance">provenance</a></nav>\n',
        '<h2 id="reproduces">What this study reproduces</h2>\n'
        + (_paragraphs(reproduces) or "<p>The study's config carries no <code>study.reproduces</code> text.</p>\n"),
        '<h2 id="store">Store</h2>\n' + _table([["", "value"], ["path", str(store)], *state], "store"),
        '<h2 id="figures">Figures</h2>\n' + ("".join(_figure(p) for p in images) or "<p>none drawn</p>\n"),
        '<h2 id="tables">Tables</h2>\n' + ("".join(_table(_read_csv(p), _name(p)) for p in tables)
                                             or "<p>none written</p>\n"),
        f'<h2 id="config">Resolved config</h2>\n<pre id="config-yaml">{html.escape(config)}</pre>\n',
        '<h2 id="provenance">Provenance</h2>\n' + _table([["", "value"], *provenance], "provenance"),
    ]
    page = (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{title}</title>'
            f"<style>{_STYLE}</style></head>\n<body>\n{''.join(sections)}</body></html>\n")
    return write_text(store.parent / REPORT, page)


def _read_csv(path: Path) -> list[list[str]]:
    with path.open(newline="") as handle:
        return [row for row in csv.reader(handle)] or [[]]


def _study_texts(config_yaml: str) -> tuple[str, str]:
    """The study's description and its "reproduces" text (absent from stores made before it existed)."""
    study = OmegaConf.create(config_yaml or "{}").get("study", {})
    return str(study.get("description", "") or ""), str(study.get("reproduces", "") or "")


def rebuild_report(store: Path) -> Path:
    """``report.html`` of ``store`` from the store alone: its figures drawn first where they are not
    those of the store as it is now."""
    from pipeline.figures import make_figures
    from pipeline.outputs import figures_current

    plan, plots = stored_plan(store)
    if not figures_current(Path(store).parent / "figures", plan.config_hash):
        make_figures(Path(store), plan, plots)
    return write_report(store)
