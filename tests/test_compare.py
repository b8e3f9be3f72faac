"""`wbos-bench compare OLD NEW`: runs matched across two real results folders, figures flagged
beyond their noise, and an exit status CI can use."""

from __future__ import annotations

import json
import os
import shutil
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from commands.cli import main
from reports.browser import check_page
from reports.compare import compare
from reports.compare.judge import RUN_TIMINGS, TICK_TIMINGS, judge, seed_spreads
from reports.compare.match import match_runs
from reports.compare.render import write_comparison
from reports.report import build_report
from scenarios import files
from scenarios.interrupts import stopping_on_signals

RUN = ["run", "--no-progress", "--engine", "mujoco,pybullet", "--scenario", "flat", "--duration", "1.5", "--workers", "1"]


@pytest.fixture(scope="module")
def folders(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("compare")
    made = {"old": root / "old", "again": root / "again", "gain": root / "gain"}
    assert main([*RUN, "--out", str(made["old"])]) == 0
    assert main([*RUN, "--out", str(made["again"])]) == 0  # the same runs once more
    assert main([*RUN, "--out", str(made["gain"]), "--set", "controller.com_gains.kp=900", "--set", "controller.com_gains.kd=60"]) == 0
    assert (
        main(
            [
                "run",
                "--no-progress",
                "--engine",
                "dart",
                "--scenario",
                "flat",
                "--duration",
                "0.5",
                "--set",
                "settle_time=0",
                "--out",
                str(made["gain"]),
            ]
        )
        == 0
    )
    return made


def test_the_same_runs_again_change_no_deterministic_figure(folders: dict[str, Path]) -> None:
    result = compare(folders["old"], folders["again"])
    assert len(result.pairs) == 2 and not result.only_old and not result.only_new and not result.parameters
    assert result.same_machine  # CPU model, core count and OS recorded by every run, the same
    deterministic = [c for c in result.changes if c.figure not in TICK_TIMINGS and c.figure not in RUN_TIMINGS]
    assert {"steps", "swing_time_mean", "com_z_band", "fell"} <= {c.figure for c in deterministic}
    assert not [c for c in deterministic if c.flagged], [c for c in deterministic if c.flagged]
    assert all(c.threshold == "exact" for c in deterministic)
    assert any(c.figure == "controller_us_median" and c.threshold.startswith("p99 spread") for c in result.changes)


def test_a_changed_gain_is_matched_run_by_run_and_its_changes_flagged(folders: dict[str, Path], tmp_path: Path, capsys) -> None:
    result = compare(folders["old"], folders["gain"])
    assert [(a["engine"], b["engine"]) for a, b in result.pairs] == [("mujoco", "mujoco"), ("pybullet", "pybullet")]
    assert {(key, old, new) for _, _, key, old, new in result.parameters} == {
        ("controller.com_gains.kp", 1600.0, 900.0),
        ("controller.com_gains.kd", 80.0, 60.0),
    }
    assert result.only_new == ["dart__flat__duration=0.5,settle_time=0"] and result.only_old == []
    flagged = {(c.new_run.split("__")[0], c.figure) for c in result.flagged}
    assert ("mujoco", "com_z_band") in flagged and ("pybullet", "com_z_band") in flagged
    band = next(c for c in result.changes if c.figure == "com_z_band" and c.new_run.startswith("mujoco"))
    assert isinstance(band.new, float) and isinstance(band.old, float)
    assert band.change.startswith(f"{band.new - band.old:+.4g}")

    out = tmp_path / "changes"
    assert main(["compare", str(folders["old"]), str(folders["gain"]), "--out", str(out)]) == 0
    assert main(["compare", str(folders["old"]), str(folders["gain"]), "--out", str(out), "--fail-on-change"]) == 1
    printed = capsys.readouterr().out
    assert "com_z_band" in printed and "only in" in printed and "controller.com_gains.kp" in printed
    markdown = (out / "comparison.md").read_text()
    assert "## Changes beyond their threshold" in markdown and "## Parameters that differ" in markdown
    assert "only in the new folder: dart__flat__duration=0.5" in markdown
    check = check_page(out / "index.html")
    assert check.problems == [] and check.tables >= 3


def test_fail_on_change_passes_a_folder_against_itself(folders: dict[str, Path], tmp_path: Path) -> None:
    copy = shutil.copytree(folders["old"], tmp_path / "copy")
    assert main(["compare", str(folders["old"]), str(copy), "--fail-on-change"]) == 0
    assert (copy / "comparison" / "index.html").is_file()


def edit_summaries(folder: Path, edit: Callable[[dict[str, Any]], None], runs: str = "*") -> list[str]:
    """Each run's summary.json changed in place by `edit`; the runs' names."""
    names = []
    for path in sorted(folder.glob(f"runs/{runs}/summary.json")):
        summary = json.loads(path.read_text())
        edit(summary)
        path.write_text(json.dumps(summary))
        names.append(path.parent.name)
    return names


def test_timings_are_not_judged_across_machines(folders: dict[str, Path], tmp_path: Path) -> None:
    other = shutil.copytree(folders["again"], tmp_path / "other")
    edit_summaries(other, lambda summary: summary.update(cpu_cores=summary["cpu_cores"] * 2))
    result = compare(folders["old"], other)
    assert not result.same_machine
    timings = [c for c in result.changes if c.figure in TICK_TIMINGS]
    assert timings and all(not c.flagged and c.threshold.startswith("not judged") for c in timings)
    assert not result.flagged


def test_compare_reads_what_each_run_says_and_names_the_file_that_disagrees(folders: dict[str, Path], tmp_path: Path) -> None:
    edited = shutil.copytree(folders["again"], tmp_path / "edited")
    [name] = edit_summaries(edited, lambda s: s.update(steps=s["steps"] + 5, com_z_band=s["com_z_band"] * 3), "mujoco*")
    result = compare(folders["again"], edited)  # against its own copy: only the edits differ, no run's timing
    assert {(c.new_run, c.figure) for c in result.flagged} == {(name, "steps"), (name, "com_z_band")}
    assert f"new: run {name}: runs/{name}/summary.json disagrees with its row of results.parquet on steps, com_z_band." in result.notes
    (edited / "runs" / name / "summary.json").write_text("{")  # cannot be read: named, and its row is the table's
    result = compare(folders["again"], edited)
    assert not result.flagged
    [note] = [n for n in result.notes if name in n]
    assert note.startswith(f"new: run {name}: ") and "summary.json is unreadable (JSONDecodeError" in note
    status = build_report(edited)["markdown"].read_text().split("## Status", 1)[1].split("\n## ", 1)[0]
    assert "summary.json is unreadable" in status  # the report names it too


def test_values_are_compared_not_their_text(folders: dict[str, Path], tmp_path: Path) -> None:
    """The runs' rows read back from results.parquet (arrays, floats where there were ints) against
    the same rows as the summaries give them (lists, ints): no change."""
    rewritten = shutil.copytree(folders["again"], tmp_path / "rewritten")
    table = pd.read_parquet(rewritten / "results.parquet")
    table[table.select_dtypes("int").columns] = table.select_dtypes("int").astype(float)
    table.to_parquet(rewritten / "results.parquet")
    for summary in rewritten.glob("runs/*/summary.json"):
        summary.unlink()
    result = compare(folders["old"], rewritten)
    assert len(result.pairs) == 2  # matched by value: seed 0.0 is seed 0
    assert any(isinstance(c.new, np.ndarray) and isinstance(c.old, list) for c in result.changes)  # e.g. [0. 0.] and [0.0, 0.0]
    assert not result.flagged, [(c.figure, c.old, c.new) for c in result.flagged]
    assert main(["compare", str(folders["old"]), str(rewritten), "--fail-on-change"]) == 0


@pytest.mark.slow
def test_a_sweep_table_deleted_with_its_record_kept_is_named(tmp_path: Path, capsys) -> None:
    out = tmp_path / "swept"
    tiny = ["--set", "duration=0.5", "--set", "settle_time=0", "--set", "sweep.steps=0.001,0.002"]
    assert main(["sweep", "dt", "--engine", "mujoco", "--no-progress", "--sweep-id", "x", "--out", str(out), *tiny]) == 0
    points = sorted((out / "runs").iterdir())  # as the README says: a sweep point has a run's files but its recording
    assert len(points) == 2 and all(sorted(p.name for p in point.iterdir()) == ["summary.json", "timeseries.parquet"] for point in points)
    copy = shutil.copytree(out, tmp_path / "copy")
    for suffix in ("parquet", "csv"):
        (copy / "sweeps" / f"dt-accuracy-x.{suffix}").unlink()
    result = compare(out, copy)  # a folder of sweep runs is a results folder, its table gone or not
    missing = "sweeps/dt-accuracy-x.json records sweep dt-accuracy-x, but its table sweeps/dt-accuracy-x.parquet is missing: not shown."
    assert f"new: {missing}" in result.notes
    assert missing in build_report(copy)["markdown"].read_text().split("## Status", 1)[1].split("\n## ", 1)[0]


def test_not_a_results_folder_is_bad_input(folders: dict[str, Path], tmp_path: Path, capsys) -> None:
    assert main(["compare", str(tmp_path / "nowhere"), str(folders["old"])]) == 2
    (tmp_path / "empty").mkdir()
    assert main(["compare", str(folders["old"]), str(tmp_path / "empty")]) == 2
    assert "holds no runs and no sweeps" in capsys.readouterr().err


def row(run: str, seed: int, **figures: object) -> dict[str, object]:
    params = {"engine": "mujoco", "scenario": {"name": "noise", "noise": {"position_fraction": 0.07}}, "seed": seed}
    return {
        "run": run,
        "status": "ok",
        "engine": "mujoco",
        "scenario": "noise",
        "controller_law": "wbos",
        "controller_kernel": "compiled",
        "seed": seed,
        "tag": "",
        "params_json": json.dumps(params),
        **figures,
    }


def test_a_noise_figure_is_judged_against_the_seeds_range() -> None:
    old = [row("a0", 0, com_z_band=1.0), row("a1", 1, com_z_band=1.4), row("a2", 2, com_z_band=1.2)]  # range 0.4
    within = [row("a0", 0, com_z_band=1.2), row("a1", 1, com_z_band=1.5)]  # range 0.3; changes 0.2, 0.1
    beyond = [row("a0", 0, com_z_band=1.9), row("a1", 1, com_z_band=2.0)]  # range 0.1; changes 0.9, 0.6
    for new, flagged in ((within, False), (beyond, True)):
        pairs, only_old, only_new = match_runs(old, new)
        assert [(a["run"], b["run"]) for a, b in pairs] == [("a0", "a0"), ("a1", "a1")] and [r["run"] for r in only_old] == ["a2"]
        spreads = (seed_spreads(old), seed_spreads(new))
        for a, b in pairs:
            verdict, threshold = judge("com_z_band", a, b, True, spreads)
            assert verdict is flagged and threshold == "seeds' range 0.4"
    single = [row("b0", 0, com_z_band=1.0)]
    assert judge("com_z_band", single[0], {**single[0], "com_z_band": 1.0 + 1e-12}, True, (seed_spreads(single), {})) == (True, "exact")


def test_a_whole_run_cost_is_judged_against_three_times_its_wall_time_noise() -> None:
    old = {"real_time_factor": 10.0, "wall_time": 3.0, "wall_time_noise": 0.04}
    for new, noise, flagged in (
        ({"real_time_factor": 22.4, "wall_time": 1.34}, 0.05, True),  # +124 %
        ({"real_time_factor": 11.4, "wall_time": 2.63}, 0.05, False),  # +14 %: within 3 x 5 %
        ({"real_time_factor": 11.4, "wall_time": 2.63}, 0.03, True),  # beyond 3 x 4 %, the larger noise
        ({"real_time_factor": 9.1, "wall_time": 3.3}, 0.04, False),  # -9 %, +10 %
    ):
        for figure in ("real_time_factor", "wall_time"):
            verdict, threshold = judge(figure, old, new | {"wall_time_noise": noise}, True, ({}, {}))
            assert verdict is flagged and threshold == f"3 x wall time noise {max(noise, 0.04):.1%}", (figure, new, noise)
    assert judge("wall_time_noise", old, {**old, "wall_time_noise": 0.5}, True, ({}, {}))[0] is False  # the noise itself
    unknown = judge("real_time_factor", {"real_time_factor": 10.0}, {"real_time_factor": 30.0}, True, ({}, {}))
    assert unknown == (False, "not judged: no wall time noise recorded")  # a folder written before runs recorded it
    assert judge("real_time_factor", old, {"real_time_factor": 30.0, "wall_time_noise": 0.04}, False, ({}, {}))[0] is False


def test_a_value_is_the_same_in_any_form_parquet_or_json_give_it() -> None:
    same_values = [(np.array([0.0, 0.0]), [0.0, 0.0]), (19, 19.0), (np.int64(3), 3.0), (np.True_, True), (None, float("nan"))]
    for old, new in same_values:
        assert judge("figure", {"figure": old}, {"figure": new}, True, ({}, {})) == (False, "exact"), (old, new)
    for old, new in ((np.array([0.0, 1.0]), [0.0, 0.0]), ([1.0, 2.0], [1.0, 2.0, 3.0]), (True, False), ("a", None)):
        assert judge("figure", {"figure": old}, {"figure": new}, True, ({}, {}))[0], (old, new)
    seed = row("a0", 0)
    assert match_runs([seed], [{**seed, "seed": 0.0, "tag": None}])[0]  # matched by value: seed 0.0 is seed 0, no tag is ""


def test_a_comparison_stopped_while_written_leaves_its_two_files_as_a_pair(
    folders: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "comparison"
    write_comparison(compare(folders["old"], folders["again"]), target)
    before = {name: (target / name).read_text() for name in ("index.html", "comparison.md")}
    renamed, rename = [], os.replace

    def replace_then_stop(source: Path, destination: Path) -> None:  # Ctrl-C once the first file is in place
        rename(source, destination)
        renamed.append(destination)
        if len(renamed) == 1:
            signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(files.os, "replace", replace_then_stop)
    with pytest.raises(KeyboardInterrupt), stopping_on_signals():
        write_comparison(compare(folders["old"], folders["gain"]), target)
    after = {name: (target / name).read_text() for name in ("index.html", "comparison.md")}
    assert len(renamed) == 2 and after["index.html"] != before["index.html"] and after["comparison.md"] != before["comparison.md"]
    assert not list(target.glob(".*.tmp"))
