"""Where runs land: DIR/runs/<run>/{summary.json, timeseries.parquet} and one row per run in
DIR/results.{parquet,csv}. Every file is written to a temporary name and renamed into place, so a
crash leaves the previous state, never half a run."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from reports.tables import write_table

RESULTS_PARQUET, RESULTS_CSV = "results.parquet", "results.csv"
NESTED = ("params", "versions", "engine_settings")


class OutputNotWritable(OSError):
    """The output folder cannot be created or written."""


def check_writable(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-check-"):
            pass
    except OSError as error:
        raise OutputNotWritable(f"cannot write to output folder {str(out)!r}: {error.strerror or error}") from error


def _json_default(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def write_run(
    out: Path,
    summary: dict[str, object],
    timeseries: pd.DataFrame | None,
    extras: Callable[[Path], None] | None = None,
) -> Path:
    """The run's folder, complete or not at all; `extras` writes more files into it first (and may
    add to the summary, which is written last)."""
    runs = out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    name = str(summary["run"])
    staging = Path(tempfile.mkdtemp(prefix=f".{name}.", dir=runs))
    try:
        if timeseries is not None:
            timeseries.to_parquet(staging / "timeseries.parquet", index=False)
        if extras is not None:
            extras(staging)
        (staging / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
        final = runs / name
        retired = None
        if final.exists():
            retired = Path(tempfile.mkdtemp(prefix=f".{name}.old.", dir=runs))
            os.replace(final, retired / name)
        os.replace(staging, final)
        if retired is not None:
            shutil.rmtree(retired)
        return final
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def is_complete(out: Path, config) -> bool:
    """The run's folder holds a successful run of exactly these parameters."""
    folder = out / "runs" / config.name
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    same = summary.get("params") == json.loads(json.dumps(config.params(), default=_json_default))
    return same and summary.get("status") == "ok" and (folder / "timeseries.parquet").exists()


def result_row(summary: dict[str, object]) -> dict[str, object]:
    """The flat table row of a summary: nested parts become JSON text or version columns."""
    row = {k: v for k, v in summary.items() if k not in NESTED}
    for package, version in dict(summary.get("versions") or {}).items():
        row[f"version_{package}"] = version
    for key in ("params", "engine_settings"):
        row[f"{key}_json"] = json.dumps(summary.get(key), default=_json_default, sort_keys=True)
    return row


def append_results(out: Path, summaries: list[dict[str, object]]) -> pd.DataFrame:
    """Upsert rows (keyed by run name) into DIR/results.parquet and .csv."""
    new = pd.DataFrame([result_row(s) for s in summaries])
    path = out / RESULTS_PARQUET
    if path.exists():
        old = pd.read_parquet(path)
        table = pd.concat([old[~old["run"].isin(new["run"])], new], ignore_index=True)
    else:
        table = new
    table = table.sort_values("run", kind="stable").reset_index(drop=True)
    write_table(table, out / Path(RESULTS_PARQUET).stem)
    return table
