"""One run: its engine and world, its controller and disturbances, the closed loop run over them
(scenarios.loop), and its figures and summary: what ran, where, and what it cost."""

from __future__ import annotations

import dataclasses
import os
import platform
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from backends import backend_class
from backends.base import Backend
from core_controller.dynamics import BipedModel
from core_controller.kernels import make_controller

from .config import RunConfig
from .contact_quality import contact_figures
from .definitions import DISTURBANCES, SensorNoise
from .disturbances import Disturbance, JointNoise, ObstaclePlacer, PushSchedule
from .engine_settings import adapter_arguments
from .loop import ClosedLoop, Loop
from .metrics import slip_figures, summarize, torque_figures, walk_figures
from .timeseries import TimeSeries
from .validity import run_validity
from .versions import package_versions


@dataclass
class RunResult:
    summary: dict[str, Any]  # JSON data
    timeseries: pd.DataFrame


def calibrate_noise(config: RunConfig, noise: SensorNoise) -> tuple[float, float]:
    """Max |q| and max |qdot| over the joints in a noise-free run of the same engine: the paper's
    noise levels are fractions of these."""
    quiet = dataclasses.replace(config.scenario, duration=noise.calibration_duration, noise=None, push=None, obstacle=None)
    ts = simulate(dataclasses.replace(config, scenario=quiet), progress=False).timeseries
    q_columns = [c for c in ts.columns if c.startswith("q_")]
    dq_columns = [c for c in ts.columns if c.startswith("dq_")]
    return float(ts[q_columns].abs().to_numpy().max()), float(ts[dq_columns].abs().to_numpy().max())


def initial_state(config: RunConfig, model: BipedModel) -> tuple[np.ndarray, np.ndarray]:
    """Where a run starts: standing at the controller's CoM height, with the scenario's base velocity."""
    q0 = model.standing_configuration(config.resolved_controller().com_height)
    v0 = np.zeros(model.nv)
    v0[:3] = config.scenario.initial_base_velocity  # the standing pose has a level, unrotated base
    return q0, v0


@contextmanager
def standing_backend(config: RunConfig, model: BipedModel) -> Iterator[Backend]:
    """The run's engine and world with the robot at its initial state; closed on leaving."""
    backend = backend_class(config.engine)(config.robot, config.scenario.world(), config.dt, **adapter_arguments(config.settings))
    try:
        backend.set_state(*initial_state(config, model))
        yield backend
    finally:
        backend.close()


def disturbance(kind: str, config: RunConfig, model: BipedModel) -> Disturbance:
    scenario = config.scenario
    if kind == "push" and scenario.push is not None:
        return PushSchedule(scenario.push, config.dt, model.mass, config.resolved_controller().swing.nominal_duration)
    if kind == "obstacle" and scenario.obstacle is not None:
        return ObstaclePlacer(scenario.obstacle, config.robot.foot_radius)
    if kind == "noise" and scenario.noise is not None:
        return JointNoise(scenario.noise, *calibrate_noise(config, scenario.noise), config.seed)
    raise ValueError(f"scenario {scenario.name!r} has no {kind}")


def disturbances(config: RunConfig, model: BipedModel) -> list[Disturbance]:
    """The scenario's disturbances, in the order their figures appear in the summary."""
    return [disturbance(kind, config, model) for kind in DISTURBANCES if getattr(config.scenario, kind)]


class Simulation:
    """A run in progress: its engine, controller, disturbances and closed loop. `simulate` runs one
    from its start to its end; experiments.processes.branching runs a past several runs share in one, and each
    of them continues from a fork of it (`branch`)."""

    def __init__(self, config: RunConfig, progress: bool = True, watch: Callable[[TimeSeries], object] | None = None):
        backend_class(config.engine)  # an engine that is not installed says so before the noise calibrates on it
        self.config, self.model = config, BipedModel(config.robot)
        self.hooks = disturbances(config, self.model)
        self._open = ExitStack()
        self.backend = self._open.enter_context(standing_backend(config, self.model))
        self.controller = make_controller(self.model, config.resolved_controller())
        self._bar = self._open.enter_context(
            tqdm(total=round(config.scenario.duration, 3), unit="sim s", desc=config.name, disable=not progress, leave=False)
        )
        self.loop = ClosedLoop(config, self.backend, self.controller, self.hooks, self._bar.update, watch)

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *error: object) -> None:
        self._open.close()

    def branch(self, config: RunConfig) -> None:
        """Go on as `config`, a run whose past is this one's so far: its own disturbance where it
        differs (built as the run would have it at the start; experiments.processes.branching says when that
        is the state it has now), its name and parameters everywhere else."""
        kinds = [kind for kind in DISTURBANCES if getattr(self.config.scenario, kind)]
        if kinds != [kind for kind in DISTURBANCES if getattr(config.scenario, kind)]:
            raise ValueError(f"{config.name} has other disturbances than {self.config.name}: it shares no past with it")
        for i, kind in enumerate(kinds):
            if getattr(config.scenario, kind) != getattr(self.config.scenario, kind):
                self.hooks[i] = disturbance(kind, config, self.model)
        self.config = self.loop.config = config

    def run_to_end(self) -> RunResult:
        """The loop to the run's end (or the robot's fall), then `result`; what the engine or the
        law raises on the way comes out as RunFailed, with the simulated time reached."""
        try:
            self.loop.advance()
        except Exception as error:
            raise RunFailed(self.loop.tick * self.config.control_period) from error
        return self.result()

    def result(self) -> RunResult:
        """The run's figures and summary, once its loop has ended."""
        config, scenario, model, controller = self.config, self.config.scenario, self.model, self.controller
        self._bar.close()
        loop = self.loop.result()
        engine: dict[str, object] = {"version": self.backend.version(), "settings": self.backend.settings()}
        ts = loop.series.frame()
        swings = controller.gait.swing_durations
        figures = summarize(ts, swings, config.resolved_controller().com_height, scenario.settle_time, scenario.ground_friction)
        figures |= torque_figures(ts, config.robot.max_torque)
        figures["law_unsolved_ticks"] = controller.unsolved_ticks
        figures |= slip_figures(ts, model, config.robot.foot_radius)
        moves = [move for hook in self.hooks for move in hook.box_moves()]
        figures |= contact_figures(ts, model, scenario.world(), moves, config.robot.foot_radius)
        figures |= walk_figures(ts, scenario.walk_velocity, scenario.settle_time)
        for hook in self.hooks:
            figures |= hook.figures(ts, loop.fall_time, swings)
        figures |= run_validity(ts)
        figures["disturbance_missed"] = (
            "; ".join(m for hook in self.hooks if (m := hook.missed())) or None
        )  # what the sweeps and the report read
        return RunResult(run_summary(config, engine, loop, float(ts["t"].iloc[-1]) + config.control_period, figures), ts)


