"""A results folder as the report reads it: the results table, each run's summary and time series,
the validation tables (each robot's, with its `robot` column), and what is missing. Nothing here
raises for a missing or broken file: it becomes a note, and the report says what is missing
instead of failing. Every run is of one robot (`robot_of`): what shows runs side by side shows one
robot's at a time."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from backends import ENGINES
from core_controller.robots import DEFAULT_ROBOT, ROBOTS
from experiments.validation import TABLES as VALIDATION_TABLES
from experiments.validation import validation_folder
from scenarios.files import read_table
from scenarios.naming import run_name
from scenarios.results import (
    RESULTS_PARQUET,
    ResultsUnreadable,
    failed_at,
    read_results,
    read_summary,
    result_row,
    summary_or_problem,
    sweeps_of,
)

from . import controllers, paper
from .document import same
from .robots import robot_name, robot_of


@dataclass
class Run:
    name: str
    row: dict[str, object]  # the results-table row
    folder: Path
    columns: tuple[str, ...] | None = None  # of the time series to read (a 300 s run has 300k rows); None: all

    @property
    def engine(self) -> str:
        return str(self.row.get("engine"))

    @property
    def scenario(self) -> str:
        return str(self.row.get("scenario"))

    @property
    def robot(self) -> str:
        return robot_of(self.row)

    @cached_property
    def summary(self) -> dict | None:
        return read_summary(self.folder)

    @property
    def has_timeseries(self) -> bool:
        """Without reading it: its Parquet footer is readable."""
        try:
            pq.read_schema(self.folder / "timeseries.parquet")
            return True
        except Exception:
            return False

    @cached_property
    def timeseries(self) -> pd.DataFrame | None:
        path = self.folder / "timeseries.parquet"
        try:
            names = pq.read_schema(path).names
            return read_table(path, columns=names if self.columns is None else [c for c in self.columns if c in names])
        except Exception:  # missing, truncated or unreadable: the run is reported without plots
            return None

    @property
    def series(self) -> pd.DataFrame:
        """The time series of a run that is plotted, which has one (ResultsFolder.runs_of)."""
        if self.timeseries is None:
            raise ValueError(f"run {self.name}: no readable time series to plot")
        return self.timeseries


@dataclass
class ResultsFolder:
    out: Path
    table: pd.DataFrame
    runs: dict[str, Run]
    validation: dict[str, pd.DataFrame]
    notes: list[str] = field(default_factory=list)  # what is missing or broken, one sentence each
    swept: int = 0  # rows of sweep points, reported from their sweeps' tables (reports.sweeps), not as runs

    def recorded_rows(self) -> list[dict[str, object]]:
        """Each run's row as its summary.json says it, or the results table's where that cannot be
        read (`load` notes which, and which disagree with the table)."""
        return [result_row(run.summary) if run.summary is not None else run.row for run in self.runs.values()]

    def scenarios(self) -> list[str]:
        return sorted(self.table["scenario"].dropna().astype(str).unique()) if "scenario" in self.table else []

    def engines(self) -> list[str]:
        """The engines of the folder's runs: the registered ones in their order, then any other.
        An engine the folder never ran is not in it (nor missing from it)."""
        found = set(self.table["engine"].dropna().astype(str)) if "engine" in self.table else set()
        return [*(e for e in ENGINES if e in found), *sorted(found - set(ENGINES))]

    def robots(self) -> list[str]:
        """The robots of the folder's runs: the known ones in their order, then any other."""
        found = {robot_of(row) for row in self.table.to_dict("records")}
        return [*(r for r in ROBOTS if r in found), *sorted(found - set(ROBOTS))]

    @property
    def robot_axis(self) -> bool:
        """Whether the tables and figures name each run's robot: they do unless every run is the paper biped's."""
        return any(robot != DEFAULT_ROBOT for robot in self.robots())

    def label(self, robot: str, text: str) -> str:
        """A caption or heading of one robot's figure: the robot named first when the folder has the robot axis."""
        return f"{robot_name(robot)}: {text}" if self.robot_axis else text

    def _plotted(self, scenario: str, robot: str) -> list[Run]:
        """A robot's WBOS runs of a scenario that have a time series (the other laws are compared in
        tables, reports.controllers; the previous default's gains in the paper's, paper)."""
        return [
            r
            for r in self.runs.values()
            if r.scenario == scenario
            and r.robot == robot
            and controllers.law(r.row) == controllers.REFERENCE_LAW
            and not paper.is_previous_default(r.row)
            and r.timeseries is not None
            and len(r.timeseries)
        ]

    def runs_of(self, scenario: str, robot: str = DEFAULT_ROBOT) -> list[Run]:
        """One valid WBOS run per engine of a robot's scenario that has a time series (by `preference`),
        in engine order: a figure never draws a run that failed a validity gate (`invalid_runs_of`)."""
        order = {e: i for i, e in enumerate(self.engines())}
        runs = [r for r in self._plotted(scenario, robot) if not invalid(r.row)]
        chosen: dict[str, Run] = {}
        for run in sorted(runs, key=lambda r: preference(r.row)):
            chosen.setdefault(run.engine, run)
        return sorted(chosen.values(), key=lambda r: order.get(r.engine, len(order)))

    def invalid_runs_of(self, scenario: str, robot: str = DEFAULT_ROBOT) -> list[str]:
        """A robot's WBOS runs of a scenario that a figure would draw but for a validity gate they failed."""
        return sorted(r.name for r in self._plotted(scenario, robot) if invalid(r.row))


