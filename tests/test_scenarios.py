"""Scenario mechanics on short runs, parameters as data, and bad parameter values."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from backends import ENGINES
from commands.cli import main
from core_controller.controller import ControllerParams
from core_controller.wbos import WbosParams
from experiments.matrix import run_matrix
from scenarios import runner
from scenarios.config import RunConfig
from scenarios.definitions import Obstacle, Push, SensorNoise, get_scenario
from scenarios.disturbances import JointNoise
from scenarios.limits import check_run
from scenarios.parameters import override
from scenarios.runner import simulate
from scenarios.timeseries import TIMING_COLUMNS

ROOT = Path(__file__).resolve().parents[1]


def short(name: str, **changes) -> RunConfig:
    return RunConfig(engine=changes.pop("engine", "mujoco"), scenario=dataclasses.replace(get_scenario(name), **changes))


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_push_applies_its_impulse_as_whole_body_momentum(engine):
    s = simulate(short("push", engine=engine, duration=2.5, push=Push(time=1.5, recovery_window=1.0)), progress=False).summary
    assert s["push_impulse_applied"] == pytest.approx(4.2)
    # over 2 ms the ground's friction adds little: the momentum change is the push's
    assert s["momentum_change_along_push"] == pytest.approx(4.2, rel=0.05)


def test_obstacle_is_placed_under_a_landing_and_stepped_on():
    # After the start from standing has settled (a box met earlier can fell MuJoCo: docs/design.md §6)
    config = short("obstacle", duration=4.5, obstacle=Obstacle(time=1.5))
    s = simulate(config, progress=False).summary
    assert 1.5 <= s["obstacle_placed_at"] < 2.0
    assert s["obstacle_center"][2] == pytest.approx(0.015)
    assert s["obstacle_touchdowns"] >= 1
    assert s["fell"] is False


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_a_5_cm_box_met_at_any_moment_appears_clear_of_the_foot_and_is_stepped_on(engine):
    # Placed at lift-off, it would appear around the foot leaving the ground (docs/design.md §6).
    s = simulate(short("obstacle", engine=engine, duration=4.0, obstacle=Obstacle(height=0.05, time=1.37)), progress=False)
    placed_at = s.summary["obstacle_placed_at"]
    at_placement = s.timeseries[s.timeseries["t"] >= placed_at].iloc[0]
    assert at_placement["swing_z"] - 0.02 > 0.05  # the swing foot's lowest point above the box's top
    assert s.summary["fell"] is False
    assert s.summary["obstacle_touchdowns"] >= 2


def test_walk_tracks_the_commanded_velocity_and_stepping_in_place_does_not_walk():
    walked = simulate(short("walk", duration=8.0, settle_time=3.0), progress=False).summary
    assert walked["fell"] is False
    assert walked["walk_velocity_commanded"] == [0.3, 0.0]
    assert walked["walk_speed_mean"] == pytest.approx(0.3, rel=0.1)
    assert abs(walked["walk_lateral_speed_mean"]) < 0.03
    in_place = simulate(short("flat", duration=8.0, settle_time=3.0), progress=False).summary
    assert in_place["walk_speed_mean"] < 0.03 and in_place["walk_speed_error"] is None


@pytest.mark.slow
def test_the_unilateral_guard_walks_over_a_5_cm_box_whose_edge_fells_the_paper_law():
    # PyBullet, the box 1.50 m ahead: a foot lands on its front edge and slides down the face, where
    # the paper's law pulls on the ground and flings the leg (docs/design.md §3.2)
    base = get_scenario("walk_obstacle")
    assert base.obstacle is not None
    scenario = dataclasses.replace(base, duration=9.0, obstacle=dataclasses.replace(base.obstacle, height=0.05))
    guarded = simulate(RunConfig("pybullet", scenario), progress=False).summary
    paper = simulate(
        RunConfig("pybullet", scenario, controller=ControllerParams(wbos=WbosParams(min_normal_force=None))), progress=False
    ).summary
    assert paper["fell"] is True and paper["guarded_fraction"] == 0.0
    assert guarded["fell"] is False and guarded["obstacle_touchdowns"] >= 3
    assert 0 < guarded["guarded_fraction"] < 0.01 and guarded["task_scale_min"] < 1


def test_walking_needs_station_keeping_and_its_velocity_is_the_scenarios():
    with pytest.raises(ValueError, match="position_gain > 0"):
        override(short("walk").resolved_controller(), {"planner.position_gain": "0"})
    assert main(["run", "--engine", "mujoco", "--scenario", "walk", "--set", "controller.planner.commanded_velocity=0.1,0"]) == 2


def test_joint_noise_touches_only_joint_readings_and_is_seeded():
    q, v = np.arange(13.0), np.arange(12.0)
    noise = SensorNoise()
    q_seen, v_seen = JointNoise(noise, 1.0, 10.0, seed=3).before_control(q, v)
    np.testing.assert_array_equal(q, np.arange(13.0))  # the state itself is untouched
    np.testing.assert_array_equal(q_seen[:7], q[:7])
    np.testing.assert_array_equal(v_seen[:6], v[:6])
    assert 0 < np.abs(q_seen[7:] - q[7:]).max() <= 0.07 and 0 < np.abs(v_seen[6:] - v[6:]).max() <= 1.0
    again = JointNoise(noise, 1.0, 10.0, seed=3).before_control(q, v)
    other = JointNoise(noise, 1.0, 10.0, seed=4).before_control(q, v)
    np.testing.assert_array_equal(again[0], q_seen)
    assert not np.array_equal(other[0], q_seen)


def noisy(seed: int, fraction: float = 0.07) -> pd.DataFrame:
    noise = SensorNoise(position_fraction=fraction, velocity_fraction=fraction, calibration_duration=0.5)
    config = dataclasses.replace(short("noise", duration=1.5, noise=noise), seed=seed)
    return simulate(config, progress=False).timeseries.drop(columns=list(TIMING_COLUMNS))


def test_noise_run_is_reproducible_per_seed_and_reaches_only_the_controller():
    a, b, c = noisy(0), noisy(0), noisy(1)
    assert a.equals(b)
    assert not a.equals(c)
    silent = noisy(0, fraction=0.0)
    flat = simulate(short("flat", duration=1.5), progress=False).timeseries.drop(columns=list(TIMING_COLUMNS))
    pd.testing.assert_frame_equal(silent, flat)  # no other path from noise into the simulation


@pytest.mark.parametrize(
    "assignment, message",
    [
        ("push.force=-100", "push.force must be >= 0"),
        ("push.forc=1", "unknown parameter 'forc'"),
        ("obstacle.height=-0.05", "under the ground"),
        ("push.direction=1,2", "3 comma-separated float values"),
        ("noise.position_fraction=lots", "bad value 'lots'"),
        ("controller.swing_gains.kp=-1", "gains must be non-negative"),
        ("controller.swing.profile=sine", "bad value 'sine' for 'profile' (expected one of paper, smooth)"),
        ("controller.planner.reach_origin=knee", "expected one of torso, hip"),
        ("controller.first_stance=both", "expected one of left, right"),
        ("push.force", "KEY=VALUE"),
    ],
)
def test_bad_parameter_values_are_clear_errors(tmp_path, capsys, assignment, message):
    out = tmp_path / "out"
    assert main(["run", "--engine", "mujoco", "--scenario", "flat", "--set", assignment, "--out", str(out), "--no-progress"]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_overrides_reach_the_run_parameters():
    scenario = override(get_scenario("flat"), {"push.force": "3000", "duration": "30"})
    assert scenario.push.force == 3000.0 and scenario.push.impulse == pytest.approx(6.0)
    assert scenario.duration == 30.0 and get_scenario("flat").push is None
    with pytest.raises(ValueError, match="need a run of 40 s, not 7 s"):
        check_run(RunConfig("mujoco", override(get_scenario("flat"), {"push.force": "3000", "duration": "7"})))


def test_scenarios_command_lists_keys_defaults_and_units(capsys):
    assert main(["scenarios"]) == 0
    text = capsys.readouterr().out
    for expected in ("push.force", "2100.0 [N]", "obstacle.height", "noise.velocity_fraction", "controller.planner.step_width"):
        assert expected in text
    for window in ("push.baseline_window", "push.recovery_hold"):  # what recovery is judged on, named and with its unit
        assert window in text and "[s]" in text.split(window, 1)[1].splitlines()[0]


def test_recovery_is_judged_on_the_push_windows():
    with pytest.raises(ValueError, match="recovery_hold"):
        Push(recovery_hold=0.0)
    check_run(RunConfig("mujoco", override(get_scenario("push"), {"push.baseline_window": "10"})))  # accepted: no error


def test_matrix_keeps_going_past_a_run_that_raises(tmp_path, monkeypatch):
    real = runner.simulate

    def explode_on_push(config, progress=True, watch=None):
        if config.scenario.name == "push":
            raise RuntimeError("boom")
        return real(config, progress, watch)

    monkeypatch.setattr("scenarios.execute.simulate", explode_on_push)
    configs = [short("flat", duration=0.5), short("push", duration=0.5, push=Push(time=0.1))]
    summaries = run_matrix(configs, tmp_path, workers=1)
    table = pd.read_parquet(tmp_path / "results.parquet").set_index("run")
    assert [s["status"] for s in summaries] == ["ok", "failed"]
    assert table.loc[configs[1].name, "error"] == "RuntimeError: boom"
    assert (tmp_path / "runs" / configs[0].name / "timeseries.parquet").exists()


def test_resume_skips_complete_runs_with_the_same_parameters(tmp_path, capsys):
    args = ["run", "--engine", "mujoco", "--scenario", "flat", "--duration", "1.2", "--out", str(tmp_path), "--no-progress", "--resume"]
    assert main(args) == 0
    [folder] = (tmp_path / "runs").iterdir()
    first = (folder / "summary.json").stat().st_mtime_ns
    assert main(args) == 0
    assert "1 complete run(s) kept" in capsys.readouterr().out
    assert (folder / "summary.json").stat().st_mtime_ns == first
    assert main([*args[:-1], "--resume", "--seed", "2"]) == 0  # other parameters: another run, beside it
    assert (folder / "summary.json").stat().st_mtime_ns == first
    assert len(list((tmp_path / "runs").iterdir())) == 2


def test_push_at_a_swing_phase_starts_inside_the_first_swing_after_its_time():
    push = Push(time=1.0, swing_phase=0.5, recovery_window=1.0)
    result = simulate(short("push", duration=2.5, push=push), progress=False)
    s, ts = result.summary, result.timeseries
    start = s["push_start"]
    assert start >= 1.0 and s["momentum_change_along_push"] == pytest.approx(4.2, rel=0.05)
    pushed = ts.loc[ts["push_y"] > 0, "t"]
    assert pushed.iloc[0] == pytest.approx(start) and len(pushed) == 2
    # half-way through a swing: the last touchdown before the push is about half a swing earlier
    touchdowns = ts["t"].to_numpy()[1:][(ts["stance"].to_numpy()[1:] != ts["stance"].to_numpy()[:-1])]
    last = touchdowns[touchdowns < start].max()
    assert 0.3 * s["swing_time_mean"] < start - last < 0.7 * s["swing_time_mean"]


def test_a_run_holds_the_memory_of_its_simulated_time_not_of_its_requested_duration(tmp_path):
    """An hour asked for, a fall at once: the time series grows with the ticks run (2 GB if it were
    allocated for the hour). A process of its own measures its child alone."""
    run = [
        sys.executable,
        "-m",
        "commands",
        "run",
        "--no-progress",
        "--engine",
        "mujoco",
        "--scenario",
        "flat",
        "--duration",
        "3600",
        "--set",
        "controller.fall.min_com_height=1.2",
        "--out",
        str(tmp_path),
    ]
    measure = (
        f"import resource, subprocess, sys; subprocess.run({run!r}, check=True, capture_output=True); "
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
    )
    peak_kib = int(subprocess.run([sys.executable, "-c", measure], capture_output=True, text=True, check=True, cwd=ROOT).stdout)
    summary = pd.read_parquet(tmp_path / "results.parquet").iloc[0]
    assert summary["fell"] and summary["fall_time"] == 0.0
    assert peak_kib < 1024 * 1024, f"peak {peak_kib // 1024} MB"
