"""The hold of the known-answer cases (experiments/accuracy/holding.py): its couple is a pure torque
on every engine, it levels the torso without touching the yaw, and its stiff gains make every held
coordinate of the robot in the air a damped oscillator of the one frequency asked for."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from backends import ENGINES, World, backend_class
from backends.coordinates import rotation_from_xyzw
from core_controller.dynamics import BipedModel
from core_controller.robot import ACTUATED_JOINTS
from experiments.accuracy.holding import Hold, apply_couple, couple_forces, standing_pose


def test_the_couples_forces_sum_to_nothing_and_turn_as_asked() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        torque = np.array([*rng.normal(scale=50.0, size=2), 0.0])
        force, lever = couple_forces(torque)
        np.testing.assert_array_equal(force + -force, np.zeros(3))
        np.testing.assert_allclose(np.cross(lever / 2, force) + np.cross(-lever / 2, -force), torque, atol=1e-12)


def momenta(model: BipedModel, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear momentum and angular momentum about the CoM, world frame."""
    q_pin, v_pin = model.to_pinocchio(q, v)
    h = pin.computeCentroidalMomentum(model.model, model.model.createData(), q_pin, v_pin)
    return h.linear.copy(), h.angular.copy()


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_the_couple_changes_angular_momentum_only(engine: str, model: BipedModel) -> None:
    """The robot at rest in zero gravity, its joints held by a PD of their own, a constant couple on its torso for 50
    steps: its angular momentum grows by the couple's impulse, its linear momentum stays nothing
    (one of the two forces alone would give it 50 N x 50 ms = 2.5 kg m/s; what is left is the
    integration of a turning body)."""
    dt, steps, torque = 0.001, 50, np.array([30.0, -40.0, 0.0])
    backend = backend_class(engine)(model.description, World(gravity=0.0), dt)
    joints = np.zeros(len(ACTUATED_JOINTS))
    backend.set_state(standing_pose(model, joints, height=2.0), np.zeros(model.nv))
    for _ in range(steps):
        q, v = backend.state()
        apply_couple(backend, rotation_from_xyzw(q[3:7]), torque)
        backend.step(800.0 * (joints - q[7:]) - 40.0 * v[6:])
    linear, angular = momenta(model, *backend.state())
    assert np.linalg.norm(linear) < 0.01
    np.testing.assert_allclose(angular, torque * steps * dt, atol=0.01 * float(np.linalg.norm(torque)) * steps * dt)
    backend.close()


def test_the_couple_levels_the_torso_and_leaves_its_yaw(model: BipedModel) -> None:
    hold = Hold.stiff(model, np.zeros(len(ACTUATED_JOINTS)), 150.0)
    q = standing_pose(model, hold.target, yaw=0.7)
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.05, -0.03, 0.7)).coeffs()  # rolled left, pitched up
    v = np.zeros(model.nv)
    couple, torques = hold.efforts(q, v)
    R = rotation_from_xyzw(q[3:7])
    assert couple[2] == 0.0
    tilt = np.cross(R[:, 2], [0.0, 0.0, 1.0])  # the rotation that levels it
    assert couple @ tilt > 0.9 * np.linalg.norm(couple) * np.linalg.norm(tilt)
    v[5] = 3.0  # spinning about its own vertical: no couple for it
    spun, _ = hold.efforts(standing_pose(model, hold.target, yaw=0.7), v)
    np.testing.assert_allclose(spun, np.zeros(3), atol=1e-9)


def test_every_held_coordinate_rings_at_the_hold_frequency(model: BipedModel) -> None:
    """In the air, no gravity: displaced by e and at rest, the held coordinates (the torso's roll and
    pitch, the joints) accelerate at -frequency^2 e, each on its own, whatever the coupling of the
    legs and the torso through the floating base."""
    frequency = 150.0
    target = np.zeros(len(ACTUATED_JOINTS))
    hold = Hold.stiff(model, target, frequency)
    rng = np.random.default_rng(4)
    free = pin.Model(model.model)
    free.gravity.linear[:] = 0.0
    data = free.createData()
    for _ in range(5):
        q = standing_pose(model, target + rng.normal(scale=0.01, size=len(target)), height=2.0)
        roll, pitch = rng.normal(scale=0.01, size=2)
        q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(roll, pitch, 0.0)).coeffs()
        couple, torques = hold.efforts(q, np.zeros(model.nv))
        q_pin, _ = model.to_pinocchio(q, np.zeros(model.nv))
        tau = np.zeros(model.nv)
        tau[3:6] = rotation_from_xyzw(q[3:7]).T @ couple  # a couple on the torso: the base's angular generalized force
        tau[model.v_index] = torques
        acceleration = pin.aba(free, data, q_pin, np.zeros(model.nv), tau)
        R = rotation_from_xyzw(q[3:7])
        tilt = np.cross(R[:, 2], [0.0, 0.0, 1.0])[:2]  # what the hold levels, small: minus the roll and pitch
        spin_rate = (R @ acceleration[3:6])[:2]
        expected = frequency**2 * np.concatenate([tilt, target - q[7:]])
        # to the change of the inertia between the held pose, where the gains are computed, and this one
        np.testing.assert_allclose(np.concatenate([spin_rate, acceleration[model.v_index]]), expected, atol=0.02 * np.abs(expected).max())