def invalid(row: Mapping[str, object]) -> bool:
    """A run (or measurement) whose state failed a validity gate (docs/design.md §7): none of its
    figures is shown as a number."""
    valid = row.get("valid")
    return isinstance(valid, (bool, np.bool_)) and not valid


def preference(row: Mapping[str, object]) -> tuple[bool, bool, float]:
    """Which of an engine's runs of a robot's scenario stands for it, first first: the run of the
    scenario's defaults (named <engine>__<scenario>, and the robot's key for another robot than
    the paper biped), then the compiled kernel's, then the longest."""
    default_name = run_name(str(row.get("engine")), str(row.get("scenario")), "", {}, robot=robot_of(row))
    return (str(row.get("run")) != default_name, controllers.kernel(row) != "compiled", -(paper.number(row, "sim_time") or 0.0))


def load(out: Path, columns: tuple[str, ...] | None = None) -> ResultsFolder:
    """The folder's runs; `columns` are the time-series columns the caller will read."""
    notes: list[str] = []
    table = _read_table(out, notes)
    # sweep points are reported from their sweep tables (reports.sweeps), not as bench runs; those that failed are named here
    swept = set(table.loc[sweeps_of(table).map(bool).astype(bool), "run"]) if "run" in table else set()
    if swept:
        notes += failed_sweep_runs(table[table["run"].isin(swept)])
    table = table[~table["run"].isin(swept)].reset_index(drop=True) if swept else table
    runs: dict[str, Run] = {}
    for row in table.to_dict("records"):
        name = str(row.get("run"))
        folder = out / "runs" / name
        runs[name] = Run(name, row, folder, columns)
        if not folder.is_dir():
            notes.append(f"run {name} is in {RESULTS_PARQUET} but its folder runs/{name}/ is missing: no plots for it.")
            continue
        if row.get("status") == "ok" and not runs[name].has_timeseries:
            notes.append(f"run {name}: runs/{name}/timeseries.parquet is missing or unreadable: no plots for it.")
        notes += _summary_notes(runs[name])
    on_disk = {p.name for p in (out / "runs").iterdir() if p.is_dir() and not p.name.startswith(".")} if (out / "runs").is_dir() else set()
    for name in sorted(on_disk - set(runs) - swept):
        notes.append(f"folder runs/{name}/ has no row in {RESULTS_PARQUET}: not in the tables.")
    if not runs:
        notes.append(f"no runs in this folder besides the sweeps' {len(swept)}." if swept else "no runs in this folder.")
    results = ResultsFolder(out, table, runs, _read_validation(out, list(ROBOTS), notes), notes, len(swept))
    present = {(r.robot, r.engine, r.scenario) for r in runs.values()}
    for robot in results.robots():
        of_robot = f"{robot_name(robot)}'s " if results.robot_axis else ""
        for scenario in sorted({r.scenario for r in runs.values() if r.robot == robot}):
            for engine in results.engines():
                if (robot, engine, scenario) not in present:
                    notes.append(
                        f"run {run_name(engine, scenario, '', {}, robot=robot)} is missing: "
                        f"no {engine} run of {of_robot}scenario {scenario} in this folder."
                    )
    return results


