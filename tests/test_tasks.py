"""Every task's Jacobian and drift against finite differences of its own coordinates, and the
signs of its error: moving along J v must shrink the error of a reference ahead of it."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from core_controller.robot import ACTUATED_JOINTS
from core_controller.tasks import ComHeightTask, FootPositionTask, Gains, Reference, TaskStack, TorsoTiltTask

GAINS = Gains(400.0, 40.0)
TASKS = {
    "com_z": ComHeightTask(GAINS),
    "torso_tilt": TorsoTiltTask(GAINS),
    "left_foot": FootPositionTask(GAINS, "left"),
    "right_foot": FootPositionTask(GAINS, "right"),
}
H = 1e-7


def zero_reference(task) -> Reference:
    return Reference(np.zeros(task.dim), np.zeros(task.dim), np.zeros(task.dim))


def near_upright_states(model, count: int, seed: int):
    """Pinocchio-order states with the torso tilted at most ~0.1 rad (the tilt error is the tilt's
    rotation vector, whose rate is the angular velocity only near upright)."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = pin.neutral(model.model)
        q[:3] = rng.normal(scale=0.1, size=3) + [0.0, 0.0, 0.9]
        q[3:7] = pin.Quaternion(pin.exp3(np.array([*rng.normal(scale=0.05, size=2), rng.normal()]))).coeffs()
        q[7:] = rng.uniform(-0.5, 0.5, len(ACTUATED_JOINTS))
        yield q, rng.normal(size=model.nv)


@pytest.mark.parametrize("name", TASKS)
def test_task_jacobian_is_the_rate_of_its_error(model, name):
    """e(q + v h) - e(q) = -J v h for a fixed reference: the error's sign and the Jacobian agree."""
    task = TASKS[name]
    for q, v in near_upright_states(model, 10, seed=sum(map(ord, name))):
        if name == "torso_tilt":
            v[5] = 0.0  # a yaw rate turns the tilt error about z, at a rate of the tilt's order: not J's part
        kin = model.kinematics(q, v)
        J, _ = task.jacobian(kin)
        e0, edot = task.error(kin, zero_reference(task))
        J, e0, edot = J.copy(), e0.copy(), edot.copy()
        e1, _ = task.error(model.kinematics(pin.integrate(model.model, q, v * H), v), zero_reference(task))
        tilt_scale = 1e-2 if name == "torso_tilt" else 1e-5  # the rotation vector's rate is w up to O(tilt^2)
        np.testing.assert_allclose((e1 - e0) / H, -J @ v, rtol=tilt_scale, atol=tilt_scale * max(1.0, np.abs(J @ v).max()))
        np.testing.assert_allclose(edot, -J @ v, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", TASKS)
def test_task_drift_is_the_rate_of_J_v_at_zero_acceleration(model, name):
    task = TASKS[name]
    for q, v in near_upright_states(model, 10, seed=1 + sum(map(ord, name))):
        J, dJv = (a.copy() for a in task.jacobian(model.kinematics(q, v)))
        later, _ = task.jacobian(model.kinematics(pin.integrate(model.model, q, v * H), v))
        np.testing.assert_allclose((later @ v - J @ v) / H, dJv, rtol=1e-4, atol=1e-4 * max(1.0, np.abs(dJv).max()))


def test_a_reference_ahead_gives_a_command_towards_it(model):
    """A reference above the CoM and ahead of the foot commands accelerations towards them."""
    q, v = next(near_upright_states(model, 1, seed=3))
    kin = model.kinematics(q, np.zeros(model.nv))
    com = TASKS["com_z"]
    assert com.command(kin, Reference(kin.com.pos[2:] + 0.01, np.zeros(1), np.zeros(1)))[0] == pytest.approx(GAINS.kp * 0.01)
    foot = TASKS["left_foot"]
    u = foot.command(kin, Reference(kin.feet["left"].pos + [0.0, 0.0, -0.02], np.zeros(3), np.zeros(3)))
    np.testing.assert_allclose(u, [0.0, 0.0, -GAINS.kp * 0.02], atol=1e-9)


def test_stack_puts_each_task_in_its_rows(model):
    q, v = next(near_upright_states(model, 1, seed=4))
    kin = model.kinematics(q, v)
    order = [TASKS["com_z"], TASKS["torso_tilt"], TASKS["right_foot"]]
    stack = TaskStack.zeros(6, model.nv).fill(kin, [(t, zero_reference(t)) for t in order])
    row = 0
    for task in order:
        J, dJv = task.jacobian(kin)
        np.testing.assert_array_equal(stack.J[row : row + task.dim], J)
        np.testing.assert_array_equal(stack.dJv[row : row + task.dim], dJv)
        np.testing.assert_array_equal(stack.u[row : row + task.dim], task.command(kin, zero_reference(task)))
        row += task.dim
