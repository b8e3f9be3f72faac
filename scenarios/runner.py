"""One run: build the engine's world, close the loop backend -> controller -> backend, measure."""

from __future__ import annotations

import dataclasses
import platform
import time
from dataclasses import dataclass, field
from importlib import metadata

import numpy as np
import pandas as pd
from tqdm import tqdm

from backends import backend_class
from backends.base import SimulationDiverged
from core_controller.controller import ControllerParams, WalkingController
from core_controller.dynamics import BipedModel
from core_controller.robot import SIDES, BipedDescription

from .definitions import Scenario
from .metrics import summarize
from .timeseries import TimeSeries

PACKAGES = ("pin", "mujoco", "pybullet", "dartpy", "numpy", "scipy", "pandas", "pyarrow", "rerun-sdk")


@dataclass(frozen=True)
class RunConfig:
    engine: str
    scenario: Scenario
    seed: int = 0
    dt: float = 0.001
    controller: ControllerParams = field(default_factory=ControllerParams)
    robot: BipedDescription = field(default_factory=BipedDescription)
    settle_time: float = 1.0  # [s] excluded from the z_CoM band and CoM bounds

    def __post_init__(self) -> None:
        if not self.dt > 0:
            raise ValueError(f"dt must be > 0 s, got {self.dt}")
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")

    @property
    def name(self) -> str:
        return f"{self.engine}__{self.scenario.name}"

    def resolved_controller(self) -> ControllerParams:
        swing = dataclasses.replace(self.controller.swing, height=self.scenario.swing_height)
        return dataclasses.replace(self.controller, swing=swing)

    def params(self) -> dict[str, object]:
        """Every resolved parameter, enough to reproduce the run."""
        return {
            "engine": self.engine,
            "scenario": dataclasses.asdict(self.scenario),
            "seed": self.seed,
            "dt": self.dt,
            "settle_time": self.settle_time,
            "controller": dataclasses.asdict(self.resolved_controller()),
            "robot": dataclasses.asdict(self.robot),
        }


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


def simulate(config: RunConfig, progress: bool = True) -> RunResult:
    """Run the closed loop for the scenario's duration or until the robot falls."""
    backend_type = backend_class(config.engine)
    scenario = config.scenario
    model = BipedModel(config.robot)
    controller_params = config.resolved_controller()
    backend = backend_type(config.robot, scenario.world(), config.dt)
    try:
        q0 = model.standing_configuration(controller_params.com_height)
        v0 = np.zeros(model.nv)
        v0[:3] = scenario.initial_base_velocity  # the standing pose has a level, unrotated base
        backend.set_state(q0, v0)
        controller = WalkingController(model, controller_params)
        n_ticks = int(round(scenario.duration / config.dt))
        series = TimeSeries(n_ticks)
        fell, fall_time = False, None
        bar = tqdm(total=round(scenario.duration, 3), unit="sim s", desc=config.name, disable=not progress, leave=False)
        report_every = max(1, int(round(0.5 / config.dt)))
        no_push = np.zeros(3)
        wall_start = time.perf_counter()
        for k in range(n_ticks):
            t = k * config.dt
            q, v = backend.state()
            if not (np.isfinite(q).all() and np.isfinite(v).all()):
                raise SimulationDiverged(f"non-finite state at t = {t:.3f} s")
            contacts = backend.contacts()
            tick_start = time.perf_counter()
            out = controller.step(t, q, v, {side: contacts[side].in_contact for side in SIDES})
            tick_us = (time.perf_counter() - tick_start) * 1e6
            series.record(t, out, contacts, q, no_push, tick_us)
            if out.fell:
                fell, fall_time = True, t
                break
            backend.step(out.tau)
            if k % report_every == report_every - 1:
                bar.update(report_every * config.dt)
        wall_time = time.perf_counter() - wall_start
        bar.close()
        engine_version, engine_settings = backend.version(), backend.settings()
    finally:
        backend.close()

    ts = series.frame()
    sim_time = float(ts["t"].iloc[-1]) + config.dt
    summary: dict[str, object] = {
        "run": config.name,
        "status": "ok",
        "error": None,
        "engine": config.engine,
        "engine_version": engine_version,
        "scenario": scenario.name,
        "seed": config.seed,
        "dt": config.dt,
        "duration": scenario.duration,
        "sim_time": sim_time,
        "fell": fell,
        "fall_time": fall_time,
        **summarize(ts, controller.gait.swing_durations, controller_params.com_height, config.settle_time),
        "real_time_factor": sim_time / wall_time,
        "wall_time": wall_time,
        "engine_settings": engine_settings,
        "versions": package_versions(),
        "machine": f"{platform.machine()} {platform.system()} {platform.release()}, {_cpu_name()}",
        "params": config.params(),
    }
    return RunResult(summary, ts)


def failed_summary(config: RunConfig, error: BaseException) -> dict[str, object]:
    """The record of a run that crashed or blew up: a failed row, not a lost matrix."""
    return {
        "run": config.name,
        "status": "failed",
        "error": f"{type(error).__name__}: {error}",
        "engine": config.engine,
        "scenario": config.scenario.name,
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


__all__ = ["RunConfig", "RunResult", "simulate", "failed_summary"]
