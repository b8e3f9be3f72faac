"""What a sweep id names: DIR/sweeps/<sweep id>.json records the sweep's kind, its parameters and
the engines it has run, so that one id is one sweep. Taken again with other parameters, an id is
refused, saying what differs (or kept apart under an id of its own); with the same parameters it
is the same sweep, and new engines add their rows to its table, never replacing another engine's.
Every read and write of the records and tables happens under DIR/sweeps/.lock, so that sweeps
started at once into one folder never take one id for two sweeps or lose each other's rows
(docs/design.md §11)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import secrets
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from filelock import FileLock

from scenarios.files import json_text, read_table, strict, write_table, write_text
from scenarios.interrupts import interrupts_deferred
from scenarios.parameters import flatten

SWEEPS = "sweeps"  # DIR/sweeps/<sweep id>.{json,parquet,csv}
LOCK = ".lock"


class SweepIdTaken(ValueError):
    """The sweep id names another sweep (another kind, other parameters or engine settings)."""


@dataclass
class SweepRecord:
    sweep_id: str
    kind: str
    parameters: dict[str, Any]  # everything that determines its runs but the engine: its own, the scenario's, the controller's, ...
    engines: dict[str, dict[str, object]]  # engine -> its settings
    finished: list[str] = field(default_factory=list)  # engines whose table rows are complete

    def to_json(self) -> dict[str, object]:
        return {
            "sweep_id": self.sweep_id,
            "kind": self.kind,
            "parameters": self.parameters,
            "engines": self.engines,
            "finished": self.finished,
        }

    def differences(self, other: SweepRecord) -> list[str]:
        """What differs between two sweeps, one phrase each ("controller.com_gains.kp: 1600 there, 900 here")."""
        if self.kind != other.kind:
            return [f"kind: {self.kind} there, {other.kind} here"]
        there, here = flatten(self.parameters), flatten(other.parameters)
        found = [
            f"{_key(key)}: {_show(there.get(key))} there, {_show(here.get(key))} here"
            for key in sorted({*there, *here})
            if there.get(key) != here.get(key)
        ]
        for engine in sorted(set(self.engines) & set(other.engines)):
            a, b = flatten(self.engines[engine]), flatten(other.engines[engine])
            found += [
                f"engine.{key} ({engine}): {_show(a.get(key))} there, {_show(b.get(key))} here"
                for key in sorted({*a, *b})
                if a.get(key) != b.get(key)
            ]
        return found


def _key(key: str) -> str:
    """A parameter as --set names it (the run's scenario keys bare), or the sweep's own sweep.KEY."""
    return key.removeprefix("run.").removeprefix("scenario.")


def _show(value: object) -> str:
    return "unset" if value is None else json.dumps(value)


def record(sweep_id: str, kind: str, parameters: dict[str, object], engines: dict[str, dict[str, object]]) -> SweepRecord:
    return SweepRecord(sweep_id, kind, strict(parameters), strict(engines))


def folder(out: Path) -> Path:
    return out / SWEEPS


def table_stem(out: Path, sweep_id: str) -> Path:
    return folder(out) / sweep_id


def _path(out: Path, sweep_id: str) -> Path:
    return folder(out) / f"{sweep_id}.json"


@contextmanager
def locked(out: Path) -> Iterator[None]:
    folder(out).mkdir(parents=True, exist_ok=True)
    with interrupts_deferred(), FileLock(folder(out) / LOCK):
        yield


def read_record(out: Path, sweep_id: str) -> SweepRecord | None:
    """The record of a sweep id (None: there is none); ValueError, naming the file, for one that is not a record."""
    path = _path(out, sweep_id)
    try:
        data = json.loads(path.read_text())
        return SweepRecord(data["sweep_id"], data["kind"], data["parameters"], data["engines"], list(data.get("finished", [])))
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(
            f"{path} is not a sweep's record ({type(error).__name__}: {error}): move it away, or choose another --sweep-id"
        ) from None


def _write(out: Path, sweep: SweepRecord) -> None:
    write_text(_path(out, sweep.sweep_id), json_text(sweep.to_json()) + "\n")


def _taken_by_unknown(out: Path, sweep_id: str) -> bool:
    """A table without a record: a sweep of parameters nobody wrote down."""
    return any((folder(out) / f"{sweep_id}.{suffix}").exists() for suffix in ("parquet", "csv"))


def unique_id(prefix: str) -> str:
    """An id no other sweep has: the time to the second, and random hex for sweeps started in the same one."""
    return f"{prefix}-{time.strftime('%Y%m%dT%H%M%S')}-{secrets.token_hex(3)}"


def apart(sweep: SweepRecord) -> str:
    """The id a sweep whose id names another sweep is kept apart under: the id and a hash of what the sweep is."""
    digest = hashlib.sha1(json.dumps([sweep.kind, sweep.parameters], sort_keys=True).encode()).hexdigest()[:8]
    return f"{sweep.sweep_id}-{digest}"


def claim(out: Path, sweep: SweepRecord, keep_apart: bool = False) -> tuple[SweepRecord, bool]:
    """Take `sweep.sweep_id` for this sweep: recorded if new, the same sweep if it has the same
    kind, parameters and (for engines it has run) settings, its engines then added; else
    SweepIdTaken saying what differs, or with `keep_apart` the id `apart` gives. Returns the
    record as taken and whether the sweep was there before."""
    with locked(out):
        try:
            return _claim(out, sweep)
        except SweepIdTaken:
            if not keep_apart:
                raise
            return _claim(out, dataclasses.replace(sweep, sweep_id=apart(sweep)))


def _claim(out: Path, sweep: SweepRecord) -> tuple[SweepRecord, bool]:
    there = read_record(out, sweep.sweep_id)
    if there is None and not _taken_by_unknown(out, sweep.sweep_id):
        _write(out, sweep)
        return sweep, False
    differences = (
        there.differences(sweep) if there is not None else ["its table is there, with no record of its parameters (an earlier version's)"]
    )
    if differences or there is None:  # None comes with a difference above; said for the type checker
        raise SweepIdTaken(
            f"sweep id {sweep.sweep_id} names another sweep in {folder(out)}: "
            + "; ".join(differences)
            + ". Choose another --sweep-id, or pass --keep-apart to run this one under an id of its own"
        )
    there.engines |= sweep.engines
    _write(out, there)
    return there, True


def same_sweeps(out: Path, sweep: SweepRecord) -> Iterator[SweepRecord]:
    """The recorded sweeps that are `sweep` under another id (same kind and parameters, no engine
    setting differing), newest first; a record that cannot be read is named and passed over."""
    paths = sorted(folder(out).glob("*.json"), key=lambda p: p.stat().st_mtime, reverse=True) if folder(out).is_dir() else []
    for path in paths:
        try:
            there = read_record(out, path.stem)
        except ValueError as error:
            print(f"passed over: {error}")
            continue
        if there is not None and not there.differences(sweep):
            yield there


def to_resume(out: Path, sweep: SweepRecord) -> SweepRecord | None:
    """The sweep `--resume` without an id continues: of those with this one's parameters, the
    newest not finished on every engine asked for, else the newest."""
    found = list(same_sweeps(out, sweep))
    unfinished = [s for s in found if not set(sweep.engines) <= set(s.finished)]
    return (unfinished or found)[0] if found else None


def write_sweep_table(out: Path, sweep_id: str, table: pd.DataFrame) -> pd.DataFrame:
    """The sweep's table with these rows for their engines, the rows of its other engines kept;
    those engines marked finished in its record. Returns the whole table."""
    with locked(out):
        stem = table_stem(out, sweep_id)
        engines = set(table["engine"]) if "engine" in table else set()
        try:
            earlier = read_table(stem.with_name(f"{stem.name}.parquet"))
        except FileNotFoundError:
            earlier = table.iloc[:0]
        except Exception as error:  # truncated or not Parquet: pyarrow raises several kinds
            print(f"{stem}.parquet was unreadable ({type(error).__name__}): rewritten with this sweep's rows only")
            earlier = table.iloc[:0]
        kept = earlier[~earlier["engine"].isin(engines)] if "engine" in earlier else earlier.iloc[:0]
        whole = pd.concat([kept, table], ignore_index=True) if len(kept) else table
        order = list(dict.fromkeys([*earlier.get("engine", []), *table["engine"]]))
        whole = whole.sort_values(
            "engine", key=lambda engine: engine.map(order.index), kind="stable", ignore_index=True
        )  # engines where they were
        write_table(whole, stem)
        there = read_record(out, sweep_id)
        if there is not None:
            there.finished = sorted({*there.finished, *engines})
            _write(out, there)
        return whole


__all__ = [
    "SWEEPS",
    "SweepIdTaken",
    "SweepRecord",
    "apart",
    "claim",
    "read_record",
    "record",
    "same_sweeps",
    "table_stem",
    "to_resume",
    "unique_id",
    "write_sweep_table",
]
