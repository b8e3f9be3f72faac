"""`wbos-bench speed`: the four loops of an engine measured in a process of its own, and printed."""

from __future__ import annotations

import pytest

from commands.cli import main
from experiments import speed


def test_speed_prints_the_four_loops_of_an_engine(capsys):
    assert main(["speed", "--engine", "mujoco", "--duration", "0.3"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("mujoco: flat, 0.3 s simulated, dt = 1 ms, controller at 1000 Hz")
    for row in (speed.ENGINE_ALONE, "closed loop, compiled kernel", "closed loop, python kernel", "closed loop, python kernel, tsid law"):
        assert row in printed
    assert "replay retraces the closed loop exactly" in printed  # the engine alone did the closed loop's work


def test_the_figures_of_one_engine_are_consistent():
    loops = {loop.name: loop for loop in speed.measure("mujoco", 0.3, 0.0005)}
    alone, python = loops[speed.ENGINE_ALONE], loops["closed loop, python kernel"]
    assert "exactly" in alone.note  # two engine steps per control tick, replayed as the closed loop ran them
    assert 0.0 < python.engine_share < 1.0
    assert python.real_time_factor == pytest.approx(1e6 * 0.001 / python.us_per_tick, rel=0.05)  # a tick is 1 ms at 1 kHz
    assert alone.real_time_factor == pytest.approx(1e6 * 0.001 / alone.us_per_tick)
    table = speed.table(list(loops.values()))
    assert list(table["x engine alone"])[0] == "1.00"


def test_a_missing_compiled_kernel_is_said_for_its_figure_and_the_rest_is_measured(monkeypatch):
    def missing(params) -> None:
        if params.kernel == "compiled":
            raise speed.ControllerUnavailable("the compiled controller kernel (module wbos_kernel) is not built")

    monkeypatch.setattr(speed, "require_controller", missing)
    loops = {loop.name: loop for loop in speed.measure("mujoco", 0.2, 0.001)}
    compiled = loops["closed loop, compiled kernel"]
    assert compiled.us_per_tick is None and "NOT MEASURED" in compiled.note and "not built" in compiled.note
    assert loops[speed.ENGINE_ALONE].us_per_tick > 0 and loops["closed loop, python kernel"].us_per_tick > 0
    assert "NOT MEASURED" in speed.report("mujoco", 0.2, 0.001, list(loops.values()))


def test_speed_refuses_a_step_that_does_not_divide_the_control_period(capsys):
    assert main(["speed", "--engine", "mujoco", "--dt", "0.0003"]) == 2
    assert "does not divide the control period" in capsys.readouterr().err