def _summary_notes(run: Run) -> list[str]:
    """What is wrong with a run's summary.json: unreadable, or saying other than its row of the results table."""
    summary, problem = summary_or_problem(run.folder)
    if summary is None:
        return [f"run {run.name}: {problem}: its figures are only those of {RESULTS_PARQUET}."]
    told = result_row(summary)
    differ = [key for key in dict.fromkeys([*told, *run.row]) if not same(told.get(key), run.row.get(key))]
    if not differ:
        return []
    shown = ", ".join(differ[:8]) + (f" and {len(differ) - 8} more" if len(differ) > 8 else "")
    return [f"run {run.name}: runs/{run.name}/summary.json disagrees with its row of {RESULTS_PARQUET} on {shown}."]


def failed_sweep_runs(points: pd.DataFrame) -> list[str]:
    """A sentence per sweep whose runs failed (an error, not a fall), naming them: such a point
    measured nothing, and the sweep counts it as invalid."""
    failed = points[points["status"] != "ok"] if "status" in points else points.iloc[:0]
    failed = failed.assign(sweep=sweeps_of(failed)).explode("sweep")  # a run shared by sweeps is named in each
    return [
        f"sweep {sweep_id}: {len(runs)} run(s) failed (an error, not a fall; the sweep counts them invalid): "
        f"{', '.join(map(str, runs['run']))}; the first error{failed_at(runs.iloc[0])}: "
        f"{runs['error'].iloc[0] if 'error' in runs else 'none recorded'}"
        for sweep_id, runs in failed.groupby("sweep", sort=True)
    ]


def _read_table(out: Path, notes: list[str]) -> pd.DataFrame:
    """results.parquet; without it, the rows rebuilt from the run folders' summaries."""
    try:
        table = read_results(out)
        if (out / RESULTS_PARQUET).exists():
            return table
        notes.append(f"{RESULTS_PARQUET} is missing: the tables are rebuilt from runs/*/summary.json.")
    except ResultsUnreadable as error:
        notes.append(f"{RESULTS_PARQUET} is unreadable ({error.reason}): the tables are rebuilt from runs/*/summary.json.")
    rows = []
    for summary_path in sorted((out / "runs").glob("*/summary.json")):
        summary, problem = summary_or_problem(summary_path.parent)
        if summary is None:
            notes.append(f"{problem}: left out of the tables.")
        else:
            rows.append(result_row(summary))
    return pd.DataFrame(rows)


def _read_validation(out: Path, robots: list[str], notes: list[str]) -> dict[str, pd.DataFrame]:
    """Each validation table, every robot's rows in it (a `robot` column first)."""
    found: dict[str, list[pd.DataFrame]] = {}
    for robot in robots:
        for name in VALIDATION_TABLES:
            path = validation_folder(out, robot) / f"{name}.parquet"
            if not path.exists():
                continue
            try:
                table = read_table(path)
            except Exception as error:
                notes.append(f"{path.relative_to(out)} is unreadable ({type(error).__name__}).")
                continue
            found.setdefault(name, []).append(
                pd.concat([pd.Series(robot, index=table.index, name="robot"), table.drop(columns="robot", errors="ignore")], axis=1)
            )
    return {name: pd.concat(parts, ignore_index=True) for name, parts in found.items()}
