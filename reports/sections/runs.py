"""What the sections that list runs share: a run's outcome in a word or two, a figure of it as a
cell ("invalid" for a run that failed a validity gate), and a table of one row per run (its robot
first when the folder has runs of another robot than the paper biped)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import pandas as pd

from scenarios.results import failed_at

from .. import controllers, paper
from ..document import NA, Block, Paragraph, Table, fmt
from ..folder import ResultsFolder, invalid
from ..robots import robot_of

Row = dict[str, object]
Column = tuple[str, Callable[[Row], object], str]  # its heading, its value of a row, the value's format


def outcome(row: Row) -> str:
    """ok, FELL or failed, and what of its disturbance did not happen (its figures are not of one)."""
    if row.get("status") not in (None, "ok"):
        return f"{row.get('status')}{failed_at(row)}: {row.get('error') or 'no error recorded'}"
    if invalid(row):
        return f"INVALID: {row.get('invalid_reasons') or 'a validity gate failed'}"
    missed = row.get("disturbance_missed")
    missed = f" ({missed}: NOT the scenario's disturbance)" if isinstance(missed, str) else ""
    if paper.flag(row, "fell"):
        return f"FELL at {fmt(row.get('fall_time'), '{:.2f}')} s{missed}"
    return f"ok{missed}" if row.get("status") == "ok" else NA


def published(row: Row, value: object, spec: str) -> str:
    """A run's figure as a cell: "invalid" for a run that failed a validity gate."""
    return "invalid" if invalid(row) else fmt(value, spec)


def ordered_rows(folder: ResultsFolder) -> list[Row]:
    """The results table's rows by robot, scenario, then engine (each in the folder's order), then run."""
    engines = {e: i for i, e in enumerate(folder.engines())}
    robots = {r: i for i, r in enumerate(folder.robots())}
    rows = folder.table.to_dict("records")
    return sorted(
        rows,
        key=lambda r: (
            robots.get(robot_of(r), len(robots)),
            str(r.get("scenario")),
            engines.get(str(r.get("engine")), len(engines)),
            str(r.get("run")),
        ),
    )


def controller(row: Row) -> str:
    return f"{controllers.law(row)} ({controllers.kernel(row)})"


def run_table(folder: ResultsFolder, columns: Sequence[Column]) -> pd.DataFrame:
    """One row per run; a robot column when the folder has the robot axis (ResultsFolder.robot_axis),
    a controller column (law and kernel) when the runs do not all share one."""
    rows = ordered_rows(folder)
    mixed = len({controller(r) for r in rows}) > 1
    robots = ["robot"] if folder.robot_axis else []
    records = [
        {
            **({"robot": robot_of(r)} if robots else {}),
            "engine": fmt(r.get("engine")),
            "scenario": fmt(r.get("scenario")),
            **({"controller": controller(r)} if mixed else {}),
            **{name: fmt(get(r), spec) if get is outcome else published(r, get(r), spec) for name, get, spec in columns},
        }
        for r in rows
    ]
    heads = [*robots, "engine", "scenario", *(["controller"] if mixed else []), *(name for name, _, _ in columns)]
    return pd.DataFrame(records, columns=heads)


def runs_or_why_none(folder: ResultsFolder, table: pd.DataFrame, caption: str) -> Block:
    """`table` of the folder's runs, or, when it has none but its sweeps' (whose points their own
    section shows), a sentence that says so: never a table without rows."""
    if folder.table.empty:
        where = f"no runs besides its sweeps' {folder.swept}, in the sweeps' section" if folder.swept else "no runs"
        return Paragraph(f"{caption}: this folder has {where}.")
    return Table(table, caption)


__all__ = ["Column", "Row", "controller", "ordered_rows", "outcome", "published", "run_table", "runs_or_why_none"]