def simulate(config: RunConfig, progress: bool = True, watch: Callable[[TimeSeries], object] | None = None) -> RunResult:
    """Run the closed loop for the scenario's duration or until the robot falls; `watch` is shown
    the series so far every half simulated second (a live stream: scenarios.live)."""
    with Simulation(config, progress, watch) as run:
        return run.run_to_end()


def run_summary(config: RunConfig, engine: dict[str, object], loop: Loop, sim_time: float, figures: dict[str, object]) -> dict[str, object]:
    """The summary of a run that ended (fallen or not): what ran, where, its figures and its cost."""
    return {
        "run": config.name,
        "status": "ok",
        "error": None,
        "engine": config.engine,
        "engine_version": engine["version"],
        "robot": config.robot.key,
        "scenario": config.scenario.name,
        **controller_columns(config),
        "tag": config.tag,
        "sweep_id": config.sweep_id,
        "seed": config.seed,
        "dt": config.dt,
        "control_rate": 1.0 / config.control_period,  # the controller's rate as run: the engine step's when dt > 1 / controller.rate
        "duration": config.scenario.duration,
        "sim_time": sim_time,
        "fell": loop.fall_time is not None,
        "fall_time": loop.fall_time,
        **figures,
        "real_time_factor": sim_time / loop.wall_time,
        "wall_time": loop.wall_time,
        "engine_settings": engine["settings"],
        "versions": package_versions(),
        **machine(),
        "params": config.params(),
    }


def machine() -> dict[str, object]:
    """Where a run was timed: timings of two runs compare only on the same CPU model, core count and OS."""
    return {
        "machine": f"{platform.machine()} {platform.system()} {platform.release()}, {_cpu_name()}",
        "cpu_model": _cpu_name(),
        "cpu_cores": os.cpu_count(),
        "os": f"{_os_name()} ({platform.system()} {platform.release()}, {platform.machine()})",
    }


def controller_columns(config: RunConfig) -> dict[str, str]:
    """The control law and the kernel that ran it: the controller axis of a matrix."""
    controller = config.resolved_controller()
    return {"controller_law": controller.law, "controller_kernel": controller.kernel}


class RunFailed(Exception):
    """A run's loop raised (the cause is the error): at `sim_time` [s] of simulated time, the
    start of the tick that raised. An engine's own message may give a time of its own clock."""

    def __init__(self, sim_time: float):
        super().__init__(f"at {sim_time:.3f} s simulated")
        self.sim_time = sim_time


def failed_summary(config: RunConfig, error: BaseException) -> dict[str, object]:
    """The record of a run that crashed or blew up: a failed row, not a lost matrix; the simulated
    time it had reached, when it had started (RunFailed)."""
    reached = error.sim_time if isinstance(error, RunFailed) else None
    cause = error.__cause__ if isinstance(error, RunFailed) and error.__cause__ is not None else error
    return {
        "run": config.name,
        "status": "failed",
        "error": f"{type(cause).__name__}: {cause}",
        "sim_time": reached,
        "engine": config.engine,
        "robot": config.robot.key,
        "scenario": config.scenario.name,
        **controller_columns(config),
        "tag": config.tag,
        "sweep_id": config.sweep_id,
        "seed": config.seed,
        "dt": config.dt,
        "duration": config.scenario.duration,
        "fell": None,
        "versions": package_versions(),
        "params": config.params(),
    }


def _os_name() -> str:
    try:
        return platform.freedesktop_os_release().get("PRETTY_NAME", platform.system())
    except OSError:
        return platform.system()


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown cpu"


__all__ = ["RunConfig", "RunFailed", "RunResult", "failed_summary", "initial_state", "simulate", "standing_backend"]
