"""Where runs land: DIR/runs/<run>/{summary.json, timeseries.parquet, ...} and one row per run in
DIR/results.{parquet,csv}.

The run folders are the record; the table is an index of them, always rebuildable from them
(`rebuild_results`). Every file is written atomically (scenarios.files), and the table's
read-modify-write is done under a lock on DIR/.results.lock, so that runs of several processes,
or of Dask workers on a shared folder, never lose each other's rows. A failed run never takes the
place of a complete run of the same name, folder or row.

(Past 300 lines: what makes a run folder complete and what the index holds of it are one contract,
read and written here alone.)"""

from __future__ import annotations

import json
import math
import os
import threading
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from filelock import FileLock

from .files import OutputNotWritable, publish, read_table, staging_folder, strict, write_json, write_table, writing
from .interrupts import interrupts_deferred
from .summary_check import summary_problem
from .versions import package_versions

RESULTS_PARQUET, RESULTS_CSV = "results.parquet", "results.csv"
NESTED = ("params", "versions", "engine_settings")
LOCK = ".results.lock"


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
        reason = (
            "not a folder"
            if not target.is_dir()
            else "a read-only filesystem"
            if os.statvfs(target).f_flag & os.ST_RDONLY
            else "permission denied"
        )
        raise OutputNotWritable(f"cannot write to output folder {str(out)!r}: {reason} ({str(target)!r})")


def summary_or_problem(folder: Path) -> tuple[dict[str, Any] | None, str | None]:
    """The folder's summary.json if it is a run's summary a reader can trust
    (scenarios.summary_check), else None and why not."""
    path = folder / "summary.json"
    try:
        summary = json.loads(path.read_text())
    except FileNotFoundError:
        return None, f"{path} is missing"
    except (OSError, ValueError) as error:
        return None, f"{path} is unreadable ({type(error).__name__}: {error})"
    problem = summary_problem(summary)
    return (summary, None) if problem is None else (None, f"{path} is not a run's summary: {problem}")


def read_summary(folder: Path) -> dict[str, Any] | None:
    return summary_or_problem(folder)[0]


def recording_complete(path: Path) -> bool:
    """A Rerun recording whole to its footer (the manifest its writer ends it with): rerun's reader
    warns of a file without one and cannot open its store."""
    from rerun.chunk import RrdReader

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            RrdReader(path).store()
        except Exception:  # missing, truncated, not a recording: rerun raises several kinds
            return False
    return True


def record_or_problem(folder: Path) -> tuple[dict[str, Any] | None, str | None]:
    """The summary of a folder that holds a whole record, else None and why not: a run's summary,
    and for a successful run every file it names readable to its end (a truncated time series or
    recording is not a run)."""
    summary, problem = summary_or_problem(folder)
    if summary is None or summary["status"] != "ok":
        return summary, problem
    try:
        pq.read_table(folder / "timeseries.parquet")
    except Exception as error:  # missing, truncated, not Parquet: pyarrow raises several kinds
        return None, f"{folder / 'timeseries.parquet'} is missing or unreadable ({type(error).__name__})"
    if "recording_seconds" in summary and not recording_complete(folder / "recording.rrd"):
        return None, f"{folder / 'recording.rrd'} is missing or not whole (no Rerun footer)"
    return summary, None


def verified_summary(folder: Path) -> dict[str, Any] | None:
    return record_or_problem(folder)[0]


def same_run(params: object, config) -> bool:
    """Whether recorded `params` are `config`'s: every parameter (the sweep that made the run is none)."""

    def runs(p: object) -> object:
        return {k: v for k, v in p.items() if k != "sweep_id"} if isinstance(p, dict) else p

    return runs(params) == runs(strict(config.params()))


def complete_summary(out: Path, config) -> dict[str, object] | None:
    """The summary of the successful, whole run of exactly `config`'s parameters, made by this
    source on these packages (scenarios.versions), if DIR has one: that run is what simulating
    `config` here would give, bit for bit, its timings aside."""
    summary = verified_summary(out / "runs" / config.name)
    if summary is None or summary["status"] != "ok" or summary.get("versions") != package_versions():
        return None
    return summary if same_run(summary.get("params"), config) else None


def ended_summary(out: Path, config) -> dict[str, object] | None:
    """The summary of `config`'s run if its folder holds one of exactly its parameters, whole or failed."""
    summary = verified_summary(out / "runs" / config.name)
    return summary if summary is not None and same_run(summary.get("params"), config) else None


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
            # Dictionary encoding only where values repeat: on float columns it costs writing time
            # and makes the file larger (docs/design.md §8).
            categorical = [c for c in timeseries.columns if isinstance(timeseries[c].dtype, pd.CategoricalDtype)]
            with writing(final / "timeseries.parquet"):
                timeseries.to_parquet(staging / "timeseries.parquet", index=False, use_dictionary=categorical)
        if extras is not None:
            extras(staging)
        write_json(staging / "summary.json", summary)
        publish(staging, final)
    return final


def _is_whole_success(folder: Path) -> bool:
    summary = verified_summary(folder)
    return summary is not None and summary["status"] == "ok"


