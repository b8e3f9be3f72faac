"""One run: build the engine's world, close the loop backend -> controller -> backend, measure."""

from __future__ import annotations

import dataclasses
import platform
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from importlib import metadata
from typing import Protocol

import numpy as np
import pandas as pd
from tqdm import tqdm

from backends import backend_class
from backends.base import Backend
from backends.coordinates import rotation_from_xyzw
from core_controller.controller import ControlOutput
from core_controller.dynamics import BipedModel
from core_controller.fall import FallCriterion
from core_controller.gait import GaitState
from core_controller.kernels import make_controller
from core_controller.robot import SIDES

from .config import RunConfig
from .contact_quality import contact_figures
from .disturbances import Disturbance, JointNoise, ObstaclePlacer, PushSchedule, Tick
from .engine_settings import adapter_arguments
from .metrics import slip_figures, summarize, walk_figures
from .timeseries import TimeSeries
from .validity import run_validity

PACKAGES = ("pin", "wbos-kernel", "mujoco", "pybullet", "dartpy", "drake", "numpy", "scipy", "pandas", "pyarrow", "rerun-sdk")


class Controller(Protocol):
    """What the loop needs of a controller, whichever kernel `make_controller` built."""

    gait: GaitState
    unsolved_ticks: int

    def step(self, t: float, q: np.ndarray, v: np.ndarray, contact: dict[str, bool]) -> ControlOutput: ...


@dataclass
class RunResult:
    summary: dict[str, object]
    timeseries: pd.DataFrame


def package_versions() -> dict[str, str]:
    versions = {}
    for package in PACKAGES:
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "not installed"
    versions["python"] = platform.python_version()
    return versions


def calibrate_noise(config: RunConfig) -> tuple[float, float]:
    """Max |q| and max |qdot| over the joints in a noise-free run of the same engine: the paper's
    noise levels are fractions of these."""
    quiet = dataclasses.replace(
        config.scenario, duration=config.scenario.noise.calibration_duration, noise=None, push=None, obstacle=None
    )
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


def disturbances(config: RunConfig, model: BipedModel) -> list[Disturbance]:
    """The scenario's disturbances, in the order their figures appear in the summary."""
    scenario, found = config.scenario, []
    if scenario.push:
        found.append(PushSchedule(scenario.push, config.dt, model.mass, config.resolved_controller().swing.nominal_duration))
    if scenario.obstacle:
        found.append(ObstaclePlacer(scenario.obstacle, config.robot.foot_radius))
    if scenario.noise:
        found.append(JointNoise(scenario.noise, *calibrate_noise(config), config.seed))
    return found


def simulate(config: RunConfig, progress: bool = True) -> RunResult:
    """Run the closed loop for the scenario's duration or until the robot falls."""
    backend_class(config.engine)  # an engine that is not installed says so before the noise calibrates on it
    scenario, model = config.scenario, BipedModel(config.robot)
    hooks = disturbances(config, model)
    with standing_backend(config, model) as backend:
        controller = make_controller(model, config.resolved_controller())
        with tqdm(total=round(scenario.duration, 3), unit="sim s", desc=config.name, disable=not progress, leave=False) as bar:
            loop = closed_loop(config, backend, controller, hooks, bar.update)
        engine = {"version": backend.version(), "settings": backend.settings()}
    ts = loop.series.frame()
    swings = controller.gait.swing_durations
    figures = summarize(ts, swings, config.resolved_controller().com_height, scenario.settle_time, scenario.ground_friction)
    figures["law_unsolved_ticks"] = controller.unsolved_ticks
    figures |= slip_figures(ts, model, config.robot.foot_radius)
    moves = [move for hook in hooks for move in hook.box_moves()]
    figures |= contact_figures(ts, model, scenario.world(), moves, config.robot.foot_radius)
    figures |= walk_figures(ts, scenario.walk_velocity, scenario.settle_time)
    for hook in hooks:
        figures |= hook.figures(ts, loop.fall_time, swings)
    figures |= run_validity(ts)
    return RunResult(run_summary(config, engine, loop, float(ts["t"].iloc[-1]) + config.control_period, figures), ts)


