"""Coulomb friction against its exact answers (docs/design.md §9), the robot held as one block
(holding.py) so that only gravity and the contact act on its centre of mass.

- Slide: given a horizontal speed v on flat ground of coefficient mu, the block decelerates at
  exactly mu g, opposite its motion, and stops after v^2 / (2 mu g), without drifting sideways,
  its feet pressing with its weight. The block slides forward, along a diagonal or sideways (its
  feet side by side across the motion, at 45 deg to it, or one behind the other). Forward and
  sideways, the friction of each foot has no moment about the vertical, however the weight splits
  between the feet; along the diagonal the friction of the more loaded foot turns the block, which
  the feet's yaw friction (docs/design.md §2) must hold: the block's heading is a measure too.
  Its premise is that both feet stay loaded: where the friction's moment about the centre of mass
  lifts the trailing foot in the held block's statics (held_statics.py), the block would slide on
  one foot at the edge of a lift-off, kept from tipping by the hold alone; such a variant is not
  run, and its row says why.
- Incline: gravity tilted by theta (World.gravity_tilt), the block facing downhill. Below
  atan(mu) it stays where it is; above, it slides down at g (sin theta - mu cos theta), a small
  difference of two large forces, so the verdict is on the coefficient that acceleration implies.
  The heading of the slope is swept like the slide's: a friction pyramid is a cone only along its
  axes.

Every figure comes from the robot's own motion (its centre of mass, Pinocchio's, from the engine's
state): the friction is the change of its momentum, the normal force that of its vertical momentum
plus the weight; the normal force the engine reports is a figure of its own."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from backends import World
from backends.coordinates import rotation_from_xyzw
from core_controller.dynamics import BipedModel
from core_controller.robot import SIDES, STANDARD_GRAVITY, RobotDescription

from .held_statics import sliding_foot_loads
from .holding import Hold, standing_pose, step_held
from .stepping import Case, Trajectory, open_backend, trajectory_gates
from .verdicts import Band, verdict, without_premise

START = 0.01  # [s] of the slide left out of its deceleration: the contact taking the new motion up
STOPPED = 0.1  # of the slide's speed: below it, the slide's deceleration window ends
TIPPED = 0.1  # [rad] of torso tilt: beyond it the hold lost the torso, and the case its answer

DECELERATION = Band(
    "deceleration_ratio",
    "deceleration / (mu g)",
    0.98,
    1.02,
    "rigid Coulomb: exactly 1; 2 % allows a soft contact's regularized friction, and is finer than a friction coefficient is known",
)
STOPPING = Band(
    "stopping_ratio",
    "stopping distance / (v^2 / (2 mu g))",
    0.97,
    1.03,
    "exactly 1 with the deceleration; 3 % adds the slide's first milliseconds, while a soft contact takes the new motion up",
)
DIRECTION = Band(
    "direction_error",
    "friction direction off the motion [deg]",
    -1.0,
    1.0,
    "Coulomb friction opposes the slip: 0; 1 deg is the drift allowed below",
)
DRIFT = Band(
    "drift_ratio",
    "feet's lateral drift / stopping distance",
    -math.sin(math.radians(1.0)),
    math.sin(math.radians(1.0)),
    "none: friction opposite the motion keeps it straight; sin(1 deg), the direction's band",
)
NORMAL = Band(
    "normal_ratio",
    "reported normal force / weight",
    0.98,
    1.02,
    "the block's weight (its height does not change); the engine's own report of it",
)
HEADING = Band(
    "yaw_change",
    "turn of the block [deg]",
    -0.5,
    0.5,
    "none: forward and sideways nothing turns it; along the diagonal the feet's yaw friction holds it (its limit, 0.05 m x weight, "
    "exceeds the unequal friction's moment, at most 0.1 m x mu x weight x sin 45 deg)",
)
NORMAL_SPREAD = Band(
    "normal_spread",
    "normal force RMS change / weight",
    0.0,
    0.1,
    "a constant weight on a block that neither hops nor rocks; 10 % allows a soft contact's settling",
)
CREEP = Band(
    "creep_speed",
    "feet's creep [m/s]",
    0.0,
    0.001,
    "none below atan(mu); 1 mm/s moves a stance foot by less than half a millimetre in a step",
)
SLIP_FRICTION = Band(
    "friction_ratio",
    "implied friction / mu",
    0.98,
    1.02,
    "the coefficient g (sin theta - a) / (g cos theta) that the acceleration a implies, to the slide's 2 %",
)
INCLINE_NORMAL = Band(
    "normal_ratio",
    "reported normal force / (weight cos theta)",
    0.98,
    1.02,
    "the weight's component across the slope; the engine's own report of it",
)


@dataclass(frozen=True)
class SlideParams:
    speed: float  # [m/s]
    friction: float
    heading: float  # [deg] of the motion in the world
    across: float  # [deg] of the motion from the robot's forward axis: 0 forward, 45 diagonal, 90 sideways
    settle: float  # [s] held at rest before the push
    hold_frequency: float  # [rad/s]
    sample_period: float  # [s]


def _unit(heading: float) -> tuple[np.ndarray, np.ndarray]:
    """The heading's unit vector [deg] and the one to its left."""
    h = math.radians(heading)
    return np.array([math.cos(h), math.sin(h), 0.0]), np.array([-math.sin(h), math.cos(h), 0.0])


