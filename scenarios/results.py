"""Where runs land: DIR/runs/<run>/{summary.json, timeseries.parquet, ...} and one row per run in
DIR/results.{parquet,csv}.

The run folders are the record; the table is an index of them, always rebuildable from them
(`rebuild_results`). Every file is written atomically (scenarios.files), and the table's
read-modify-write is done under a lock on DIR/.results.lock, so that runs of several processes,
or of Dask workers on a shared folder, never lose each other's rows. A failed run never takes the
place of a complete run of the same name, folder or row."""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
from filelock import FileLock

from .files import publish, staging_folder, strict, write_json, write_table

RESULTS_PARQUET, RESULTS_CSV = "results.parquet", "results.csv"
NESTED = ("params", "versions", "engine_settings")
LOCK = ".results.lock"
RECORDING_MAGIC = b"RRF2"  # the first bytes of a Rerun .rrd file


class OutputNotWritable(OSError):
    """The output folder cannot be created or written."""


class ResultsUnreadable(ValueError):
    """DIR/results.parquet exists but is not a results table."""

    def __init__(self, path: Path, reason: str):
        super().__init__(f"{path} is not a results table ({reason}): move it away, or pass --resume to rebuild it from the run folders")
        self.reason = reason


def check_writable(out: Path) -> None:
    """That `out` can be written, creating nothing: the folder if it exists, else the nearest
    existing folder above it, where it would be created."""
    target = out
    while not target.exists() and target != target.parent:
        target = target.parent
    if not target.is_dir() or not os.access(target, os.W_OK | os.X_OK):
        reason = "not a folder" if not target.is_dir() else "permission denied"
        raise OutputNotWritable(f"cannot write to output folder {str(out)!r}: {reason} ({str(target)!r})")


def read_summary(folder: Path) -> dict[str, object] | None:
    """The folder's summary.json if it is a run's summary (an object with a run name and a
    status), else None."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return summary if isinstance(summary, dict) and isinstance(summary.get("run"), str) and "status" in summary else None


def verified_summary(folder: Path) -> dict[str, object] | None:
    """The summary of a folder that holds a whole record: a run's summary, and for a successful
    run every file it names readable to its end (a truncated time series is not a run)."""
    summary = read_summary(folder)
    if summary is None or summary["status"] != "ok":
        return summary
    try:
        pq.read_table(folder / "timeseries.parquet")
    except Exception:  # missing, truncated, not Parquet: pyarrow raises several kinds
        return None
    if "recording_seconds" in summary:
        try:
            with open(folder / "recording.rrd", "rb") as f:
                if f.read(len(RECORDING_MAGIC)) != RECORDING_MAGIC:
                    return None
        except OSError:
            return None
    return summary


def complete_summary(out: Path, config) -> dict[str, object] | None:
    """The summary of the successful, whole run of exactly `config`'s parameters, if DIR has one."""
    summary = verified_summary(out / "runs" / config.name)
    if summary is None or summary["status"] != "ok":
        return None
    return summary if summary.get("params") == strict(config.params()) else None


def write_run(
    out: Path,
    summary: dict[str, object],
    timeseries: pd.DataFrame | None,
    extras: Callable[[Path], None] | None = None,
) -> Path | None:
    """The run's folder, complete or not at all; `extras` writes more files into it first (and may
    add to the summary, which is written last). A failed run leaves a complete one of the same
    name in place and returns None."""
    final = out / "runs" / str(summary["run"])
    if summary["status"] != "ok" and _is_whole_success(final):
        return None
    with staging_folder(final) as staging:
        if timeseries is not None:
            # Dictionary encoding only where values repeat: tried on every float column it took
            # two thirds of the writing time, for a larger file.
            categorical = [c for c in timeseries.columns if isinstance(timeseries[c].dtype, pd.CategoricalDtype)]
            timeseries.to_parquet(staging / "timeseries.parquet", index=False, use_dictionary=categorical)
        if extras is not None:
            extras(staging)
        write_json(staging / "summary.json", summary)
        publish(staging, final)
    return final


def _is_whole_success(folder: Path) -> bool:
    summary = verified_summary(folder)
    return summary is not None and summary["status"] == "ok"


def result_row(summary: dict[str, object]) -> dict[str, object]:
    """The flat table row of a summary: nested parts become JSON text or version columns."""
    row = {k: v for k, v in strict(summary).items() if k not in NESTED}
    for package, version in dict(summary.get("versions") or {}).items():
        row[f"version_{package}"] = version
    for key in ("params", "engine_settings"):
        row[f"{key}_json"] = json.dumps(strict(summary.get(key)), sort_keys=True, allow_nan=False)
    return row


