"""What a Rerun recording holds, whatever its chunking: per entity and component the rows on the
timeline, sorted, and the latest static value (a later static replaces an earlier one). Two
recordings with equal contents show the same thing in the viewer, however they were sent."""

from __future__ import annotations

import warnings
from collections import defaultdict
from pathlib import Path

from rerun.chunk import RrdReader

ROW_ID = "rerun.controls.RowId"
START_TIME = "RecordingInfo:start_time"  # when a stream began: differs between any two streams


def recording_ids(path: Path) -> list[str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return [entry.recording_id for entry in RrdReader(path).recordings()]


def contents(path: Path, recording_id: str | None = None) -> dict[tuple[str, str, str], object]:
    """(entity, component, "static" or the timeline) -> the static value, or the sorted (time, value) rows."""
    with warnings.catch_warnings():  # a server's saved stream has no footer: read whole, which is all this needs
        warnings.simplefilter("ignore")
        reader = RrdReader(path)
    entries = [e for e in reader.recordings() if recording_id is None or e.recording_id == recording_id]
    if len(entries) != 1:
        raise ValueError(f"{path}: {len(entries)} recordings with id {recording_id!r}")
    statics: dict[tuple[str, str, str], tuple[bytes, object]] = {}
    temporal: dict[tuple[str, str, str], list[tuple[object, str]]] = defaultdict(list)
    for chunk in reader.stream(store=entries[0]).to_chunks():
        batch = chunk.to_record_batch()
        row_ids = batch.column(ROW_ID).to_pylist()
        indexes = [f.name for f in batch.schema if (f.metadata or {}).get(b"rerun:kind") == b"index"]
        data = [f.name for f in batch.schema if (f.metadata or {}).get(b"rerun:kind") == b"data" and f.name != START_TIME]
        for name in data:
            values = batch.column(name).to_pylist()
            if chunk.is_static:
                for row_id, value in zip(row_ids, values):
                    key = (chunk.entity_path, name, "static")
                    if value is not None and (key not in statics or statics[key][0] < row_id):
                        statics[key] = (row_id, value)
                continue
            for index in indexes:
                times = batch.column(index).to_pylist()
                temporal[(chunk.entity_path, name, index)] += [(t, repr(v)) for t, v in zip(times, values) if v is not None]
    return {**{k: v for k, (_, v) in statics.items()}, **{k: sorted(rows) for k, rows in temporal.items()}}
