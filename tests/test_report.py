"""The report of a results folder made of a short real run, written the way the runner writes."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pytest

from core_controller.controller import ControllerParams
from core_controller.tasks import Gains
from reports.paper import FIGURES, PREVIOUS_LABEL, is_previous_default
from reports.report import build_report
from scenarios.config import RunConfig
from scenarios.definitions import Push, get_scenario
from scenarios.results import RESULTS_PARQUET, append_results, write_run
from scenarios.runner import RunFailed, RunResult, failed_summary, simulate

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("report")]

FLAT = dataclasses.replace(get_scenario("flat"), duration=2.0)


@pytest.fixture(scope="module")
def run() -> RunResult:
    return simulate(RunConfig("mujoco", FLAT), progress=False)


@pytest.fixture
def out(run: RunResult, tmp_path: Path) -> Path:
    write_run(tmp_path, run.summary, run.timeseries)
    append_results(tmp_path, [run.summary])
    return tmp_path


def table_rows(markdown: str, caption: str) -> list[list[str]]:
    """The body rows of the Markdown table under `caption`."""
    lines = markdown.split(f"**{caption}**", 1)[1].strip().splitlines()
    rows = []
    for line in lines[2:]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split(" | ")])
    return rows


RUNS = "One row per run (results.parquet)"


def test_table_is_built_from_the_results_files_and_follows_them(run: RunResult, out: Path) -> None:
    paths = build_report(out)
    markdown = paths["markdown"].read_text()
    [row] = table_rows(markdown, RUNS)
    steps = run.summary["steps"]
    assert steps > 0
    assert row[:6] == ["mujoco", "flat", "ok", "2.0", str(steps), f"{steps / 2:.1f}"]
    assert row[6] == f"{run.summary['swing_time_mean']:.4f}"
    html = paths["html"].read_text()
    assert html.count("data:image/png;base64,") >= 4  # figs. 3, 4, 5, 6 from the flat run
    assert "wbos-bench run --engine mujoco --scenario flat --duration 2 --out DIR" in markdown

    changed = {**run.summary, "steps": 4321, "swing_time_mean": 0.1234}
    append_results(out, [changed])  # the results table changes; the run folder does not
    markdown = build_report(out)["markdown"].read_text()
    [row] = table_rows(markdown, RUNS)
    assert row[4:7] == ["4321", "2160.5", "0.1234"]
    paper = {
        r[1]: r
        for r in table_rows(markdown, next(line[2:-2] for line in markdown.splitlines() if line.startswith("**The paper's figures")))
    }
    strides = 4321 / 2 * 300 / run.summary["sim_time"]  # a 2 s run's count is an extrapolation to 300 s: said so, not judged
    extrapolated = f"(extrapolated from a {run.summary['sim_time']:.3g} s run)"
    assert paper["strides in 300 s (the paper's 717 'steps')"][3:] == ["717", f"{strides:.4g} {extrapolated}", "n/a", "+/- 10 %", "n/a"]
    assert paper["swings in 300 s (our 'steps')"][4] == f"{2 * strides:.4g} {extrapolated}"
    assert paper["mean swing time, alpha 0.2 m"][3:6] == ["0.158", "0.1234", f"{0.1234 - 0.158:+.4g}"]


def test_a_run_of_the_papers_300_s_gives_its_counts_as_they_are_and_judged(run: RunResult, out: Path) -> None:
    append_results(out, [{**run.summary, "sim_time": 300.0, "steps": 1450}])
    strides = paper_rows(build_report(out)["markdown"].read_text())["flat: strides in 300 s (the paper's 717 'steps')"]
    assert strides[3:] == ["717", "725", "+8", "+/- 10 %", "all"]


def paper_rows(markdown: str) -> dict[str, list[str]]:
    """The paper table's rows by "scenario: figure"."""
    caption = next(line[2:-2] for line in markdown.splitlines() if line.startswith("**The paper's figures"))
    return {f"{row[0]}: {row[1]}": row for row in table_rows(markdown, caption)}


