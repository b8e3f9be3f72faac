"""Runs that share a past, run once (experiments.processes.branching): a branched run is the run made from
t = 0, bit for bit, its timings aside, on every engine; a sweep gives the same table either way."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import pandas as pd
import psutil
import pytest

from backends import ENGINES
from experiments.processes.branching import branch_point, run_branched, trunk
from experiments.processes.kept_pasts import Pasts, ask_keeper, close_pasts, keep
from scenarios import loop as loop_module
from scenarios.config import RunConfig
from scenarios.definitions import get_scenario
from scenarios.execute import execute
from scenarios.files import json_text
from scenarios.timeseries import TIMING_COLUMNS

from .recording_contents import contents
from .test_sweep import TIMING, TINY_PUSH, sweep

PUSH = get_scenario("push")
# what differs between any two runs of the same parameters: the wall clock's
WALL = {
    "wall_time",
    "real_time_factor",
    "recording_seconds",
    "recording_share",
    "wall_time_noise",
    *(f"{c}_{s}" for c in TIMING_COLUMNS for s in ("median", "p99")),
}


def push_run(engine: str, force: float, direction: tuple[float, float, float], **push: Any) -> RunConfig:
    assert PUSH.push is not None
    timed = dataclasses.replace(
        PUSH.push, **{"time": 1.2, "swing_phase": 0.5, "recovery_window": 0.6, **push}, force=force, direction=direction
    )
    return RunConfig(engine, dataclasses.replace(PUSH, duration=2.2, settle_time=0.5, push=timed))


def folder(out: Path, config: RunConfig) -> tuple[dict[str, object], pd.DataFrame, object, list[str]]:
    run = out / "runs" / config.name
    summary = {k: v for k, v in json.loads((run / "summary.json").read_text()).items() if k not in WALL}
    series = pd.read_parquet(run / "timeseries.parquet").drop(columns=list(TIMING_COLUMNS))
    return summary, series, contents(run / "recording.rrd"), sorted(p.name for p in run.iterdir())


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_a_branched_run_is_the_run_made_from_its_start(engine: str, tmp_path: Path) -> None:
    configs = [
        push_run(engine, 2100.0, (0.0, 1.0, 0.0)),
        push_run(engine, 4000.0, (1.0, 0.0, 0.0)),
        push_run(engine, 1000.0, (0.0, -1.0, 0.0)),
    ]
    pasts = Pasts()
    first = run_branched(configs[:2], tmp_path / "branched", pasts)
    later = run_branched(configs[2:], tmp_path / "branched", pasts)  # a later group of the trunk: the kept past
    close_pasts(pasts)
    assert (first.kept_past, later.kept_past) == (False, True)
    assert ask_keeper(pasts, trunk(configs[0]) or "", None) is None and not pasts.folder.exists()  # stopped, its folder gone
    branched = first.summaries + later.summaries
    alone = [execute(config, tmp_path / "alone", progress=False) for config in configs]
    assert [s["status"] for s in branched] == ["ok"] * 3
    assert (
        len({s["push_start"] for s in branched}) == 1 and len({s["momentum_change_along_push"] for s in branched}) == 3
    )  # one past, three pushes
    handed_back = [json_text({k: v for k, v in s.items() if k not in WALL}) for s in (*branched, *alone)]
    assert handed_back[:3] == handed_back[3:]  # what the executor is told: the run's summary
    for config in configs:
        mine, theirs = folder(tmp_path / "branched", config), folder(tmp_path / "alone", config)
        assert mine[0] == theirs[0]
        pd.testing.assert_frame_equal(mine[1], theirs[1], check_exact=True)
        assert mine[2] == theirs[2]
        assert mine[3] == theirs[3]


def test_a_run_that_raises_records_the_simulated_time_it_had_reached(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """An engine's own message may name a clock of its own ("at simulation time = 0"): the row
    has the run's, made from its start or continuing a shared past alike."""
    stepped = loop_module.engine_steps

    def failing(backend: Any, tau: Any, steps: range, *rest: Any) -> float:
        if steps.start >= 1500:  # 1.5 s at 1 ms: after the branch point, the push at 1.2 s
            raise RuntimeError("the solver failed to converge at simulation time = 0")
        return stepped(backend, tau, steps, *rest)

    monkeypatch.setattr(loop_module, "engine_steps", failing)
    configs = [push_run("mujoco", 2100.0, (0.0, 1.0, 0.0)), push_run("mujoco", 1000.0, (0.0, -1.0, 0.0))]
    alone = execute(configs[0], tmp_path / "alone", progress=False)
    pasts = Pasts()
    branched = run_branched(configs, tmp_path / "branched", pasts).summaries
    close_pasts(pasts)
    for summary in (alone, *branched):
        assert summary["status"] == "failed" and summary["sim_time"] == pytest.approx(1.5)
        assert summary["error"] == "RuntimeError: the solver failed to converge at simulation time = 0"


