"""`wbos-bench speed`: the five loops of an engine measured in a process of its own, and printed."""

from __future__ import annotations

import pytest

from commands.cli import main
from experiments import speed


@pytest.mark.slow
def test_speed_prints_the_five_loops_of_an_engine_and_its_checks(capsys):
    status = main(["speed", "--engine", "mujoco", "--duration", "0.3", "--flat-duration", "0.5"])
    printed = capsys.readouterr().out
    assert printed.startswith("mujoco: flat, 0.3 s simulated, dt = 1 ms, controller at 1000 Hz")
    for row in (
        speed.ENGINE_ALONE,
        speed.BARE_LOOP,
        "closed loop, compiled kernel",
        "closed loop, python kernel",
        "closed loop, python kernel, tsid law",
    ):
        assert row in printed
    assert "replay retraces the closed loop exactly" in printed  # the engine alone did the closed loop's work
    checks = [line.strip() for line in printed.split("regression checks:", 1)[1].splitlines() if line.strip()]
    assert [c.split(":")[0].split(None, 1)[1] for c in checks] == [
        "compiled tick, median [us]",
        "compiled tick, p99 [us]",
        "closed loop per tick / bare loop per tick",
        f"real-time factor, {speed.FULL_FLAT}",
    ]
    assert status == (0 if all(c.startswith("PASS") for c in checks) else 1)  # the figures are this machine's: not asserted


def test_the_figures_of_one_engine_are_consistent():
    loops = {loop.name: loop for loop in speed.measure("mujoco", 0.3, 0.0005)}
    alone, python, bare = loops[speed.ENGINE_ALONE], loops["closed loop, python kernel"], loops[speed.BARE_LOOP]
    assert "exactly" in alone.note  # two engine steps per control tick, replayed as the closed loop ran them
    assert python.engine_share is not None and bare.engine_share is not None
    assert alone.us_per_tick is not None and python.us_per_tick is not None and bare.us_per_tick is not None
    assert 0.0 < python.engine_share < 1.0 and 0.0 < bare.engine_share < 1.0
    assert bare.note == ""  # it walked the whole time, two engine steps per tick
    assert bare.real_time_factor == pytest.approx(1e6 * 0.001 / bare.us_per_tick)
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
    for name in ("closed loop, compiled kernel", speed.BARE_LOOP):  # the bare loop runs the compiled tick
        assert loops[name].us_per_tick is None and "NOT MEASURED" in loops[name].note and "not built" in loops[name].note
    alone, python = loops[speed.ENGINE_ALONE].us_per_tick, loops["closed loop, python kernel"].us_per_tick
    assert alone is not None and alone > 0 and python is not None and python > 0
    assert "NOT MEASURED" in speed.report("mujoco", 0.2, 0.001, list(loops.values()))


def test_speed_refuses_a_step_that_does_not_divide_the_control_period(capsys):
    assert main(["speed", "--engine", "mujoco", "--dt", "0.0003"]) == 2
    assert "does not divide the control period" in capsys.readouterr().err