@pytest.mark.parametrize(
    ("figures", "judged"),
    [
        (
            {"swing_time_mean": 0.1234, "com_z_band": 0.0011},
            {"flat: mean swing time, alpha 0.2 m": "none", "flat: z_CoM band (0.9 m desired)": "all"},
        ),
        (
            {"swing_time_mean": 0.1700, "com_z_band": 0.0013},
            {"flat: mean swing time, alpha 0.2 m": "all", "flat: z_CoM band (0.9 m desired)": "none"},
        ),
        ({"fell": True}, {"flat: no fall": "none"}),
    ],
)
def test_the_paper_table_says_which_engines_are_within_each_tolerance(run: RunResult, out: Path, figures: dict, judged: dict) -> None:
    append_results(out, [{**run.summary, **figures}])
    rows = paper_rows(build_report(out)["markdown"].read_text())
    for figure, within in judged.items():
        assert rows[figure][-1] == within, rows[figure]
    assert rows["flat: mean swing time, alpha 0.2 m"][-2] == "+/- 10 %"
    assert rows["flat: z_CoM band (0.9 m desired)"][-2] == "at most the paper's"
    assert rows["push: steps to recover"][-2:] == ["", ""]  # text: shown, not judged
    assert rows["push: recovered"][-1] == "n/a"  # no push run in this folder


def test_runs_with_the_previous_default_gains_are_shown_apart_beside_the_paper(run: RunResult, out: Path) -> None:
    swing = dataclasses.replace(ControllerParams().swing, profile="paper", step_delay=0.0)
    previous = RunConfig("mujoco", FLAT, controller=dataclasses.replace(ControllerParams(), com_gains=Gains(400.0, 40.0), swing=swing))
    half = RunConfig("mujoco", FLAT, controller=dataclasses.replace(ControllerParams(), com_gains=Gains(400.0, 40.0)))
    assert not is_previous_default({"params_json": json.dumps(half.params())})  # all of the previous defaults, not some
    assert previous.name != run.summary["run"]
    append_results(out, [{**run.summary, "run": previous.name, "params": previous.params(), "com_z_band": 0.0017}])
    markdown = build_report(out)["markdown"].read_text()
    before = {r[1]: r for r in table_rows(markdown, f"The same figures before: runs with {PREVIOUS_LABEL} (docs/design.md §3)")}
    assert set(before) == {f.label for f in FIGURES if f.scenario == "flat"}  # only the scenarios it ran
    assert before["z_CoM band (0.9 m desired)"][3:5] == ["1.2", "1.7"] and before["z_CoM band (0.9 m desired)"][-1] == "none"
    now = paper_rows(markdown)["flat: z_CoM band (0.9 m desired)"]
    assert now[4] == f"{1000 * run.summary['com_z_band']:.4g}"  # the current default's run, not the previous one


def test_one_run_per_engine_stands_for_a_scenario_the_defaults_then_the_compiled_kernel(run: RunResult, out: Path) -> None:
    python = RunConfig("mujoco", FLAT, controller=dataclasses.replace(ControllerParams(), kernel="python"))
    append_results(
        out, [{**run.summary, "run": python.name, "params": python.params(), "controller_kernel": "python", "com_z_band": 0.0017}]
    )
    band = paper_rows(build_report(out)["markdown"].read_text())["flat: z_CoM band (0.9 m desired)"]
    assert band[4] == f"{1000 * run.summary['com_z_band']:.4g}"  # the compiled kernel's run
    default = RunConfig("mujoco", get_scenario("flat"))
    assert default.name == "mujoco__flat"
    append_results(out, [{**run.summary, "run": default.name, "params": default.params(), "com_z_band": 0.0011}])
    band = paper_rows(build_report(out)["markdown"].read_text())["flat: z_CoM band (0.9 m desired)"]
    assert band[4] == "1.1"  # the run of the scenario's defaults, whatever else ran


