"""Drop and rest (docs/design.md §9): the robot held as one block, legs straight, by the stiff hold
of the known-answer cases (holding.py: its joints by a PD, its torso level by a pure couple),
dropped from a few centimetres onto flat ground. Two point feet cannot hold a body up against
tipping about the line between them, and a robot whose weight is not over that line, or a small one
that tips fast, falls over whatever holds its joints; the couple holds it, and being pure, leaves
the centre of mass to gravity and the contact (the gate checks that it did not tip). Peak and
resting penetration, rest jitter and bounce, sampled at every step.

The peak penetration mixes two things: how far the fall overshoots the ground within the step that
crosses it, before any contact can act (semi-implicit Euler's free step from the last state above
the ground, the integrator of every engine's default), and how far the contact then lets the feet
sink. `contact_sink`, the peak minus that overshoot, is the contact's part alone: positive, a soft
contact yielding; zero, a contact that acts from the step after the crossing and holds the depth
it finds; negative, a contact that caught the feet within the crossing step (the gap term of a
velocity-level rigid contact, or a contact margin). At rest each foot's normal force is
statically determinate (the CoM's place along the feet's line): the engine's reports against it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from backends import World
from core_controller.dynamics import BipedModel
from core_controller.robot import ACTUATED_JOINTS, SIDES, STANDARD_GRAVITY, RobotDescription

from .holding import Hold, standing_pose, step_held
from .stepping import Case, open_backend, trajectory_gates

TIPPED = 0.001  # [m] of CoM travel along x: beyond it the robot is no longer resting on the symmetric equilibrium


@dataclass(frozen=True)
class DropParams:
    height: float  # [m] of the feet above the ground at the start
    duration: float  # [s]
    rest_window: float  # [s] at the end over which rest is measured
    hold_frequency: float  # [rad/s] of the hold (Hold.stiff)


def _left_share(model: BipedModel, q: np.ndarray, com: np.ndarray) -> float:
    """The left foot's share of the weight by statics: the CoM's place between the feet's
    contacts along the line through them, on the ground."""
    left, right = model.frame_poses([model.foot_frame[side] for side in SIDES], model.configurations(q[None, :]))[:, 0, :2, 3]
    across = left - right
    return float((com[:2] - right) @ across / (across @ across))


def drop_and_rest(case: Case, robot: RobotDescription, p: DropParams) -> dict[str, Any]:
    model = BipedModel(robot)
    q0 = standing_pose(model, np.zeros(model.n_actuated), height=p.height)  # level torso, legs straight down
    hold = Hold.stiff(model, q0[7:], p.hold_frequency)
    engine = open_backend(case, robot, World())
    try:
        trajectory = step_held(engine, hold, q0, np.zeros(6 + len(ACTUATED_JOINTS)), p.duration, case.dt, case.dt)
    finally:
        engine.close()
    feet = model.frame_poses([model.foot_frame[side] for side in SIDES], model.configurations(trajectory.q))[:, :, 2, 3]  # sides x samples
    gap = feet.min(axis=0) - robot.foot_radius  # the lower foot's
    com, com_velocity = (np.array(parts) for parts in zip(*(model.com_state(q, v) for q, v in zip(trajectory.q, trajectory.v))))
    speed = np.linalg.norm(com_velocity, axis=1)  # the rest's jitter
    rest = trajectory.t >= trajectory.t[-1] - p.rest_window
    landed = int(np.argmax(gap <= 0.0)) if (gap <= 0.0).any() else None
    failed = trajectory_gates(model, trajectory)
    if landed is None:
        failed.append("the feet never reached the ground")
    if (travel := float(np.abs(com[:, 0] - com[0, 0]).max())) > TIPPED:
        failed.append(f"the robot tipped ({travel * 1e3:.1f} mm along x): not at rest")
    after = slice(landed, None) if landed is not None else slice(0, 0)
    peak = float(np.maximum(-gap[after], 0.0).max(initial=0.0))
    overshoot = math.nan
    if landed is not None and landed > 0:  # the free step from the last sample above the ground
        overshoot = float(max(-(gap[landed - 1] + case.dt * (com_velocity[landed - 1, 2] - STANDARD_GRAVITY * case.dt)), 0.0))
    assert trajectory.probes is not None
    weight = model.mass * STANDARD_GRAVITY
    reported = trajectory.probes[rest, :2].mean(axis=0)  # left, right
    left_share = float(np.mean([_left_share(model, q, c) for q, c in zip(trajectory.q[rest], com[rest])]))
    return {
        "peak_penetration": peak,
        "landing_overshoot": overshoot,
        "contact_sink": peak - overshoot,
        "rest_penetration": float(np.maximum(-gap[rest], 0.0).mean()),
        "rest_jitter": float(np.sqrt(np.mean(speed[rest] ** 2))),
        "bounce": float(np.maximum(gap[after], 0.0).max(initial=0.0)),
        "rest_force_ratio": float(reported.sum() / weight),
        "rest_split_error": float(np.abs(reported - weight * np.array([left_share, 1.0 - left_share])).max() / weight),
        "real_time_factor": trajectory.real_time_factor,
        "valid": not failed,
        "invalid_reasons": "; ".join(failed) or None,
    }