def run_summary(config: RunConfig, engine: dict[str, object], loop: Loop, sim_time: float, figures: dict[str, object]) -> dict[str, object]:
    """The summary of a run that ended (fallen or not): what ran, where, its figures and its cost."""
    return {
        "run": config.name,
        "status": "ok",
        "error": None,
        "engine": config.engine,
        "engine_version": engine["version"],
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
        "machine": f"{platform.machine()} {platform.system()} {platform.release()}, {_cpu_name()}",
        "params": config.params(),
    }


@dataclass
class Loop:
    series: TimeSeries
    fall_time: float | None  # None: no fall
    wall_time: float  # [s] of the loop


def closed_loop(
    config: RunConfig, backend: Backend, controller: Controller, hooks: list[Disturbance], progress: Callable[[float], object]
) -> Loop:
    """The closed loop of one run: per control tick, state -> (the hooks' view of it) -> controller
    -> record -> hooks, then the torque held over the tick's engine steps, the hooks before each.
    `progress` is told the simulated seconds every half second of them."""
    fall, truth = config.resolved_controller().fall, None  # truth: a model of its own, built when a hook alters the state
    dt, substeps = config.dt, config.substeps
    n_ticks = int(round(config.scenario.duration / config.control_period))
    series, clock = TimeSeries(n_ticks), time.perf_counter
    report_every = max(1, int(round(0.5 / (substeps * dt))))
    wall_start = tick_start = clock()
    for k in range(n_ticks):
        step = k * substeps
        t = step * dt
        q, v = backend.finite_state(t)
        contacts = backend.contacts()
        q_seen, v_seen = q, v
        for hook in hooks:
            q_seen, v_seen = hook.before_control(q_seen, v_seen)
        control_start = clock()
        out = controller.step(t, q_seen, v_seen, {side: contacts[side].in_contact for side in SIDES})
        controller_s = clock() - control_start
        if q_seen is q and v_seen is v:
            com = (out.com_pos, out.com_vel)
        else:
            truth = truth or BipedModel(config.robot)  # the controller's own model sees what it is told
            com = judged_on_truth(out, q, v, truth, fall)
        series.record(t, out, contacts, q, v, com)
        if hooks:  # a Tick costs a microsecond, a fifteenth of the loop's own time on MuJoCo
            tick = Tick(step, t, substeps, out, controller.gait, com[1])
            for hook in hooks:
                hook.after_control(tick, backend, series)
        engine_s = 0.0 if out.fell else engine_steps(backend, out.tau, range(step, step + substeps), hooks, clock)
        if k % report_every == report_every - 1:
            progress(report_every * substeps * dt)
        tick_end = clock()
        series.timing(1e6 * controller_s, 1e6 * engine_s, 1e6 * (tick_end - tick_start - controller_s - engine_s))
        tick_start = tick_end
        if out.fell:
            return Loop(series, t, clock() - wall_start)
    return Loop(series, None, clock() - wall_start)


def judged_on_truth(out: ControlOutput, q: np.ndarray, v: np.ndarray, truth: BipedModel, fall: FallCriterion) -> tuple[np.ndarray, np.ndarray]:
    """The true CoM state when the controller was told another one; the fall judged on it too."""
    com = truth.com_state(q, v)
    out.fell = fall.has_fallen(float(com[0][2]), rotation_from_xyzw(q[3:7]))
    return com


def engine_steps(backend: Backend, tau: np.ndarray, steps: range, hooks: list[Disturbance], clock: Callable[[], float]) -> float:
    """The torque held over a tick's engine steps, the hooks before each; the engine's seconds."""
    engine_s = 0.0
    for step in steps:
        for hook in hooks:
            hook.before_step(step, backend)
        start = clock()
        backend.step(tau)
        engine_s += clock() - start
    return engine_s


def controller_columns(config: RunConfig) -> dict[str, str]:
    """The control law and the kernel that ran it: the controller axis of a matrix."""
    controller = config.resolved_controller()
    return {"controller_law": controller.law, "controller_kernel": controller.kernel}


def failed_summary(config: RunConfig, error: BaseException) -> dict[str, object]:
    """The record of a run that crashed or blew up: a failed row, not a lost matrix."""
    return {
        "run": config.name,
        "status": "failed",
        "error": f"{type(error).__name__}: {error}",
        "engine": config.engine,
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


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown cpu"


__all__ = ["RunConfig", "RunResult", "failed_summary", "initial_state", "simulate", "standing_backend"]