def test_a_past_is_shared_only_by_runs_that_differ_in_what_their_push_does() -> None:
    base = push_run("mujoco", 2100.0, (0.0, 1.0, 0.0))
    assert branch_point(base) == 1200
    assert trunk(base) == trunk(push_run("mujoco", 900.0, (1.0, 0.0, 0.0))) == trunk(dataclasses.replace(base, tag="other", sweep_id="s"))
    for other in (
        push_run("dart", 2100.0, (0.0, 1.0, 0.0)),
        push_run("mujoco", 2100.0, (0.0, 1.0, 0.0), swing_phase=0.2),
        push_run("mujoco", 2100.0, (0.0, 1.0, 0.0), time=1.3),
        dataclasses.replace(base, seed=1),
    ):
        assert trunk(other) != trunk(base)
    assert trunk(RunConfig("mujoco", get_scenario("flat"))) is None


def test_runs_of_different_pasts_do_not_branch_together(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="one trunk"):
        run_branched([push_run("mujoco", 2100.0, (0.0, 1.0, 0.0)), push_run("pybullet", 2100.0, (0.0, 1.0, 0.0))], tmp_path)


SMALL_PUSH = [value if value != "sweep.directions=90" else "sweep.directions=0,90,180,270" for value in TINY_PUSH]
LADDER = ["--set", "obstacle.time=1", "--set", "duration=2.5", "--set", "sweep.heights=0,0.02,0.04"]


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_a_sweep_gives_the_same_table_branched_or_not(engine: str, tmp_path: Path) -> None:
    tables = {}
    for mode, flags in (("branched", []), ("alone", ["--no-branch"])):
        out = tmp_path / mode
        common = ["--engine", engine, "--out", str(out), "--workers", "2", "--sweep-id", "same", "--no-progress", *flags]
        assert sweep("push", *common, *SMALL_PUSH) == 0
        assert sweep("obstacle", *common, *LADDER) == 0
        tables[mode] = {
            kind: pd.read_parquet(out / "sweeps" / f"{kind}-same.parquet").drop(columns=list(TIMING), errors="ignore")
            for kind in ("push-envelope", "obstacle-height")
        }
        throughput = json.loads((out / "sweeps" / "push-envelope-same.throughput.jsonl").read_text().splitlines()[-1])
        assert throughput["branching"] is (mode == "branched") and throughput["runs"] >= 8
        assert (throughput["saved_share"] > 0) is (mode == "branched")
    for kind in ("push-envelope", "obstacle-height"):
        pd.testing.assert_frame_equal(tables["branched"][kind], tables["alone"][kind], check_exact=True)


def test_a_group_whose_kept_past_is_gone_runs_the_past_itself(tmp_path: Path) -> None:
    configs = [push_run("mujoco", force, (0.0, 1.0, 0.0)) for force in (1000.0, 2100.0, 3000.0)]
    pasts, out = Pasts(), tmp_path / "branched"
    before = set(psutil.Process().children())
    assert not run_branched(configs[:1], out, pasts).kept_past
    (keeper,) = set(psutil.Process().children()) - before
    keeper.kill()  # killed outright
    keeper.wait(5)
    again = run_branched(configs[1:2], out, pasts)  # nobody answers: the past runs here, and is kept again
    assert not again.kept_past
    last = run_branched(configs[2:], out, pasts)
    assert last.kept_past
    close_pasts(pasts)
    summaries = [s for run in (again, last) for s in run.summaries]
    alone = [execute(config, tmp_path / "alone", progress=False) for config in configs[1:]]
    assert [json_text({k: v for k, v in s.items() if k not in WALL}) for s in summaries] == [
        json_text({k: v for k, v in s.items() if k not in WALL}) for s in alone
    ]


def test_a_keeper_answers_in_a_fork_of_itself_and_ends_when_idle(tmp_path: Path) -> None:
    pasts, log = Pasts(), tmp_path / "past.log"
    log.write_text("the past's log")
    state = {"calls": 0}

    def serve(request: object) -> object:
        state["calls"] += 1  # in the handler's copy of the keeper: the keeper's stays 0
        return (request, state["calls"], os.getpid())

    pid = keep(pasts, "a trunk", serve, own=(log,), idle=0.5)
    assert pid is not None and keep(pasts, "a trunk", serve) is None  # one keeper per past
    keeper = psutil.Process(pid)
    answers = [ask_keeper(pasts, "a trunk", n) for n in (1, 2)]
    assert [a[0] for a in answers] == ["result", "result"]
    assert [a[1][:2] for a in answers] == [(1, 1), (2, 1)]  # each request from the kept state, not the last one's
    assert len({a[1][2] for a in answers} | {keeper.pid, os.getpid()}) == 4  # each in a process of its own
    keeper.wait(5)  # idle for half a second: it ends, and takes its files with it
    assert not log.exists() and ask_keeper(pasts, "a trunk", 1) is None
    assert not any(pasts.folder.iterdir())  # its socket gone with it
    close_pasts(pasts)