MEMBERS = "sweep_ids"  # a row's sweeps: the one that made its run (`sweep_id`) and every one that reused it


def result_row(summary: dict[str, object], sweeps: tuple[str, ...] = ()) -> dict[str, object]:
    """The flat table row of a summary: nested parts become JSON text or version columns; its
    sweeps are the one that made the run and `sweeps`, which reuse it (DIR/results merges a run's
    sweeps from every row written for it: `_write_results`)."""
    row = {k: v for k, v in strict(summary).items() if k not in NESTED}
    row[MEMBERS] = sorted({*([summary["sweep_id"]] if isinstance(summary.get("sweep_id"), str) else []), *sweeps})
    for package, version in cast(dict[str, str], summary.get("versions") or {}).items():
        row[f"version_{package}"] = version
    for key in ("params", "engine_settings"):
        row[f"{key}_json"] = json.dumps(strict(summary.get(key)), sort_keys=True, allow_nan=False)
    return row


def failed_at(summary: Mapping[str, object]) -> str:
    """The simulated time a failed run had reached when it raised (its `sim_time`) as " at T s", or
    nothing: an ok run, or a failed one that had not started or recorded none."""
    reached = summary.get("sim_time")
    started = isinstance(reached, (int, float)) and math.isfinite(reached)
    return f" at {reached:.2f} s" if summary.get("status") not in (None, "ok") and started else ""


def results_lock(out: Path) -> FileLock:
    out.mkdir(parents=True, exist_ok=True)
    return FileLock(out / LOCK)


def read_results(out: Path) -> pd.DataFrame:
    """DIR/results.parquet (empty if there is none); ResultsUnreadable if it is not a results table."""
    path = out / RESULTS_PARQUET
    if not path.exists():
        return pd.DataFrame({"run": pd.Series(dtype=str)})
    try:
        table = read_table(path)
    except Exception as error:  # truncated or not Parquet: pyarrow raises several kinds
        raise ResultsUnreadable(path, f"{type(error).__name__}: {error}") from None
    if "run" not in table.columns:
        raise ResultsUnreadable(path, "no 'run' column")
    return table


def append_results(out: Path, summaries: list[dict[str, object]], sweeps: dict[str, tuple[str, ...]] | None = None) -> pd.DataFrame:
    """Upsert rows (keyed by run name) into DIR/results.parquet and .csv, under the lock; a failed
    run's row does not replace the row of a complete run of the same name. `sweeps`: per run, the
    sweeps that reuse it (`result_row`)."""
    with interrupts_deferred(), results_lock(out):
        table = read_results(out)
        kept = [s for s in summaries if s["status"] == "ok" or not _is_whole_success(out / "runs" / str(s["run"]))]
        return _write_results(out, table, [result_row(s, (sweeps or {}).get(str(s["run"]), ())) for s in kept])


MAX_ROW_WAIT = 0.5  # [s] the longest a row waits for the next write: it is in the table within a second of its run's end


class ResultsAppender:
    """The rows of a matrix's or a sweep's runs into DIR/results as they end. The table is read and
    rewritten whole under the lock, which takes longer the more rows it holds (a third of a second
    at 800 rows): row by row, a sweep of thousands of runs spent more time writing it than running
    some engines. So rows that end soon after a write wait for the next one, so that writing takes
    at most `share` of the time, but never longer than `max_wait`: a thread of its own writes them
    then, whether another row comes or not. Leaving the block, on an error or an interrupt too,
    writes what waits; a process killed outright loses the rows of its last second, not their
    runs' folders, which --resume adds back to the table."""

    def __init__(self, out: Path, share: float = 0.1, max_wait: float = MAX_ROW_WAIT):
        self.out, self.share, self.max_wait = out, share, max_wait
        self._waiting: list[dict[str, object]] = []
        self._sweeps: dict[str, tuple[str, ...]] = {}  # of the waiting rows: the sweeps that reuse their runs
        self._next_write = -math.inf  # [s] perf_counter from which a row is written at once
        self._rows = threading.Condition()  # guards the waiting rows and the next write's time
        self._writing = threading.Lock()  # one write at a time, in order
        self._error: OutputNotWritable | None = None  # of the thread's last write, raised in the caller's
        self._open = True
        self._writer = threading.Thread(target=self._write_when_due, name="results-writer", daemon=True)
        self._writer.start()

    def add(self, summary: dict[str, object], reused_by: str | None = None) -> None:
        """The row of a run that ended, or of one that sweep `reused_by` reuses (its row then names that sweep too)."""
        if self._error is not None:
            raise self._error
        with self._rows:
            self._waiting.append(summary)
            if reused_by is not None:
                self._sweeps[str(summary["run"])] = (*self._sweeps.get(str(summary["run"]), ()), reused_by)
            due = time.perf_counter() >= self._next_write
            self._rows.notify()
        if due:
            self.flush()

    def flush(self) -> None:
        with interrupts_deferred(), self._writing:
            with self._rows:
                (rows, self._waiting), (sweeps, self._sweeps) = (self._waiting, []), (self._sweeps, {})
            if not rows:
                return
            start = time.perf_counter()
            try:
                append_results(self.out, rows, sweeps)
            except BaseException:
                with self._rows:
                    self._waiting[:0] = rows  # still waiting: the next write, or the caller, has them
                    for run, ids in sweeps.items():
                        self._sweeps[run] = (*ids, *self._sweeps.get(run, ()))
                raise
            end = time.perf_counter()
            with self._rows:
                self._next_write = end + min(self.max_wait, (end - start) * (1 - self.share) / self.share)

    def _write_when_due(self) -> None:
        with self._rows:
            while self._open:
                if not self._waiting:
                    self._rows.wait()
                    continue
                wait = self._next_write - time.perf_counter()
                if wait > 0:
                    self._rows.wait(wait)
                    continue
                self._rows.release()
                try:
                    self.flush()
                except OutputNotWritable as error:
                    self._error = error
                    return
                finally:
                    self._rows.acquire()

    def __enter__(self) -> ResultsAppender:
        return self

    def __exit__(self, *exception: object) -> None:
        with self._rows:
            self._open = False
            self._rows.notify()
        self._writer.join()
        self.flush()


