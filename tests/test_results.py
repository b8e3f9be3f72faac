"""The results folder keeps everything whatever happens: concurrent writers, corrupt files, a
failed run beside a complete one, a table deleted; files follow the umask, JSON is strict."""

from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from scenarios.files import HOST, clean_stale, json_text
from scenarios.results import ResultsAppender, append_results, read_results, write_run

from .flat_runs import run_flat
from .results_rows import append_many, row

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_many_parallel_writers_lose_no_row(tmp_path):
    context = multiprocessing.get_context("spawn")
    writers = [context.Process(target=append_many, args=(tmp_path, 10 * k)) for k in range(8)]
    for w in writers:
        w.start()
    for w in writers:
        w.join(60)
        assert w.exitcode == 0
    assert sorted(pd.read_parquet(tmp_path / "results.parquet")["run"]) == [f"run{i:03d}" for i in range(80)]
    assert len(pd.read_csv(tmp_path / "results.csv")) == 80


def test_rows_that_wait_for_the_next_write_are_written_on_leaving_even_by_an_error(tmp_path):
    table = lambda: sorted(read_results(tmp_path)["run"])  # noqa: E731
    with pytest.raises(KeyboardInterrupt), ResultsAppender(tmp_path, share=1e-6, max_wait=60) as results:  # a write, then a long wait
        results.add(row("first"))
        assert table() == ["first"]  # the first row is written at once
        results.add(row("second"))
        results.add(row("third"))
        assert table() == ["first"]  # these wait for the next write
        raise KeyboardInterrupt
    assert table() == ["first", "second", "third"]
    with ResultsAppender(tmp_path, share=1.0) as results:  # all the time for writing: every row at once
        results.add(row("fourth"))
        assert table() == ["first", "fourth", "second", "third"]


def test_a_row_reaches_the_table_within_a_second_of_its_run_whatever_comes_next(tmp_path):
    table = lambda: sorted(read_results(tmp_path)["run"])  # noqa: E731
    with ResultsAppender(tmp_path, share=1e-6) as results:  # so small a share of the time for writing that the next write would wait hours
        results.add(row("first"))
        results.add(row("second"))  # and no row after it
        deadline = time.monotonic() + 1.0
        while table() != ["first", "second"] and time.monotonic() < deadline:
            time.sleep(0.02)
        assert table() == ["first", "second"]


def run(out: Path, *args: str) -> int:
    return run_flat(out, "--duration", "0.3", "--set", "settle_time=0", *args)


@pytest.fixture
def done(tmp_path) -> Path:
    out = tmp_path / "out"
    assert run(out) == 0
    return out


def only_folder(out: Path) -> Path:
    [folder] = (out / "runs").iterdir()
    return folder


def test_resume_adds_the_rows_of_complete_folders_and_rebuilds_a_deleted_table(done, capsys):
    (done / "results.parquet").unlink()
    (done / "results.csv").unlink()
    assert run(done, "--resume") == 0
    out = capsys.readouterr().out
    assert "had no row, added" in out and "1 complete run(s) kept" in out
    assert list(pd.read_parquet(done / "results.parquet")["run"]) == [only_folder(done).name]


@pytest.mark.slow
@pytest.mark.parametrize(
    "damage", ["truncate timeseries", "truncate recording", "summary []", "summary null", "summary not json", "summary fell 'no'"]
)
def test_a_damaged_folder_is_not_complete_and_is_run_again(done, capsys, damage):
    folder = only_folder(done)
    if damage.startswith("truncate"):
        path = folder / ("timeseries.parquet" if damage == "truncate timeseries" else "recording.rrd")
        path.write_bytes(path.read_bytes()[:-100])  # its end lost: the recording's footer with it
    elif damage == "summary fell 'no'":
        (folder / "summary.json").write_text(json.dumps({**json.loads((folder / "summary.json").read_text()), "fell": "no"}))
    else:
        (folder / "summary.json").write_text({"summary []": "[]", "summary null": "null", "summary not json": "{"}[damage])
    assert run(done, "--resume") == 0
    assert "complete run(s) kept" not in capsys.readouterr().out
    assert json.loads((folder / "summary.json").read_text())["status"] == "ok"
    compare = subprocess.run([sys.executable, "-m", "commands.record", "--compare", str(done)], capture_output=True, text=True, cwd=ROOT)
    assert compare.returncode == 0 and "Traceback" not in compare.stderr


