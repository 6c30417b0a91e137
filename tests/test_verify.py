"""Store damage: stage=verify finds and names it, stage=repair (or the next run) recomputes it."""

import json
import shutil

import numpy as np
import pytest
import xarray as xr
import zarr

from pipeline.config import store_path
from pipeline.plan import make_plan
from pipeline.run import StoreProblems, run_study
from pipeline.store import code_index_for_run, code_records, create_or_open, done_mask, write_counts
from pipeline.verify import verify_store
from tests.conftest import TINY, make_config, run_cli
from tests.test_pipeline import comparable


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """A finished tiny study (6 chunks of 1 x 1 x 10 points over load_case x damping x frequency)."""
    root = tmp_path_factory.mktemp("reference")
    path = run_study(make_config(root, *TINY, "stage=run"))
    return path, comparable(path)


@pytest.fixture
def damaged(reference, tmp_path):
    """A copy of the reference store to damage, and a config for it with any stage."""
    path = store_path(make_config(tmp_path, *TINY))
    shutil.copytree(reference[0], path)
    return path, lambda *extra: make_config(tmp_path, *TINY, *extra)


def check(path, cfg):
    return verify_store(path, make_plan(cfg()))


def repaired_identically(path, cfg, reference, recomputed):
    with pytest.raises(StoreProblems, match="damaged.*stage=repair"):
        run_study(cfg("stage=verify"))
    run_study(cfg("stage=repair"))
    xr.testing.assert_identical(comparable(path), reference[1])
    assert [cid for cid, n in enumerate(write_counts(path)) if n == 2] == recomputed
    report = check(path, cfg)
    assert report.problems == 0 and not report.incomplete


def test_a_deleted_chunk_file_of_a_done_chunk_is_repaired(damaged, reference):
    path, cfg = damaged
    (path / "x_max" / "c" / "1" / "0" / "0" / "0").unlink()
    report = check(path, cfg)
    assert report.done_without_data == [3] and report.missing_files == ["x_max/c/1/0/0/0"]
    repaired_identically(path, cfg, reference, recomputed=[3])


def test_the_next_ordinary_run_recomputes_a_done_chunk_with_a_missing_file(damaged, reference):
    path, cfg = damaged
    (path / "period" / "c" / "0" / "2" / "0").unlink()
    run_study(cfg("stage=run"))
    assert write_counts(path).tolist() == [1, 1, 2, 1, 1, 1]
    xr.testing.assert_identical(comparable(path), reference[1])


def test_a_truncated_chunk_is_named_and_repaired(damaged, reference):
    path, cfg = damaged
    chunk = path / "poincare" / "c" / "1" / "2" / "0" / "0" / "1"
    chunk.write_bytes(chunk.read_bytes()[:20])
    report = check(path, cfg)
    assert [(b.variable, b.key, b.chunk) for b in report.bad_chunks] == [("poincare", "c/1/2/0/0/1", 5)]
    assert report.problems == 1
    repaired_identically(path, cfg, reference, recomputed=[5])


def test_a_flipped_byte_is_caught_by_the_checksum(damaged, reference):
    path, cfg = damaged
    chunk = path / "x_min" / "c" / "0" / "1" / "0" / "0"
    data = bytearray(chunk.read_bytes())
    data[len(data) // 2] ^= 0x10
    chunk.write_bytes(bytes(data))
    report = check(path, cfg)
    assert report.checksummed
    [bad] = report.bad_chunks
    assert (bad.variable, bad.chunk) == ("x_min", 1) and "checksum" in bad.reason
    repaired_identically(path, cfg, reference, recomputed=[1])


def test_deleted_series_chunks_are_found_and_repaired(damaged, reference):
    path, cfg = damaged
    plan = make_plan(cfg())
    slot = 1
    owner = int(np.ravel_multi_index(tuple(p // c for p, c in zip(plan.series_points[slot], plan.grid.chunk_shape)),
                                     plan.grid.chunk_counts))
    for name in ("series", "series_output"):
        (path / name / "c" / str(slot) / "0" / "0").unlink()
    report = check(path, cfg)
    assert report.done_without_data == [owner]
    assert report.missing_files == [f"series/c/{slot}/0/0", f"series_output/c/{slot}/0/0"]
    repaired_identically(path, cfg, reference, recomputed=[owner])


def test_nan_in_x_max_where_the_status_is_ok_is_found_and_repaired(damaged, reference):
    path, cfg = damaged
    zarr.open_group(str(path), mode="r+")["x_max"][1, 1, 3, 7] = np.nan
    report = check(path, cfg)
    assert report.nan_where_done == 1 and report.nan_chunks == [4]
    repaired_identically(path, cfg, reference, recomputed=[4])


def test_a_deleted_array_metadata_file_hidden_by_consolidated_metadata_is_restored(damaged, reference):
    path, cfg = damaged
    (path / "poincare" / "zarr.json").unlink()
    xr.open_zarr(path).poincare.load()  # readers do not notice: the consolidated copy stands in
    report = check(path, cfg)
    assert report.missing_metadata == ["poincare"] and report.problems == 1
    repaired_identically(path, cfg, reference, recomputed=[])
    assert zarr.open_group(str(path), mode="r", use_consolidated=False)["poincare"].shape == (2, 3, 10, 16, 2)
    listed = json.loads((path / "zarr.json").read_text())["consolidated_metadata"]["metadata"]["poincare"]
    assert json.loads((path / "poincare" / "zarr.json").read_text()) == listed


def test_a_damaged_done_mark_is_named_and_its_chunk_recomputed(damaged, reference):
    path, cfg = damaged
    mark = path / "_pipeline" / "done" / "c" / "2"
    mark.write_bytes(bytes([mark.read_bytes()[0] ^ 0x01]) + mark.read_bytes()[1:])
    [bad] = check(path, cfg).bad_chunks
    assert (bad.variable, bad.key, bad.chunk) == ("_pipeline/done", "c/2", 2) and "checksum" in bad.reason
    repaired_identically(path, cfg, reference, recomputed=[2])


def test_a_store_resumed_with_changed_code_verifies_clean_and_keeps_its_code_record(damaged, reference):
    # its bookkeeping's attrs gain the new code's fingerprint after the template was consolidated:
    # verify called that damage, and repair put back the old attrs, losing the fingerprint
    path, cfg = damaged
    changed = {"fingerprint": "0" * 16, "version": "x", "commit": "y", "files": {}}
    assert code_index_for_run(path, changed, allow_change=True) == 1
    assert check(path, cfg).problems == 0
    run_study(cfg("stage=repair"))
    fingerprints, _ = code_records(path)
    assert [f["fingerprint"] for f in fingerprints][1] == changed["fingerprint"]


def test_a_store_with_no_chunk_done_is_reported_incomplete_not_damaged(tiny):
    cfg = tiny()
    path = store_path(cfg)
    create_or_open(path, make_plan(cfg))
    report = verify_store(path, make_plan(cfg))
    assert report.incomplete and report.problems == 0 and not done_mask(path).any()
    assert report.lines()[-1] == "store incomplete: 0 of 6 chunks done, run again to finish"
    assert "store OK" not in report.lines()
    done = run_cli("study=quickstart", f"results_root={path.parent.parent}", *TINY, "stage=verify")
    assert done.returncode == 1
    assert "is incomplete (0 of 6 chunks done): run again to finish" in done.stderr
    assert "DAMAGED" not in done.stderr + done.stdout and "damaged" not in done.stderr