def test_a_missing_run_is_named_not_fatal(out: Path) -> None:
    name = "mujoco__flat__duration=2"
    shutil.rmtree(out / "runs" / name)
    markdown = build_report(out)["markdown"].read_text()
    assert f"run {name} is in results.parquet but its folder runs/{name}/ is missing" in markdown
    assert "pybullet__flat is missing" not in markdown  # an engine this folder never ran is not a missing run
    assert table_rows(markdown, RUNS)[0][:3] == ["mujoco", "flat", "ok"]  # the row is still reported
    assert "No run has a time series: no figures." in markdown

    (out / RESULTS_PARQUET).unlink()
    markdown = build_report(out)["markdown"].read_text()
    assert "results.parquet is missing" in markdown


def test_a_folder_of_sweep_points_alone_says_so_in_place_of_tables_without_rows(run: RunResult, tmp_path: Path) -> None:
    swept = {**run.summary, "sweep_id": "obstacle-height-t"}
    write_run(tmp_path, swept, run.timeseries)
    append_results(tmp_path, [swept])
    markdown = build_report(tmp_path)["markdown"].read_text()
    for caption in (
        RUNS,
        "Where each control tick's time goes (the engine's steps, the controller, the rest of the loop) and the real-time factor",
        "Packages, as each run recorded them",
        "Engines: version and solver settings",
    ):
        assert f"**{caption}**" not in markdown
        assert f"{caption}: this folder has no runs besides its sweeps' 1, in the sweeps' section." in markdown


def test_failed_and_fallen_runs_are_shown_as_such(run: RunResult, out: Path) -> None:
    failed = failed_summary(RunConfig("dart", FLAT), RuntimeError("engine exploded"))
    raised = RunFailed(1.5)
    raised.__cause__ = RuntimeError("solver diverged")
    midway = failed_summary(RunConfig("drake", FLAT), raised)
    fell = {**run.summary, "run": "pybullet__flat", "engine": "pybullet", "fell": True, "fall_time": 1.234}
    walked = {**run.summary, "run": "drake__flat", "engine": "drake"}
    write_run(out, failed, None)
    write_run(out, fell, run.timeseries)
    write_run(out, walked, run.timeseries)
    write_run(out, midway, None)
    append_results(out, [failed, fell, walked, midway])
    markdown = build_report(out)["markdown"].read_text()
    rows = {r[0]: r for r in table_rows(markdown, RUNS)}
    assert rows["dart"][2] == "failed: RuntimeError: engine exploded"
    assert rows["dart"][4] == "n/a"  # a failed run has no figures: n/a, not an error
    assert rows["pybullet"][2] == "FELL at 1.23 s"
    assert [r[2] for r in table_rows(markdown, RUNS) if r[2].startswith("failed at")] == ["failed at 1.50 s: RuntimeError: solver diverged"]
    assert f"run {failed['run']}: failed: RuntimeError: engine exploded" in markdown
    assert "is missing" not in markdown  # every engine of the scenario has its row


def test_runs_that_differ_only_in_their_seed_are_summarised_over_the_seeds(run: RunResult, tmp_path: Path) -> None:
    summaries = []
    for seed, steps in ((0, 10), (1, 12), (2, 14)):
        params = {**run.summary["params"], "seed": seed}
        summaries.append({**run.summary, "run": f"mujoco__flat__seed={seed}", "seed": seed, "steps": steps, "params": params})
    other = {**run.summary, "run": "mujoco__flat__dt=0.0005", "steps": 99, "params": {**run.summary["params"], "dt": 0.0005}}
    for summary in (*summaries, other):
        write_run(tmp_path, summary, run.timeseries)
    append_results(tmp_path, [*summaries, other])
    markdown = build_report(tmp_path)["markdown"].read_text()
    [row] = table_rows(markdown, "Runs that differ only in their seed: mean +- standard deviation [min, max] over the seeds")
    assert row[:4] == ["mujoco", "flat", "0,1,2", "0 of 3"]
    assert row[4] == "12 +- 2 [10, 14]"  # the run with another dt is not one of the seeds


def test_no_seed_summary_without_seeds(out: Path) -> None:
    assert "Across seeds" not in build_report(out)["markdown"].read_text()


