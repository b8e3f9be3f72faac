"""Every reader survives a bad file, names it and goes on: the report rebuilding its tables from
summaries of the wrong types, a sweep table without the columns its figures read, validate
given a summary that is not one."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from commands.cli import main
from scenarios.summary_check import summary_problem

from .flat_runs import run_flat


@pytest.fixture(scope="module")
def flat_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("flat")
    assert run_flat(out, "--duration", "1.5") == 0
    return out / "runs" / "mujoco__flat__duration=1.5"


def copy_with(flat_run: Path, out: Path, name: str, changes: dict[str, object]) -> Path:
    folder = out / "runs" / name
    shutil.copytree(flat_run, folder)
    summary = json.loads((folder / "summary.json").read_text())
    (folder / "summary.json").write_text(json.dumps({**summary, "run": name, **changes}))
    return folder


def test_the_report_names_summaries_of_the_wrong_types_and_leaves_them_out(flat_run, tmp_path, capsys):
    out = tmp_path / "out"
    copy_with(flat_run, out, "mujoco__flat", {})
    bad: dict[str, dict[str, object]] = {
        "mujoco__flat__seed=1": {"fell": "no"},
        "mujoco__flat__seed=2": {"seed": "one"},
        "mujoco__flat__seed=3": {"params": {"controller": 5}},
    }
    for name, changes in bad.items():
        copy_with(flat_run, out, name, changes)
    assert main(["report", "--out", str(out)]) == 0  # no results.parquet: the tables are rebuilt from the summaries
    markdown = (out / "report" / "report.md").read_text()
    for name, problem in zip(
        bad, ("fell is 'no', not true, false or null", "seed is 'one', not a whole number", "params.controller is 5, not a mapping")
    ):
        assert f"runs/{name}/summary.json is not a run's summary: {problem}" in markdown
    assert "FELL" not in markdown and "1 runs" in markdown


def test_a_sweep_table_without_the_columns_its_figures_read_is_named_and_left_out(flat_run, tmp_path):
    out = tmp_path / "out"
    copy_with(flat_run, out, "mujoco__flat", {})
    (out / "sweeps").mkdir()
    pd.DataFrame({"engine": ["mujoco"], "obstacle_height": [0.01]}).to_parquet(out / "sweeps" / "obstacle-height-x.parquet")
    pd.DataFrame({"engine": ["mujoco"]}).to_parquet(out / "sweeps" / "push-envelope-y.parquet")
    assert main(["report", "--out", str(out)]) == 0
    markdown = (out / "report" / "report.md").read_text()
    assert (
        "sweeps/obstacle-height-x.parquet lacks the column(s) survived, status, fell, fall_time of a obstacle sweep table: not shown."
        in markdown
    )
    assert "sweeps/push-envelope-y.parquet lacks the column(s) direction_deg, moment, largest_recovered_impulse, censored" in markdown


def test_validate_names_a_summary_that_is_not_one_and_runs_the_flat_run_itself(flat_run, tmp_path, capsys):
    out = tmp_path / "out"
    folder = copy_with(flat_run, out, "mujoco__flat", {})
    (folder / "summary.json").write_text("[]")
    assert main(["validate", "--engine", "mujoco", "--out", str(out), "--duration", "1.5", "--configurations", "1"]) == 0
    assert (
        f"{folder / 'summary.json'} is not a run's summary: a list, not a mapping: a 1.5 s flat run of mujoco instead"
        in capsys.readouterr().out
    )
    closed = pd.read_parquet(out / "validation" / "closed_loop.parquet")
    assert closed["status"].tolist() == ["ok"] and closed["duration"].tolist() == [1.5]


def test_every_summary_the_runner_writes_passes_the_check(flat_run: Path) -> None:
    """What the runner writes is what the readers trust: a field added to summaries is declared."""
    summary = json.loads((flat_run / "summary.json").read_text())
    assert summary_problem(summary) is None
