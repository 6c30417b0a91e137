"""``stage=verify``: check a store against its done records, its config and its checksums.

Every chunk of every array is read back and decoded, one zarr chunk at a time (memory bounded by
the largest chunk): the gridded variables and series of every done chunk, the coordinates
(compared with the template the plan builds) and the bookkeeping. Stores made since checksums
were added end every codec chain with crc32c, so a damaged chunk fails to decode even where its
compressed stream would still decode; older stores are decoded without that guarantee.

Every gridded variable is written with ``write_empty_chunks``, so a chunk that was written has a
file for every one of its zarr chunks, whatever its values: "data present" is decidable. The
consolidated metadata in the root ``zarr.json`` hides a lost per-array ``zarr.json`` from
readers; each one is checked on disk against it.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import zarr
from zarr.codecs import Crc32cCodec

from gearmodels.analysis.flash import FLASH_VARIABLES
from gearmodels.analysis.metrics import METRIC_VARIABLES
from gearmodels.models.base import LIST_REDUCTIONS
from pipeline.plan import StudyPlan
from pipeline.store import BOOKKEEPING, build_template, chunk_file, chunk_indices, chunk_selection, with_store_chunking

log = logging.getLogger("pipeline")
GRIDDED = (("poincare", "x_max", "x_min", "period", "status", "local_maxima", "lyapunov", "lyapunov_per_period",
            "zero_one_K", "motion", "bulk_temperature_rise", "bulk_temperature_settled", "coupling_iterations")
           + tuple(METRIC_VARIABLES) + tuple(FLASH_VARIABLES))
SERIES = ("series", "series_output")
#: records that are finite wherever the status is ok
FINITE_WHERE_OK = ("poincare", "x_max", "x_min") + tuple(name for name in METRIC_VARIABLES if name not in ("dlc", "tsi"))
#: contact metrics valid where the status is ok only in relation to each other: a class (tsi >= 0),
#: and a finite dlc wherever its static force is not 0 (one zarr chunk per grid chunk each)
RELATED_METRICS = ("dlc", "static_force", "tsi")


class BadChunk(NamedTuple):
    variable: str
    key: str  # the zarr chunk key, its file under the variable's folder
    chunk: int | None  # the grid chunk to recompute; None for a coordinate (rewritten from the plan)
    reason: str

    def __str__(self) -> str:
        owner = "" if self.chunk is None else f" of grid chunk {self.chunk}"
        return f"{self.variable}/{self.key}{owner}: {self.reason}"


@dataclass
class Report:
    chunks: int
    done: int
    config_hash_matches: bool
    checksummed: bool = True
    done_without_data: list[int] = field(default_factory=list)  # a file of a done chunk is missing
    missing_files: list[str] = field(default_factory=list)
    data_without_done: list[int] = field(default_factory=list)
    bad_chunks: list[BadChunk] = field(default_factory=list)  # present but undecodable or checksum mismatch
    nan_where_done: int = 0  # points marked ok in a done chunk with a non-finite record (or no TSI class)
    nan_chunks: list[int] = field(default_factory=list)
    wrong_coordinates: list[str] = field(default_factory=list)
    missing_metadata: list[str] = field(default_factory=list)  # per-array zarr.json lost or altered
    diverged: int = 0

    @property
    def problems(self) -> int:
        """Damage (an incomplete store is not damage, see ``incomplete``)."""
        return ((not self.config_hash_matches) + len(self.done_without_data) + len(self.bad_chunks)
                + self.nan_where_done + len(self.wrong_coordinates) + len(self.missing_metadata))

    @property
    def incomplete(self) -> bool:
        return self.done < self.chunks

    @property
    def chunks_to_recompute(self) -> list[int]:
        bad = {b.chunk for b in self.bad_chunks if b.chunk is not None}
        return sorted(bad | set(self.done_without_data) | set(self.nan_chunks))

    def lines(self) -> list[str]:
        lines = [
            f"chunks done: {self.done} of {self.chunks}",
            f"config hash matches this config: {'yes' if self.config_hash_matches else 'NO'}",
            "checksums: crc32c on every chunk" if self.checksummed else
            "checksums: none (store written before checksums): every chunk decoded, but damage that "
            "still decodes cannot be detected",
            f"done chunks with missing data: {len(self.done_without_data)} {self.done_without_data[:10]}",
            *(f"  missing file: {name}" for name in self.missing_files[:20]),
            f"damaged chunks (undecodable or checksum mismatch): {len(self.bad_chunks)}",
            *(f"  {bad}" for bad in self.bad_chunks[:20]),
            f"points marked ok but holding non-finite records in done chunks: {self.nan_where_done}"
            + (f" (grid chunks {self.nan_chunks[:10]})" if self.nan_chunks else ""),
            f"coordinates differing from the config: {len(self.wrong_coordinates)} {self.wrong_coordinates}",
            f"array metadata (zarr.json) missing or altered: {len(self.missing_metadata)} {self.missing_metadata}",
            f"chunks with data but no done mark (recomputed on the next run): {len(self.data_without_done)}",
            f"diverged points (recorded, not a problem of the store): {self.diverged}",
        ]
        if self.problems:
            lines.append(f"store DAMAGED: {self.problems} problem(s); stage=repair recomputes "
                         f"{len(self.chunks_to_recompute)} chunk(s) and restores the metadata")
        if self.incomplete:
            lines.append(f"store incomplete: {self.done} of {self.chunks} chunks done, run again to finish")
        if not self.problems and not self.incomplete:
            lines.append("store OK")
        return lines


def chunk_owners(group: zarr.Group, plan: StudyPlan, gridded: list[str]) -> list[list[tuple[str, tuple]]]:
    """Per grid chunk, the (array name, zarr chunk index) of every zarr chunk its task writes:
    its region of each gridded variable and the series points in it."""
    grid = plan.grid
    owned = [[(name, index) for name in gridded for index in chunk_indices(group[name], chunk.region)]
             for chunk in grid.chunks()]
    for slot, point in enumerate(plan.series_points):
        owner = int(np.ravel_multi_index(tuple(p // c for p, c in zip(point, grid.chunk_shape)), grid.chunk_counts))
        owned[owner] += [(name, index) for name in SERIES if name in group
                         for index in chunk_indices(group[name], (slice(slot, slot + 1),))]
    return owned


def _gridded(group: zarr.Group, plan: StudyPlan) -> list[str]:
    return [name for name in GRIDDED + tuple(r.name for r in plan.model.records) if name in group]


def _finite_where_ok(plan: StudyPlan) -> tuple[str, ...]:
    return FINITE_WHERE_OK + tuple(r.name for r in plan.model.records if r.reduction not in LIST_REDUCTIONS)


def missing_in_done(path: Path, plan: StudyPlan) -> list[int]:
    """Done chunks one of whose files is missing: a cheap check (file existence only, no decoding)
    that every run makes, so such chunks are computed again."""
    group = zarr.open_group(str(path), mode="r")
    plan = with_store_chunking(plan, group)
    done = np.asarray(group[BOOKKEEPING]["done"][:], dtype=bool)
    owned = chunk_owners(group, plan, _gridded(group, plan))
    return [cid for cid in np.flatnonzero(done).tolist()
            if not all(chunk_file(path, name, group[name], index).is_file() for name, index in owned[cid])]


def _decode(array: zarr.Array, index: tuple) -> np.ndarray:
    return np.asarray(array[chunk_selection(array, index)])


def _reason(exc: Exception) -> str:
    return f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"[:160]


def without_listing(metadata: dict) -> dict:
    return {k: v for k, v in metadata.items() if k != "consolidated_metadata"}


def _compared(name: str, metadata: dict) -> dict:
    compared = without_listing(metadata)
    return {k: v for k, v in compared.items() if k != "attributes"} if name == BOOKKEEPING else compared


def _check_metadata(path: Path, report: Report) -> None:
    listing = json.loads((path / "zarr.json").read_text())["consolidated_metadata"]["metadata"]
    for name, expected in sorted(listing.items()):
        try:
            found = json.loads((path / name / "zarr.json").read_text())
        except (OSError, ValueError):
            report.missing_metadata.append(name)
            continue
        # a group's own listing of its members is not part of what is compared, nor the bookkeeping's
        # attrs: they gain a code fingerprint whenever a run resumes with changed code
        if _compared(name, found) != _compared(name, expected):
            report.missing_metadata.append(name)


def _decoded(array: zarr.Array, name: str, index: tuple, chunk: int | None, report: Report) -> np.ndarray | None:
    """The values of one zarr chunk, or None when it does not decode (recorded as damage of grid
    chunk ``chunk``)."""
    try:
        return _decode(array, index)
    except Exception as exc:  # any codec's failure is damage of this one chunk
        report.bad_chunks.append(BadChunk(name, array.metadata.encode_chunk_key(index), chunk, _reason(exc)))
        return None


def _decode_all(group: zarr.Group, name: str, report: Report, chunk_of=lambda index: None) -> bool:
    """Decode every chunk of one array; False when any is damaged."""
    array = group[name]
    return all([_decoded(array, name, index, chunk_of(index), report) is not None for index in chunk_indices(array)])


def _check_coordinates(group: zarr.Group, plan: StudyPlan, names: list[str], report: Report) -> None:
    template = build_template(plan)
    for name in names:
        if not _decode_all(group, name, report) or name not in template.variables:
            continue
        stored, expected = np.asarray(group[name][...]), template[name].values
        if expected.dtype == object:  # names: zarr hands them back as numpy strings
            same = stored.shape == expected.shape and stored.tolist() == expected.tolist()
        else:
            same = np.array_equal(stored, expected, equal_nan=True)
        if not same:
            report.wrong_coordinates.append(name)


def _read_done(group: zarr.Group, report: Report) -> np.ndarray:
    """The done record, chunk by chunk: a damaged mark counts as not done (and is reported)."""
    name = f"{BOOKKEEPING}/done"
    array = group[name]
    done = np.zeros(array.shape, dtype=bool)
    for index in chunk_indices(array):
        values = _decoded(array, name, index, index[0], report)
        if values is not None:
            done[chunk_selection(array, index)] = values
    return done


def verify_store(path: Path, plan: StudyPlan) -> Report:
    """Check metadata, done marks against data present, every chunk's decoding and checksum,
    non-finite records where the status is ok, coordinates, and the config hash."""
    group = zarr.open_group(str(path), mode="r")
    book = group[BOOKKEEPING]
    report = Report(chunks=book["done"].shape[0], done=0,
                    config_hash_matches=group.attrs.get("config_hash") == plan.config_hash)
    _check_metadata(path, report)
    done = _read_done(group, report)
    report.done = int(done.sum())
    if not report.config_hash_matches:
        return report  # another grid: its chunks cannot be checked against this config's
    plan = with_store_chunking(plan, group)
    report.checksummed = all(any(isinstance(c, Crc32cCodec) for c in array.metadata.codecs)
                             for _, array in group.arrays())
    gridded = _gridded(group, plan)
    coordinates = [name for name, _ in group.arrays() if name not in gridded and name not in SERIES]
    _check_coordinates(group, plan, coordinates, report)
    _decode_all(group, f"{BOOKKEEPING}/writes", report, chunk_of=lambda index: index[0])
    for chunk, owned in zip(plan.grid.chunks(), chunk_owners(group, plan, gridded)):
        present = [chunk_file(path, name, group[name], index).is_file() for name, index in owned]
        if not done[chunk.id]:
            if all(present):
                report.data_without_done.append(chunk.id)
            continue
        if not all(present):
            report.done_without_data.append(chunk.id)
            report.missing_files += [f"{name}/{group[name].metadata.encode_chunk_key(index)}"
                                     for (name, index), here in zip(owned, present) if not here]
            continue
        _check_done_chunk(group, chunk, owned, _finite_where_ok(plan), report)
    return report


def _check_done_chunk(group: zarr.Group, chunk, owned: list[tuple[str, tuple]], finite_where_ok: tuple[str, ...],
                      report: Report) -> None:
    """Decode every zarr chunk a done grid chunk owns; count ok points with non-finite records."""
    finite = np.ones(chunk.shape, dtype=bool)
    status = None
    intact = True
    related = {}
    for name, index in owned:
        values = _decoded(group[name], name, index, chunk.id, report)
        if values is None:
            intact = False
            continue
        if name == "status":
            status = values
        if name in finite_where_ok:
            finite &= np.isfinite(values).all(axis=tuple(range(len(chunk.shape), values.ndim)))
        if name in RELATED_METRICS:
            related[name] = values
    if not intact:
        return
    if related:
        finite &= (related["tsi"] >= 0).all(axis=-1)
        finite &= (np.isfinite(related["dlc"]) | (related["static_force"] == 0)).all(axis=-1)
    nan = int(((status == 0) & ~finite).sum())
    if nan:
        report.nan_where_done += nan
        report.nan_chunks.append(chunk.id)
    report.diverged += int((status == 1).sum())