def _com(model: BipedModel, trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    com, velocity = zip(*(model.com_state(q, v) for q, v in zip(trajectory.q, trajectory.v)))
    return np.array(com), np.array(velocity)


def _tilt(trajectory: Trajectory) -> float:
    """[rad] the torso's largest tilt from level: |z_torso x z_world| from the quaternion."""
    x, y = trajectory.q[:, 3], trajectory.q[:, 4]
    return float(np.arcsin(np.clip(2 * np.sqrt(x * x + y * y) * np.sqrt(1 - x * x - y * y), 0, 1)).max(initial=0.0))


def _yaw(q: np.ndarray) -> float:
    x, y, z, w = q[3:7]
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _feet(model: BipedModel, q: np.ndarray) -> np.ndarray:
    """The mid-point of the feet at each configuration of q (n x 13): n x 3."""
    frames = [model.foot_frame[side] for side in SIDES]
    return model.frame_poses(frames, model.configurations(q))[:, :, :3, 3].mean(axis=0)


def _held(robot: RobotDescription, yaw: float, frequency: float) -> tuple[BipedModel, Hold, np.ndarray]:
    """The model, the stiff hold of the straight legs and level torso, and the pose at `yaw` on the ground."""
    model = BipedModel(robot)
    joints = np.zeros(model.n_actuated)  # legs straight
    return model, Hold.stiff(model, joints, frequency), standing_pose(model, joints, yaw)


def _gates(model: BipedModel, trajectory: Trajectory) -> list[str]:
    failed = trajectory_gates(model, trajectory)
    if (tilt := _tilt(trajectory)) > TIPPED:
        failed.append(f"the torso tilted {math.degrees(tilt):.1f} deg: the hold lost it")
    return failed


def slide(case: Case, robot: RobotDescription, p: SlideParams) -> dict[str, Any]:
    along, left = _unit(p.heading)
    yaw = math.radians(p.heading - p.across)
    g = STANDARD_GRAVITY
    world = World(ground_friction=p.friction)
    model, hold, q0 = _held(robot, yaw, p.hold_frequency)
    trailing_load = float(sliding_foot_loads(model, hold, q0, p.friction, along).min())
    if trailing_load < 0.0:
        why = f"the slide lifts a foot ({trailing_load:.3f} of the weight in the held block's statics): the block would slide on the other"
        return {"trailing_load": trailing_load, **without_premise(why)}
    engine = open_backend(case, robot, world)
    try:
        settled = step_held(engine, hold, q0, np.zeros(model.nv), p.settle, case.dt, p.sample_period)
        q, v = settled.q[-1], np.zeros(model.nv)
        v[:3] = rotation_from_xyzw(q[3:7]).T @ (p.speed * along)  # the base's linear velocity is in its own frame
        duration = 1.5 * p.speed / (p.friction * g) + 0.05
        trajectory = step_held(engine, hold, q, v, duration, case.dt, p.sample_period)
    finally:
        engine.close()
    failed = _gates(model, trajectory)
    com, velocity = _com(model, trajectory)
    t, speed = trajectory.t, velocity @ along
    slowed = np.flatnonzero(speed < STOPPED * p.speed)
    end = int(slowed[0]) if len(slowed) else len(t) - 1
    start = int(np.searchsorted(t, START))
    if end - start < 3:
        failed.append("no sliding window: the robot stopped within the slide's first milliseconds")
        end = start + 3
    change, span = velocity[end] - velocity[start], t[end] - t[start]
    friction = np.array([change @ along, change @ left])
    normal_impulse = change[2] + g * span  # per unit mass: what the ground gave the block upwards
    stops = np.flatnonzero(speed <= 0.0)
    stop = int(stops[0]) if len(stops) else None
    distance = p.speed**2 / (2 * p.friction * g)
    travelled = (com[stop] - com[0]) if stop is not None else np.full(3, np.nan)
    # The drift of the feet: the centre of mass also shifts across them as the hold gives under the
    # friction's roll moment, which is not the contact's doing.
    feet = _feet(model, trajectory.q[[0, stop]]) if stop is not None else np.full((2, 3), np.nan)
    assert trajectory.probes is not None
    normal = trajectory.probes[start : end + 1, :2].sum(axis=1) / (model.mass * g)
    values = {
        "trailing_load": trailing_load,
        "deceleration_ratio": float(np.hypot(*friction) / normal_impulse / p.friction),
        "stopping_ratio": float(travelled @ along / distance),
        "direction_error": math.degrees(math.atan2(-friction[1], -friction[0])),
        "lateral_drift": float((feet[1] - feet[0]) @ left),
        "drift_ratio": float((feet[1] - feet[0]) @ left / distance),
        "normal_ratio": float(normal.mean()),
        "normal_spread": float(np.sqrt(np.mean((normal - 1.0) ** 2))),
        "yaw_change": math.degrees(math.remainder(_yaw(trajectory.q[end]) - _yaw(trajectory.q[0]), 2 * math.pi)),
        "real_time_factor": trajectory.real_time_factor,
    }
    notes = [] if stop is not None else [f"it had not stopped after {trajectory.duration:.2f} s"]
    return {**values, **verdict(values, (DECELERATION, STOPPING, DIRECTION, DRIFT, HEADING, NORMAL, NORMAL_SPREAD), failed, notes)}


@dataclass(frozen=True)
class InclineParams:
    friction: float
    tilt: float  # [deg] of gravity from the vertical: the slope
    heading: float  # [deg] downhill, in the world
    duration: float  # [s] of the measure, after the settle
    settle: float  # [s] of the hold and the contact taking the tilted load up, left out
    hold_frequency: float  # [rad/s]
    sample_period: float  # [s]


def incline(case: Case, robot: RobotDescription, p: InclineParams) -> dict[str, Any]:
    """Stick when the slope is below atan(mu) (creep), slip at the exact acceleration above it."""
    downhill, left = _unit(p.heading)
    world = World(ground_friction=p.friction, gravity_tilt=math.radians(p.tilt), gravity_tilt_heading=math.radians(p.heading))
    model, hold, q0 = _held(robot, math.radians(p.heading), p.hold_frequency)
    engine = open_backend(case, robot, world)
    try:
        trajectory = step_held(engine, hold, q0, np.zeros(model.nv), p.settle + p.duration, case.dt, p.sample_period)
    finally:
        engine.close()
    failed = _gates(model, trajectory)
    _, velocity = _com(model, trajectory)
    t = trajectory.t
    after = t >= p.settle - 1e-12
    theta, g = math.radians(p.tilt), STANDARD_GRAVITY
    acceleration = float(np.polyfit(t[after], velocity[after] @ downhill, 1)[0])
    expected = g * (math.sin(theta) - p.friction * math.cos(theta))
    feet = _feet(model, trajectory.q[after][[0, -1]])  # start, end
    assert trajectory.probes is not None
    values = {
        "creep_speed": float(max((feet[1] - feet[0]) @ downhill, 0.0) / p.duration) if expected <= 0 else math.nan,
        "acceleration_ratio": acceleration / expected if expected > 0 else math.nan,
        "friction_ratio": (g * math.sin(theta) - acceleration) / (g * math.cos(theta)) / p.friction,
        "lateral_drift": float((feet[1] - feet[0]) @ left),
        "normal_ratio": float(trajectory.probes[after, :2].sum(axis=1).mean() / (model.mass * g * math.cos(theta))),
        "real_time_factor": trajectory.real_time_factor,
    }
    bands = (CREEP, INCLINE_NORMAL) if expected <= 0 else (SLIP_FRICTION, INCLINE_NORMAL)
    return {**values, **verdict(values, bands, failed)}