def results_lock(out: Path) -> FileLock:
    out.mkdir(parents=True, exist_ok=True)
    return FileLock(out / LOCK)


def read_results(out: Path) -> pd.DataFrame:
    """DIR/results.parquet (empty if there is none); ResultsUnreadable if it is not a results table."""
    path = out / RESULTS_PARQUET
    if not path.exists():
        return pd.DataFrame({"run": pd.Series(dtype=str)})
    try:
        table = pd.read_parquet(path)
    except Exception as error:  # truncated or not Parquet: pyarrow raises several kinds
        raise ResultsUnreadable(path, f"{type(error).__name__}: {error}") from None
    if "run" not in table.columns:
        raise ResultsUnreadable(path, "no 'run' column")
    return table


def append_results(out: Path, summaries: list[dict[str, object]]) -> pd.DataFrame:
    """Upsert rows (keyed by run name) into DIR/results.parquet and .csv, under the lock; a failed
    run's row does not replace the row of a complete run of the same name."""
    with results_lock(out):
        table = read_results(out)
        kept = [s for s in summaries if s["status"] == "ok" or not _is_whole_success(out / "runs" / str(s["run"]))]
        return _write_results(out, table, [result_row(s) for s in kept])


class ResultsAppender:
    """The rows of a matrix's or a sweep's runs into DIR/results as they end. The table is read and
    rewritten whole under the lock, which takes longer the more rows it holds (a third of a second
    at 800 rows): row by row, a sweep of thousands of runs spent more time writing it than running
    some engines. So rows that end soon after a write wait for the next one, and writing takes at
    most `share` of the time. Leaving the block, on an error or an interrupt too, writes what
    waits; a process killed outright loses the rows of its last seconds, not their runs'
    folders, which --resume adds back to the table."""

    def __init__(self, out: Path, share: float = 0.1):
        self.out, self.share = out, share
        self._waiting: list[dict[str, object]] = []
        self._next_write = -math.inf  # [s] perf_counter from which a row is written at once

    def add(self, summary: dict[str, object]) -> None:
        self._waiting.append(summary)
        if time.perf_counter() >= self._next_write:
            self.flush()

    def flush(self) -> None:
        if not self._waiting:
            return
        start = time.perf_counter()
        append_results(self.out, self._waiting)
        self._waiting = []
        end = time.perf_counter()
        self._next_write = end + (end - start) * (1 - self.share) / self.share

    def __enter__(self) -> ResultsAppender:
        return self

    def __exit__(self, *exception: object) -> None:
        self.flush()


def _write_results(out: Path, table: pd.DataFrame, rows: list[dict[str, object]]) -> pd.DataFrame:
    if rows:
        new = pd.DataFrame(rows)
        table = pd.concat([table[~table["run"].isin(new["run"])], new], ignore_index=True) if len(table) else new
    table = table.sort_values("run", kind="stable").reset_index(drop=True)
    write_table(table, out / Path(RESULTS_PARQUET).stem)
    return table


def rebuild_results(out: Path) -> list[str]:
    """Add to the table the rows of the run folders that have none (runs whose process was
    interrupted before its row was written, or a table deleted); a table that is not one is set
    aside as results.parquet.unreadable-<time> and rebuilt. Returns the runs added."""
    with results_lock(out):
        try:
            table = read_results(out)
        except ResultsUnreadable as error:
            aside = out / f"{RESULTS_PARQUET}.unreadable-{time.strftime('%Y%m%dT%H%M%S')}"
            os.replace(out / RESULTS_PARQUET, aside)
            print(f"{RESULTS_PARQUET} is not a results table ({error.reason}): set aside as {aside.name}, rebuilt from the run folders")
            table = read_results(out)
        present = set(table["run"])
        folders = sorted(p for p in (out / "runs").iterdir() if p.is_dir() and not p.name.startswith(".")) if (out / "runs").is_dir() else []
        rows = [result_row(s) for p in folders if p.name not in present and (s := verified_summary(p)) is not None and s["run"] == p.name]
        if rows:
            _write_results(out, table, rows)
        return [str(r["run"]) for r in rows]


__all__ = [
    "OutputNotWritable", "RESULTS_CSV", "RESULTS_PARQUET", "ResultsAppender", "ResultsUnreadable", "append_results", "check_writable",
    "complete_summary", "read_results", "read_summary", "rebuild_results", "result_row", "verified_summary", "write_run",
]
