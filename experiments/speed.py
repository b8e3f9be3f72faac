"""`wbos-bench speed`: where a closed-loop tick's time goes on this machine, per engine.

Four ways of running each engine on the flat scenario: the engine stepping alone (the torques
of a closed-loop run replayed from the same start, no controller in the loop), the closed loop
with the compiled kernel, with the Python kernel, and with the TSID law (docs/design.md §3.1; Python
only). Each engine is measured in
a process of its own, one engine after the other, so that engines neither share the cores nor
inherit each other's state. The figures are this machine's: noisy when it is shared.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
import pandas as pd

from backends import backend_class
from core_controller.controller import ControllerParams
from core_controller.dynamics import BipedModel
from core_controller.kernels import ControllerUnavailable, require_controller

from scenarios.config import RunConfig
from scenarios.definitions import get_scenario
from scenarios.engine_settings import adapter_arguments
from scenarios.runner import initial_state, simulate
from scenarios.timeseries import Q, TAU, TIMING_COLUMNS

ENGINE_ALONE = "engine alone (replay)"


@dataclass(frozen=True)
class Loop:
    """One way of running an engine: the wall time per control tick and where it went."""

    name: str
    us_per_tick: float | None = None  # wall time / control ticks
    real_time_factor: float | None = None
    engine_step_us: float | None = None  # medians per tick; the replay's is its wall time per tick
    controller_us: float | None = None
    overhead_us: float | None = None
    engine_share: float | None = None  # of the wall time
    note: str = ""  # why there is no figure, or how the replay followed the closed loop


def config(engine: str, duration: float, dt: float, kernel: str = "python", law: str = "wbos") -> RunConfig:
    scenario = dataclasses.replace(get_scenario("flat"), duration=duration)
    return RunConfig(engine, scenario, dt=dt, controller=ControllerParams(kernel=kernel, law=law), recording=False)


def loop_name(run: RunConfig) -> str:
    controller = run.resolved_controller()
    return f"closed loop, {controller.kernel} kernel" + (f", {controller.law} law" if controller.law != "wbos" else "")


def time_closed_loop(run: RunConfig) -> tuple[Loop, pd.DataFrame]:
    result = simulate(run, progress=False)
    s, ts = result.summary, result.timeseries
    spent = ts[list(TIMING_COLUMNS)].to_numpy()
    loop = Loop(
        loop_name(run),
        us_per_tick=1e6 * float(s["wall_time"]) / len(ts),
        real_time_factor=float(s["real_time_factor"]),
        engine_step_us=float(s["engine_step_us_median"]),
        controller_us=float(s["controller_us_median"]),
        overhead_us=float(s["overhead_us_median"]),
        engine_share=float(spent[:, 1].sum() / spent.sum()),
    )
    return loop, ts


def time_engine_alone(run: RunConfig, ts: pd.DataFrame) -> Loop:
    """The closed loop's torques, each held over its tick's engine steps, up to its last tick; then
    the state against the one the closed loop recorded there."""
    torques, recorded = ts.iloc[:, TAU].to_numpy(), ts.iloc[-1, Q].to_numpy(dtype=float)
    backend = backend_class(run.engine)(run.robot, run.scenario.world(), run.dt, **adapter_arguments(run.settings))
    try:
        backend.set_state(*initial_state(run, BipedModel(run.robot)))
        substeps, clock = run.substeps, time.perf_counter
        start = clock()
        for tau in torques[:-1]:
            for _ in range(substeps):
                backend.step(tau)
        wall = clock() - start
        departure = float(np.abs(backend.state()[0] - recorded).max())
    finally:
        backend.close()
    ticks = len(torques) - 1
    us = 1e6 * wall / ticks
    note = "replay retraces the closed loop exactly" if departure == 0.0 else f"replay departs from the closed loop by up to {departure:.1e} in q"
    return Loop(ENGINE_ALONE, us_per_tick=us, real_time_factor=ticks * run.control_period / wall, engine_step_us=us, engine_share=1.0, note=note)


def measure(engine: str, duration: float, dt: float) -> list[Loop]:
    """The four loops of one engine, in this process: the Python kernel's closed loop first (the
    replay takes its torques), then the replay, then the compiled kernel's closed loop, or why not,
    then the TSID law's."""
    python, ts = time_closed_loop(config(engine, duration, dt))
    alone = time_engine_alone(config(engine, duration, dt), ts)
    compiled = loop_if_available(config(engine, duration, dt, kernel="compiled"))
    baseline = loop_if_available(config(engine, duration, dt, law="tsid"))
    return [alone, compiled, python, baseline]


def loop_if_available(run: RunConfig) -> Loop:
    """The closed loop of `run` timed, or why not: its kernel or law cannot be loaded here."""
    try:
        require_controller(run.controller)
    except ControllerUnavailable as error:
        return Loop(loop_name(run), note=f"{loop_name(run)}: NOT MEASURED, not importable: {error}")
    return time_closed_loop(run)[0]


def measure_apart(engine: str, duration: float, dt: float) -> list[Loop]:
    """`measure` in a fresh process of its own."""
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as process:
        return process.submit(measure, engine, duration, dt).result()


def table(loops: list[Loop]) -> pd.DataFrame:
    """One row per loop; 'x engine alone' is its time per tick over the engine's alone."""
    alone = next((loop.us_per_tick for loop in loops if loop.name == ENGINE_ALONE), None)

    def cell(value: float | None, spec: str) -> str:
        return "-" if value is None else spec.format(value)

    return pd.DataFrame([
        {
            "loop": loop.name,
            "us/tick": cell(loop.us_per_tick, "{:.1f}"),
            "real time": cell(loop.real_time_factor, "{:.1f}x"),
            "engine [us]": cell(loop.engine_step_us, "{:.1f}"),
            "controller [us]": cell(loop.controller_us, "{:.1f}"),
            "overhead [us]": cell(loop.overhead_us, "{:.1f}"),
            "x engine alone": cell(loop.us_per_tick / alone if loop.us_per_tick and alone else None, "{:.2f}"),
            "non-engine share": cell(None if loop.engine_share is None else 1.0 - loop.engine_share, "{:.0%}"),
        }
        for loop in loops
    ])


def report(engine: str, duration: float, dt: float, loops: list[Loop]) -> str:
    run = config(engine, duration, dt)
    lines = [
        f"{engine}: flat, {duration:g} s simulated, dt = {1e3 * dt:g} ms, controller at {1.0 / run.control_period:g} Hz "
        "(engine, controller, overhead: medians per control tick)",
        table(loops).to_string(index=False),
    ]
    return "\n".join(lines + [f"  {loop.note}" for loop in loops if loop.note])


__all__ = ["Loop", "config", "measure", "measure_apart", "report", "table"]
