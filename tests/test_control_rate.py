"""The control rate apart from the engine step: which steps divide the control period, and a run
that holds the torque over the sub-steps while the push acts at each of them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from backends.mujoco_backend import MujocoBackend
from commands.cli import main
from core_controller.controller import ControllerParams
from scenarios.config import RunConfig
from scenarios.control_rate import at_step_rate, substeps
from scenarios.definitions import Push, get_scenario
from scenarios.runner import simulate


@pytest.mark.parametrize(
    "rate, dt, expected",
    [
        (1000.0, 0.001, 1),
        (1000.0, 0.00025, 4),
        (500.0, 0.001, 2),
        (1000.0, 1 / 3000, 3),
        (1000.0, 0.000333333, 3),
        (1000.0, 0.002, 1),
        (1000.0, 0.0015, 1),
    ],
)
def test_engine_steps_per_control_tick(rate, dt, expected):
    assert substeps(rate, dt) == expected


@pytest.mark.parametrize("rate, dt", [(1000.0, 0.0003), (1000.0, 0.0004), (300.0, 0.001), (1000.0, 0.00033)])
def test_a_step_that_does_not_divide_the_period_is_refused(rate, dt):
    with pytest.raises(ValueError, match="does not divide the control period"):
        substeps(rate, dt)


@pytest.mark.parametrize(
    "args",
    [
        ["run", "--engine", "mujoco", "--scenario", "flat", "--dt", "0.0003"],
        ["run", "--engine", "mujoco", "--scenario", "flat", "--set", "controller.rate=300"],
        ["sweep", "dt", "--engine", "mujoco", "--set", "sweep.steps=0.0005,0.0003"],
    ],
)
def test_bad_rate_and_step_exit_2_before_anything_is_written(tmp_path, capsys, args):
    out = tmp_path / "out"
    assert main([*args, "--out", str(out), "--no-progress"]) == 2
    assert "does not divide the control period" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("dt, expected", [(0.001, False), (0.0010000001, False), (0.0005, False), (0.002, True), (0.0015, True)])
def test_a_step_longer_than_the_period_runs_the_controller_at_the_step_rate(dt, expected):
    assert at_step_rate(1000.0, dt) is expected


def test_torque_is_held_over_the_substeps_and_the_push_acts_at_each_step(monkeypatch):
    """250 Hz on a 1 ms engine step: four steps per tick; a 2 ms push from t = 0.1 s covers the
    first two steps of the tick at 0.1 s."""
    steps: list[np.ndarray] = []  # the torque of every engine step
    pushes: list[int] = []  # the engine step each force was given for
    step, apply_force = MujocoBackend.step, MujocoBackend.apply_force

    def step_and_log(self: MujocoBackend, tau: np.ndarray) -> None:
        steps.append(np.array(tau))
        step(self, tau)

    def push_and_log(self: MujocoBackend, link: str, force: np.ndarray, point: np.ndarray) -> None:
        pushes.append(len(steps))
        apply_force(self, link, force, point)

    monkeypatch.setattr(MujocoBackend, "step", step_and_log)
    monkeypatch.setattr(MujocoBackend, "apply_force", push_and_log)
    scenario = dataclasses.replace(get_scenario("push"), duration=0.2, push=Push(time=0.1, duration=0.002))
    result = simulate(RunConfig("mujoco", scenario, dt=0.001, controller=ControllerParams(rate=250.0), recording=False), progress=False)
    ts, tau = result.timeseries, np.array(steps)
    assert result.summary["control_rate"] == 250.0 and not result.summary["fell"]
    assert len(ts) == 50 and np.allclose(np.diff(ts["t"]), 0.004)
    recorded = ts[[c for c in ts.columns if c.startswith("tau_")]].to_numpy()
    assert len(tau) == 200
    np.testing.assert_array_equal(tau, np.repeat(recorded, 4, axis=0))  # each tick's torque, held for its four steps
    assert not np.array_equal(recorded[0], recorded[1])  # and it does change from tick to tick
    assert pushes == [100, 101]  # engine steps 100 and 101, each given the force before it runs
    push_y = ts["push_y"].to_numpy()
    assert push_y[25] == pytest.approx(2100.0 / 2) and np.count_nonzero(push_y) == 1  # the tick's mean force
    assert result.summary["push_impulse_applied"] == pytest.approx(4.2)


def test_a_step_longer_than_the_control_period_runs_the_controller_at_the_step_rate():
    scenario = dataclasses.replace(get_scenario("flat"), duration=0.2)
    result = simulate(RunConfig("mujoco", scenario, dt=0.002, recording=False), progress=False)
    assert result.summary["control_rate"] == 500.0
    assert result.summary["params"]["controller"]["rate"] == 1000.0  # asked for; control_rate is what ran
    assert len(result.timeseries) == 100