def sweeps_of(table: pd.DataFrame) -> pd.Series:
    """Per row, the sweeps its run belongs to, as a sorted list: its `sweep_ids`, or for a row
    written without them (an earlier version's) the sweep that made it, its `sweep_id`."""

    def listed(ids: object) -> list[str] | None:
        return sorted(map(str, ids)) if isinstance(ids, (list, tuple, np.ndarray)) else None

    made = table["sweep_id"] if "sweep_id" in table else pd.Series(None, index=table.index, dtype=object)
    members = table[MEMBERS] if MEMBERS in table else pd.Series(None, index=table.index, dtype=object)
    return pd.Series(
        [listed(ids) if listed(ids) is not None else ([str(by)] if isinstance(by, str) else []) for ids, by in zip(members, made)],
        index=table.index,
        dtype=object,
    )


def in_sweep(table: pd.DataFrame, sweep_id: str) -> pd.Series:
    """The rows of the runs that belong to sweep `sweep_id` (`sweeps_of`)."""
    return sweeps_of(table).map(lambda ids: sweep_id in ids).astype(bool)


def _write_results(out: Path, table: pd.DataFrame, rows: list[dict[str, object]]) -> pd.DataFrame:
    if rows:
        new = pd.DataFrame(rows)
        # a run's sweeps are those of every row written for it: two sweeps that share a run both name it
        earlier = pd.concat([table[table["run"].isin(new["run"])], new], ignore_index=True) if len(table) else new
        merged = {run: sorted({i for ids in group for i in ids}) for run, group in sweeps_of(earlier).groupby(earlier["run"])}
        new = new.drop_duplicates("run", keep="last")  # one row per run, the latest
        new[MEMBERS] = new["run"].map(merged)
        table = pd.concat([table[~table["run"].isin(new["run"])], new], ignore_index=True) if len(table) else new
    table = table.sort_values("run", kind="stable").reset_index(drop=True)
    write_table(table, out / Path(RESULTS_PARQUET).stem)
    return table


def rebuild_results(out: Path) -> list[str]:
    """Add to the table the rows of the run folders that have none (runs whose process was
    interrupted before its row was written, or a table deleted); a table that is not one is set
    aside as results.parquet.unreadable-<time> and rebuilt. Returns the runs added."""
    with interrupts_deferred(), results_lock(out):
        try:
            table = read_results(out)
        except ResultsUnreadable as error:
            aside = out / f"{RESULTS_PARQUET}.unreadable-{time.strftime('%Y%m%dT%H%M%S')}"
            os.replace(out / RESULTS_PARQUET, aside)
            print(f"{RESULTS_PARQUET} is not a results table ({error.reason}): set aside as {aside.name}, rebuilt from the run folders")
            table = read_results(out)
        present = set(table["run"])
        folders = (
            sorted(p for p in (out / "runs").iterdir() if p.is_dir() and not p.name.startswith(".")) if (out / "runs").is_dir() else []
        )
        rows = []
        for folder in (p for p in folders if p.name not in present):
            summary, problem = record_or_problem(folder)
            if summary is not None and summary["run"] == folder.name:
                rows.append(result_row(summary))
            else:  # folders are published whole: this one is damaged or not a run's
                print(f"left out of the table: {problem or f'{folder} holds the summary of another run'}")
        if rows:
            _write_results(out, table, rows)
        return [str(r["run"]) for r in rows]


__all__ = [
    "MAX_ROW_WAIT",
    "MEMBERS",
    "OutputNotWritable",
    "RESULTS_CSV",
    "RESULTS_PARQUET",
    "ResultsAppender",
    "ResultsUnreadable",
    "append_results",
    "check_writable",
    "complete_summary",
    "ended_summary",
    "in_sweep",
    "read_results",
    "read_summary",
    "rebuild_results",
    "record_or_problem",
    "recording_complete",
    "result_row",
    "same_run",
    "sweeps_of",
    "summary_or_problem",
    "verified_summary",
    "write_run",
]
