"""One run: build the engine's world, close the loop backend -> controller -> backend, measure."""

from __future__ import annotations

import dataclasses
import math
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from typing import Protocol

import numpy as np
import pandas as pd
from tqdm import tqdm

from backends import backend_class
from backends.base import Backend, SimulationDiverged, rotation_from_xyzw
from core_controller.controller import ControlOutput
from core_controller.dynamics import BipedModel
from core_controller.gait import GaitState
from core_controller.kernels import make_controller
from core_controller.robot import SIDES

from .config import RunConfig
from .disturbances import JointNoise, ObstaclePlacer, PushSchedule
from .metrics import obstacle_figures, push_figures, summarize
from .timeseries import TimeSeries

PACKAGES = ("pin", "wbos-kernel", "mujoco", "pybullet", "dartpy", "drake", "numpy", "scipy", "pandas", "pyarrow", "rerun-sdk")


class Controller(Protocol):
    """What the loop needs of a controller, whichever kernel `make_controller` built."""

    gait: GaitState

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


def simulate(config: RunConfig, progress: bool = True) -> RunResult:
    """Run the closed loop for the scenario's duration or until the robot falls."""
    backend_type = backend_class(config.engine)
    scenario, period = config.scenario, config.control_period
    noise = JointNoise(scenario.noise, *calibrate_noise(config), config.seed) if scenario.noise else None
    model = BipedModel(config.robot)
    controller_params = config.resolved_controller()
    push = PushSchedule(scenario.push, config.dt) if scenario.push else None
    placer = ObstaclePlacer(scenario.obstacle) if scenario.obstacle else None
    backend = backend_type(config.robot, scenario.world(), config.dt)
    try:
        backend.set_state(*initial_state(config, model))
        controller = make_controller(model, controller_params)
        bar = tqdm(total=round(scenario.duration, 3), unit="sim s", desc=config.name, disable=not progress, leave=False)
        series, fall_time, wall_time = closed_loop(
            config, backend, controller, model, (noise, push, placer), bar.update, int(round(scenario.duration / period))
        )
        bar.close()
        engine_version, engine_settings = backend.version(), backend.settings()
    finally:
        backend.close()

    ts = series.frame()
    sim_time = float(ts["t"].iloc[-1]) + period
    friction = min(config.robot.foot_friction, scenario.ground_friction)
    figures = summarize(ts, controller.gait.swing_durations, controller_params.com_height, scenario.settle_time, friction)
    if push:
        figures |= push_figures(ts, push, fall_time)
    if placer:
        figures |= obstacle_figures(ts, placer, controller.gait.swing_durations, config.robot.foot_radius)
    if noise:
        figures |= {"noise_position_amplitude": noise.position_amplitude, "noise_velocity_amplitude": noise.velocity_amplitude}
    summary: dict[str, object] = {
        "run": config.name,
        "status": "ok",
        "error": None,
        "engine": config.engine,
        "engine_version": engine_version,
        "scenario": scenario.name,
        "tag": config.tag,
        "sweep_id": config.sweep_id,
        "seed": config.seed,
        "dt": config.dt,
        "control_rate": 1.0 / period,  # the controller's rate as run: the engine step's when dt > 1 / controller.rate
        "duration": scenario.duration,
        "sim_time": sim_time,
        "fell": fall_time is not None,
        "fall_time": fall_time,
        **figures,
        "real_time_factor": sim_time / wall_time,
        "wall_time": wall_time,
        "engine_settings": engine_settings,
        "versions": package_versions(),
        "machine": f"{platform.machine()} {platform.system()} {platform.release()}, {_cpu_name()}",
        "params": config.params(),
    }
    return RunResult(summary, ts)


def closed_loop(
    config: RunConfig,
    backend: Backend,
    controller: Controller,
    model: BipedModel,
    disturbances: tuple[JointNoise | None, PushSchedule | None, ObstaclePlacer | None],
    progress: Callable[[float], object],
    n_ticks: int,
) -> tuple[TimeSeries, float | None, float]:
    """The closed loop of one run: per control tick, state -> (noise) -> controller -> record, then
    the torque held over the tick's engine steps, the push applied at each step it covers.
    Returns the time series, the fall time (None: no fall) and the loop's wall time [s];
    `progress` is told the simulated seconds every half second of them."""
    noise, push, placer = disturbances
    params = config.resolved_controller()
    truth = BipedModel(config.robot) if noise else None  # the controller's model sees the noisy state
    dt, substeps = config.dt, config.substeps
    series = TimeSeries(n_ticks)
    report_every = max(1, int(round(0.5 / (substeps * dt))))
    clock = time.perf_counter
    wall_start = tick_start = clock()
    for k in range(n_ticks):
        step = k * substeps
        t = step * dt
        q, v = backend.state()
        if not math.isfinite(q @ q + v @ v):  # cheaper than isfinite().all(); beyond 1e154 is diverged too
            raise SimulationDiverged(f"non-finite state at t = {t:.3f} s")
        contacts = backend.contacts()
        q_seen, v_seen = noise.corrupt(q, v) if noise else (q, v)
        control_start = clock()
        out = controller.step(t, q_seen, v_seen, {side: contacts[side].in_contact for side in SIDES})
        controller_s = clock() - control_start
        if truth:
            com = truth.com_state(q, v)
            out.fell = params.fall.has_fallen(float(com[0][2]), rotation_from_xyzw(q[3:7]))
        else:
            com = (out.com_pos, out.com_vel)
        if push:
            push.arm(step, t, controller.gait, params.swing.nominal_duration)
            push.observe(step, substeps, model.mass, com[1])
        if placer:
            placer.update(t, out, backend)
        series.record(t, out, contacts, q, v, com)
        if push and (force := push.tick_force(step, substeps)) is not None:
            series.push(force)
        engine_s = 0.0
        if not out.fell:
            for s in range(step, step + substeps):
                if push:
                    push.apply(s, backend)
                engine_start = clock()
                backend.step(out.tau)
                engine_s += clock() - engine_start
        if k % report_every == report_every - 1:
            progress(report_every * substeps * dt)
        tick_end = clock()
        series.timing(1e6 * controller_s, 1e6 * engine_s, 1e6 * (tick_end - tick_start - controller_s - engine_s))
        tick_start = tick_end
        if out.fell:
            return series, t, clock() - wall_start
    return series, None, clock() - wall_start


def failed_summary(config: RunConfig, error: BaseException) -> dict[str, object]:
    """The record of a run that crashed or blew up: a failed row, not a lost matrix."""
    return {
        "run": config.name,
        "status": "failed",
        "error": f"{type(error).__name__}: {error}",
        "engine": config.engine,
        "scenario": config.scenario.name,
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


__all__ = ["RunConfig", "RunResult", "failed_summary", "initial_state", "simulate"]
