"""What a run's parameters may be, checked when they are parsed, before any simulation or file:
every number finite and inside a range that makes physical sense for this robot (the message
says which), link names that exist, and an engine step and duration that give at least one
control period and a bounded number of ticks. A value outside these is refused (exit 2), never
found out inside the run, where it would only leave a failed row."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from .config import RunConfig
from .definitions import Push
from .naming import NOT_PARAMETERS, parameter_key
from .parameters import flatten

MAX_TICKS = 4_000_000  # control ticks of one run: the time series holds one row per tick (1 h at 1 kHz)
MAX_ENGINE_STEPS = 40_000_000  # engine steps of one run (1 h at 0.1 ms)
SEED_MAX = 2**32 - 1


@dataclass(frozen=True)
class Range:
    low: float
    high: float
    unit: str = ""
    open_low: bool = False  # (low, high] instead of [low, high]

    def __contains__(self, value: float) -> bool:
        return (self.low < value if self.open_low else self.low <= value) and value <= self.high

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"{'(' if self.open_low else '['}{self.low:g}, {self.high:g}]{unit}"


def _every(keys: Iterable[str], limit: Range) -> dict[str, Range]:
    return dict.fromkeys(keys, limit)


PI = round(math.pi, 4)
TIME = Range(0, 3600, "s")
MASS = Range(0.1, 50, "kg")
# keyed as `--set` takes them: scenario keys bare, controller.*, robot.*; the run's own seed and dt
# (the sweeps keep the ranges of their own sweep.* with them). A tuple's every element must be inside.
LIMITS: dict[str, Range] = {
    "duration": Range(0, 3600, "s", open_low=True),
    "dt": Range(1e-5, 0.01, "s"),
    "seed": Range(0, SEED_MAX),
    "swing_height": Range(0, 0.5, "m", open_low=True),
    "ground_friction": Range(0, 5),
    "initial_base_velocity": Range(-5, 5, "m/s"),
    "walk_velocity": Range(-2, 2, "m/s"),
    "settle_time": TIME,
    "push.time": TIME,
    "push.force": Range(0, 1e5, "N"),
    "push.duration": Range(0, 1, "s", open_low=True),
    "push.direction": Range(-1e3, 1e3),
    "push.point": Range(-1, 1, "m"),
    "push.swing_phase": Range(0, 1),
    **_every(("push.recovery_window", "push.baseline_window", "push.recovery_hold"), Range(0, 3600, "s", open_low=True)),
    "obstacle.height": Range(0, 0.25, "m", open_low=True),  # the swing apex is 0.2-0.3 m
    **_every(("obstacle.length", "obstacle.width"), Range(0, 2, "m", open_low=True)),
    "obstacle.time": TIME,
    **_every(("obstacle.x", "obstacle.y"), Range(-10, 10, "m")),
    **_every(("noise.position_fraction", "noise.velocity_fraction"), Range(0, 1)),
    "noise.calibration_duration": Range(0, 60, "s", open_low=True),
    "controller.com_height": Range(0.1, 1.5, "m"),  # Bolt stands at 0.38 m, the paper biped at 0.9 m
    **_every((f"controller.{t}_gains.kp" for t in ("com", "posture", "swing")), Range(0, 1e5, "s^-2")),
    **_every((f"controller.{t}_gains.kd" for t in ("com", "posture", "swing")), Range(0, 1e4, "s^-1")),
    "controller.swing.omega": Range(0, 200, "rad/s", open_low=True),
    "controller.swing.min_swing_time": Range(0, 1, "s"),
    "controller.swing.touchdown_depth": Range(0, 0.5, "m"),
    "controller.swing.step_down_speed": Range(0, 5, "m/s"),
    "controller.swing.step_down_after": Range(0, 2, "s"),
    "controller.swing.step_delay": Range(0, 0.5, "s"),
    "controller.swing.apex_fraction": Range(0, 2, open_low=True),
    "controller.swing.max_acceleration": Range(0, 1e4, "m/s^2", open_low=True),
    "controller.swing.touchdown_speed": Range(0, 5, "m/s"),
    "controller.planner.step_width": Range(0, 0.5, "m"),
    "controller.planner.max_reach": Range(0, 2, "m", open_low=True),
    "controller.planner.gravity": Range(1, 20, "m/s^2"),
    "controller.planner.min_vertical_acceleration": Range(-1, 0, "g", open_low=True),  # omega stays real
    "controller.planner.velocity_gain": Range(-10, 10, "s"),
    "controller.planner.desired_velocity": Range(-2, 2, "m/s"),
    "controller.planner.position_gain": Range(0, 10),
    "controller.fall.min_com_height": Range(0, 1.5, "m"),
    "controller.fall.max_tilt": Range(0, PI, "rad"),
    "controller.rate": Range(10, 1e5, "Hz"),
    **_every((f"controller.tsid.{t}_weight" for t in ("com", "posture", "swing")), Range(0, 1e6, open_low=True)),
    "controller.tsid.min_normal_force": Range(0, 1000, "N"),
    "controller.wbos.min_normal_force": Range(0, 1000, "N"),
    "controller.tsid.friction": Range(0, 5, open_low=True),
    "robot.torso_mass": Range(1, 200, "kg"),
    **_every(("robot.hip_mass", "robot.thigh_mass", "robot.shank_mass"), MASS),
    "robot.foot_mass": Range(0.001, 5, "kg"),
    "robot.torso_size": Range(0.05, 2, "m"),
    "robot.torso_com_height": Range(0, 1, "m"),
    "robot.hip_width": Range(0.05, 1, "m"),
    **_every(("robot.thigh_length", "robot.shank_length"), Range(0.1, 1.5, "m")),
    "robot.foot_radius": Range(0.005, 0.1, "m"),
    "robot.limb_width": Range(0.01, 0.3, "m"),
    **_every(("robot.hip_roll_range", "robot.hip_pitch_range", "robot.knee_range"), Range(-PI, PI, "rad")),
    "robot.max_torque": Range(0, 1e4, "N*m", open_low=True),
    "robot.max_joint_velocity": Range(0, 1000, "rad/s", open_low=True),
    "robot.foot_torsional_friction": Range(0, 0.2, "m"),
    "engine.contact_timeconst": Range(0, 1, "s", open_low=True),
    "engine.impratio": Range(1, 1000),
    "engine.solver_iterations": Range(1, 10000),
    "engine.contact_erp": Range(0, 1),
    "engine.tolerance": Range(1e-14, 1e-3),
    **dict.fromkeys(("engine.pgs_max_iterations", "engine.admm_max_iterations"), Range(1, 1e6)),
}


def run_parameters(config: RunConfig) -> dict[str, Any]:
    """Every parameter of a run by the key that sets it (not SCENARIO_OWNED's: they follow their scenario keys)."""
    return {parameter_key(key): value for key, value in flatten(config.params()).items() if key not in NOT_PARAMETERS}


def check_values(values: dict[str, Any], limits: Mapping[str, Range] = LIMITS) -> None:
    """Every number finite and inside its range in `limits`; a sweep's lists not empty."""
    for key, value in values.items():
        elements = value if isinstance(value, (tuple, list)) else (value,)
        if key.startswith("sweep.") and isinstance(value, (tuple, list)) and not value:
            raise ValueError(f"{key} is empty: give at least one value")
        for element in elements:
            if isinstance(element, bool) or not isinstance(element, (int, float)):
                continue
            if not math.isfinite(element):
                raise ValueError(f"{key} must be a finite number, got {_show(value)}")
            limit = limits.get(key)
            if limit is not None and element not in limit:
                raise ValueError(f"{key} = {_show(value)} is outside {limit}, the range that makes sense for this robot")


def check_run(config: RunConfig) -> None:
    """ValueError, saying what and why, for a run that cannot be what it asks for."""
    values = run_parameters(config)
    check_values(values)
    scenario, robot = config.scenario, config.robot
    period = config.control_period
    if scenario.duration < period:
        raise ValueError(f"duration {scenario.duration:g} s is shorter than one control period ({period:g} s)")
    if scenario.duration / period > MAX_TICKS or scenario.duration / config.dt > MAX_ENGINE_STEPS:
        raise ValueError(
            f"duration {scenario.duration:g} s at dt = {config.dt:g} s is {scenario.duration / config.dt:.3g} engine steps and "
            f"{scenario.duration / period:.3g} control ticks; at most {MAX_ENGINE_STEPS:.3g} and {MAX_TICKS:.3g}"
        )
    for joint in ("hip_roll", "hip_pitch", "knee"):
        low, high = robot.joint_range(joint)
        if not low < high:
            raise ValueError(f"robot.{joint}_range must be LOW,HIGH with LOW < HIGH, got {low:g},{high:g}")
    if not robot.name.replace("_", "").isalnum():
        raise ValueError(f"robot.name names the URDF robot: letters, digits and '_' only, got {robot.name!r}")
    if scenario.noise and scenario.noise.calibration_duration < period:
        raise ValueError(
            f"noise.calibration_duration {scenario.noise.calibration_duration:g} s is shorter than one control period ({period:g} s)"
        )
    if scenario.settle_time >= scenario.duration:
        raise ValueError(
            f"settle_time {scenario.settle_time:g} s is at or past the end of the {scenario.duration:g} s run: the z_CoM band and CoM "
            "bounds, taken after it, would have no window; set a shorter settle_time (--set settle_time=0) or a longer duration"
        )
    obstacle = scenario.obstacle
    if obstacle and obstacle.at_next_landing and obstacle.time >= scenario.duration:
        raise ValueError(
            f"obstacle.time {obstacle.time:g} s is at or past the end of the {scenario.duration:g} s run: the box would never be placed"
        )
    if scenario.push:
        _check_push(config, scenario.push)


def _check_push(config: RunConfig, push: Push) -> None:
    duration = config.scenario.duration
    links = config.robot.link_names()
    if push.body not in links:
        raise ValueError(f"push.body {push.body!r} is not a link of the robot; links: {', '.join(links)}")
    # with a swing phase the push waits for a swing after push.time: up to two nominal swings
    wait = 2 * config.resolved_controller().swing.nominal_duration if push.swing_phase is not None else 0.0
    if push.swing_phase is None and push.time < config.control_period:
        raise ValueError(
            f"a push at {push.time:g} s has no time before it for the pre-push band that recovery is judged against: "
            f"push.time >= {config.control_period:g} s"
        )
    needed = push.time + wait + max(push.recovery_window, push.duration)
    if needed > duration + 1e-9:
        raise ValueError(
            f"the push at {push.time:g} s{f' (plus up to {wait:.2f} s to its swing phase)' if wait else ''}, "
            f"its {push.duration:g} s of force and its "
            f"{push.recovery_window:g} s recovery window need a run of {needed:g} s, not {duration:g} s: "
            "set push.time, push.recovery_window or the duration"
        )


def _show(value: Any) -> str:
    return (
        ",".join(f"{v:g}" for v in value) if isinstance(value, (tuple, list)) else f"{value:g}" if isinstance(value, float) else str(value)
    )


__all__ = ["LIMITS", "MAX_ENGINE_STEPS", "MAX_TICKS", "Range", "SEED_MAX", "check_run", "check_values", "run_parameters"]