def test_a_run_that_failed_a_validity_gate_shows_no_figure(run: RunResult, out: Path) -> None:
    assert run.summary["valid"] is True and run.summary["invalid_reasons"] is None
    append_results(out, [{**run.summary, "valid": False, "invalid_reasons": "base quaternion norm off by 3.0e-05 (> 1e-06)"}])
    markdown = build_report(out)["markdown"].read_text()
    [row] = table_rows(markdown, RUNS)
    assert row[2] == "INVALID: base quaternion norm off by 3.0e-05 (> 1e-06)"
    assert row[3:] == ["invalid"] * (len(row) - 3)
    assert all(r[4] == "invalid" for r in paper_rows(markdown).values() if r[0] == "flat")
    assert "run mujoco__flat__duration=2: INVALID" in markdown
    for figure in ("Fig. 3", "Fig. 4", "Fig. 5", "Fig. 6"):  # drawn from no INVALID run, and the caption says so
        assert f"![{figure}" not in markdown
        said = f"{figure}: no run to draw. Not drawn, INVALID (a validity gate failed; the tables say which): mujoco__flat__duration=2."
        assert said in markdown


def test_fig_8_draws_no_invalid_run_and_says_when_each_push_came(tmp_path: Path) -> None:
    push = dataclasses.replace(get_scenario("push"), duration=2.5, push=Push(time=1.5, recovery_window=1.0, baseline_window=0.5))
    pushed = simulate(RunConfig("mujoco", push), progress=False)
    invalid = {**pushed.summary, "run": "pybullet__push", "engine": "pybullet", "valid": False, "invalid_reasons": "CoM speed 58 m/s"}
    for summary in (pushed.summary, invalid):
        write_run(tmp_path, summary, pushed.timeseries)
    append_results(tmp_path, [pushed.summary, invalid])
    markdown = build_report(tmp_path)["markdown"].read_text()
    [caption] = [line for line in markdown.splitlines() if line.startswith("*Fig. 8")]
    assert caption == (
        "*Fig. 8: CoM (y, dy/dt) after the push. mujoco pushed at 1.5 s (grey: the 1.5 s before). "
        "Not drawn, INVALID (a validity gate failed; the tables say which): pybullet__push.*"
    )


def test_figure_captions_say_the_stretch_they_show(out: Path) -> None:
    markdown = build_report(out)["markdown"].read_text()
    [caption] = [line for line in markdown.splitlines() if line.startswith("*Fig. 5")]
    assert caption.endswith("flat: the whole run and 0.999 s of it (t = 1-2 s).*")  # the 3 s window, cut at the last tick


def test_only_an_engine_the_folder_ran_can_miss_a_scenario(run: RunResult, out: Path) -> None:
    push = {**run.summary, "run": "mujoco__push", "scenario": "push"}
    other = {**run.summary, "run": "pybullet__flat", "engine": "pybullet"}
    for summary in (push, other):
        write_run(out, summary, run.timeseries)
    append_results(out, [push, other])
    markdown = build_report(out)["markdown"].read_text()
    status = markdown.split("## Status", 1)[1].split("\n## ", 1)[0]
    assert "run pybullet__push is missing: no pybullet run of scenario push in this folder." in status
    assert "mujoco__push is missing" not in status and "dart" not in status and "drake" not in status
    assert "engines mujoco, pybullet, scenarios flat, push." in markdown


def test_a_run_file_that_is_not_there_is_named_missing_not_left_out(tmp_path):
    from types import SimpleNamespace

    from reports.document import Bullets
    from reports.plots import PlotParams
    from reports.sections.files import blocks as file_blocks

    (tmp_path / "runs" / "r").mkdir(parents=True)
    for name in ("summary.json", "timeseries.parquet"):
        (tmp_path / "runs" / "r" / name).write_text("{}")
    blocks = file_blocks(SimpleNamespace(out=tmp_path, runs={"r": None}), PlotParams())  # type: ignore[arg-type]  # only .out and .runs are read
    assert isinstance(blocks[-1], Bullets)
    assert blocks[-1].items == ("r: [summary](../runs/r/summary.json), [time series](../runs/r/timeseries.parquet); no recording",)
