"""Holding the robot for the accuracy cases (docs/design.md §9): its joints at given angles and
its torso level, by a PD computed from the state at every engine step, the same law on every
engine. The torso is held by an external pure couple, two opposite forces of equal size on
the torso, so that nothing but gravity and the contact acts on the robot's centre of mass; the
couple acts about horizontal axes only, so the robot's yaw is its own.

The stiff hold's gains are the inverse inertia of the held coordinates (the torso's roll and pitch,
the joints), computed once at the held pose with the robot in the air: every held coordinate then
answers as a damped oscillator of one natural frequency, the legs and the torso alike, so that the
robot moves as one block while nothing held is stiffer than the coarsest step can integrate."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from backends import Backend
from backends.coordinates import rotation_from_xyzw
from core_controller.dynamics import BipedModel
from core_controller.robot import SIDES

from .stepping import Probe, Trajectory, step_open_loop

UP = np.array([0.0, 0.0, 1.0])
LEVEL_ROWS = (3, 4)  # the base's roll and pitch rates in Pinocchio's v (its LOCAL frame: the heading frame when level)


def couple_forces(torque: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For a couple about a horizontal axis (`torque`'s z ignored): a horizontal force F and the
    vertical unit lever d such that F at +d/2 and -F at -d/2 make it, d x F = torque; the two
    forces sum to zero exactly."""
    return np.array([torque[1], -torque[0], 0.0]), UP


def apply_couple(engine: Backend, rotation: np.ndarray, torque: np.ndarray) -> None:
    """`torque` [N m, world frame, horizontal] on the torso, whose orientation is `rotation`, for
    the next step, as two opposite forces."""
    force, lever = couple_forces(torque)
    local = rotation.T @ (lever / 2)  # the lever's ends in the torso's frame, about its origin
    engine.apply_force(engine.robot.torso_link, force, local)
    engine.apply_force(engine.robot.torso_link, -force, -local)


@dataclass(frozen=True)
class Hold:
    """A PD on the held coordinates: the torso's roll and pitch in its heading frame, then the joint
    angles; `stiffness` and `damping` are square over them."""

    target: np.ndarray  # joint angles, ACTUATED_JOINTS order
    stiffness: np.ndarray  # [N m/rad]
    damping: np.ndarray  # [N m s/rad]

    @classmethod
    def stiff(cls, model: BipedModel, target: np.ndarray, frequency: float, damping_ratio: float = 1.0) -> Hold:
        """Gains of natural frequency `frequency` [rad/s] for every held coordinate of the robot in
        the air at the held pose (its inverse inertia there, a full matrix)."""
        q = np.zeros(7 + len(target))
        q[6], q[7:] = 1.0, target
        q_pin, _ = model.to_pinocchio(q, np.zeros(model.nv))
        inverse_mass = pin.computeMinverse(model.model, model.model.createData(), q_pin)
        inverse_mass = np.triu(inverse_mass) + np.triu(inverse_mass, 1).T  # Pinocchio fills the upper triangle
        rows = [*LEVEL_ROWS, *model.v_index]
        inertia = np.linalg.inv(inverse_mass[np.ix_(rows, rows)])
        return cls(target, frequency**2 * inertia, 2 * damping_ratio * frequency * inertia)

    def efforts(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """From state (q, v): the couple [N m, world frame] and the joint torques for the next step."""
        error, rate = self.target - q[7:], v[6:]
        R = rotation_from_xyzw(q[3:7])
        # The heading frame's axes (c, s): the torso's x axis on the ground. In it, the tilt
        # z_torso x z_world = (R[1, 2], -R[0, 2], 0) and the torso's spin, horizontal parts.
        norm = math.hypot(R[0, 0], R[1, 0])
        c, s = R[0, 0] / norm, R[1, 0] / norm
        tilt_x, tilt_y = R[1, 2], -R[0, 2]
        spin = R @ v[3:6]
        held = self.stiffness @ np.array([c * tilt_x + s * tilt_y, c * tilt_y - s * tilt_x, *error]) - self.damping @ np.array(
            [c * spin[0] + s * spin[1], c * spin[1] - s * spin[0], *rate]
        )
        return np.array([c * held[0] - s * held[1], s * held[0] + c * held[1], 0.0]), held[2:]

    def act(self, engine: Backend, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Applies the couple for the next step and returns the joint torques for it."""
        couple, torques = self.efforts(q, v)
        apply_couple(engine, rotation_from_xyzw(q[3:7]), couple)
        return torques


def contact_probe(engine: Backend) -> Probe:
    """Per sample: each foot's normal force [N] (left, right), then the feet's total contact force
    [N, world frame], as the engine reports them for its last step."""

    def probe() -> np.ndarray:
        feet = engine.contacts()
        total = sum((feet[side].force for side in SIDES), np.zeros(3))
        return np.array([*(feet[side].normal_force for side in SIDES), *total])

    return probe


def step_held(engine: Backend, hold: Hold, q0: np.ndarray, v0: np.ndarray, duration: float, dt: float, sample_period: float) -> Trajectory:
    """`step_open_loop` under the hold, the contact forces sampled with the state."""
    return step_open_loop(engine, q0, v0, duration, dt, sample_period, lambda t, q, v: hold.act(engine, q, v), contact_probe(engine))


def standing_pose(model: BipedModel, joints: np.ndarray, yaw: float = 0.0, height: float = 0.0) -> np.ndarray:
    """The torso level at `yaw` [rad], the joints at `joints`, the lower foot's sphere `height` [m]
    above the ground."""
    q = np.zeros(7 + len(joints))
    q[5], q[6], q[7:] = math.sin(yaw / 2), math.cos(yaw / 2), joints
    frames = [model.foot_frame[side] for side in SIDES]
    lowest = float(model.frame_poses(frames, model.configurations(q[None, :]))[:, 0, 2, 3].min())
    q[2] = height + model.description.foot_radius - lowest
    return q
