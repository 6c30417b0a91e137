"""``stage=repair``: undo what ``stage=verify`` finds, so a resumed run recomputes it.

Damaged chunk files are deleted and the done mark of every grid chunk they belong to is cleared
(as is that of a done chunk with a missing file or a non-finite record where its status is ok);
lost or altered per-array metadata is rewritten from the consolidated copy in the root
``zarr.json``, and damaged coordinates from the template the plan builds. The run then computes
the unmarked chunks as any resumed run does.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import zarr

from pipeline.plan import StudyPlan
from pipeline.store import build_template, unmark_done
from pipeline.verify import Report, missing_in_done, verify_store, without_listing

log = logging.getLogger("pipeline")


def repair_store(path: Path, plan: StudyPlan) -> Report:
    """Verify the store and clear what is damaged; return what verify found."""
    report = verify_store(path, plan)
    for line in report.lines():
        log.info("repair %s: %s", plan.study, line)
    listing = json.loads((path / "zarr.json").read_text())["consolidated_metadata"]["metadata"]
    for name in report.missing_metadata:
        (path / name).mkdir(parents=True, exist_ok=True)
        (path / name / "zarr.json").write_text(json.dumps(without_listing(listing[name]), indent=2))
    for bad in report.bad_chunks:
        (path / bad.variable / bad.key).unlink(missing_ok=True)
    coordinates = sorted({b.variable for b in report.bad_chunks if b.chunk is None} | set(report.wrong_coordinates))
    if coordinates:
        template, group = build_template(plan), zarr.open_group(str(path), mode="r+")
        for name in coordinates:
            group[name][...] = template[name].values
    unmark_done(path, report.chunks_to_recompute)
    log.info("repair %s: %d metadata file(s) and %d coordinate(s) restored, %d chunk(s) to recompute",
             plan.study, len(report.missing_metadata), len(coordinates), len(report.chunks_to_recompute))
    return report


def unmark_missing(path: Path, plan: StudyPlan) -> None:
    """Every run's cheap check: a done chunk one of whose files is gone is computed again."""
    missing = missing_in_done(path, plan)
    if missing:
        log.warning("study %s: %d done chunk(s) have missing files and are computed again: %s "
                    "(stage=verify checks every chunk's contents)", plan.study, len(missing), missing[:10])
        unmark_done(path, missing)