def test_a_summary_of_a_wrong_type_is_named_and_the_rest_of_the_table_rebuilt(done, capsys):
    good = only_folder(done)
    bad = good.with_name("mujoco__flat__seed=7")
    shutil.copytree(good, bad)
    (bad / "summary.json").write_text(json.dumps({**json.loads((good / "summary.json").read_text()), "run": bad.name, "seed": "one"}))
    (done / "results.parquet").unlink()
    assert run(done, "--resume", "--seed", "2") == 0  # another run: the rebuild is on the way
    printed = capsys.readouterr().out
    assert f"left out of the table: {bad / 'summary.json'} is not a run's summary: seed is 'one'" in printed
    assert set(pd.read_parquet(done / "results.parquet")["run"]) == {good.name, f"{good.name},seed=2"}


@pytest.mark.parametrize("damage", ["truncated", "no run column"])
def test_an_unreadable_table_is_refused_before_the_run_and_rebuilt_by_resume(done, capsys, damage):
    path = done / "results.parquet"
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[:300])
    else:
        pd.DataFrame({"x": [1]}).to_parquet(path)
    folder = only_folder(done)
    before = (folder / "summary.json").stat().st_mtime_ns
    assert run(done) == 2
    assert "is not a results table" in capsys.readouterr().err
    assert (folder / "summary.json").stat().st_mtime_ns == before  # the run never started
    assert run(done, "--resume") == 0
    assert list(pd.read_parquet(path)["run"]) == [folder.name]
    assert len(list(done.glob("results.parquet.unreadable-*"))) == 1


def test_a_failed_run_never_replaces_a_complete_one(done):
    folder = only_folder(done)
    summary = json.loads((folder / "summary.json").read_text())
    failed = {**summary, "status": "failed", "error": "RuntimeError: later"}
    assert write_run(done, failed, None) is None
    append_results(done, [failed])
    assert json.loads((folder / "summary.json").read_text())["status"] == "ok"
    assert pd.read_parquet(done / "results.parquet")["status"].tolist() == ["ok"]


def test_files_follow_the_umask_and_json_is_strict(tmp_path):
    old = os.umask(0o022)
    try:
        assert run(tmp_path) == 0
    finally:
        os.umask(old)
    folder = only_folder(tmp_path)
    for path in (
        tmp_path / "results.parquet",
        tmp_path / "results.csv",
        folder / "summary.json",
        folder / "timeseries.parquet",
        folder / "recording.rrd",
    ):
        assert path.stat().st_mode & 0o777 == 0o644, path
    assert folder.stat().st_mode & 0o777 == 0o755
    assert run(tmp_path / "short", "--duration", "0.1") == 0  # no swing yet: its mean swing time is NaN
    text = (only_folder(tmp_path / "short") / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text)["swing_time_mean"] is None
    assert json_text({"a": float("inf"), "b": (1.0, float("nan"))}, indent=None) == '{"a": null, "b": [1.0, null]}'


def test_staging_left_by_a_killed_process_is_cleaned(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    gone = subprocess.Popen(["true"])
    gone.wait()
    stale = runs / f".mujoco__flat.{HOST}-{gone.pid}-0123abcd.tmp"
    alive = runs / f".mujoco__flat.{HOST}-{os.getpid()}-0123abcd.tmp"
    stale.mkdir()
    alive.mkdir()
    assert clean_stale(runs) == [stale]
    assert alive.exists()


def test_mujoco_log_goes_into_the_run_folder(tmp_path, monkeypatch):
    import mujoco

    from scenarios import execute

    real = execute.simulate

    def warn_then_simulate(config, progress=True, watch=None):  # MuJoCo logs a warning for a NaN position
        model = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
        data = mujoco.MjData(model)
        data.qpos[0] = float("nan")
        mujoco.mj_step(model, data)
        return real(config, progress, watch)

    monkeypatch.setattr(execute, "simulate", warn_then_simulate)
    monkeypatch.chdir(tmp_path)
    assert run(tmp_path / "out") == 0
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert "QPOS" in (only_folder(tmp_path / "out") / "MUJOCO_LOG.TXT").read_text()


def test_a_run_added_twice_in_one_write_is_one_row_the_latest(tmp_path):
    first, again = row("same"), {**row("same"), "steps": 7}
    table = append_results(tmp_path, [first, again])
    assert list(table["run"]) == ["same"] and list(read_results(tmp_path)["steps"]) == [7]
