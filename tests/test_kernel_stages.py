"""Each stage of the compiled tick against its Python specification on random inputs (the model's
kinematics, gait, planner, tasks, WBOS), beside the whole tick of tests/test_kernel.py: a stage
that disagrees is named here, not found as a torque 1e-9 off."""

from __future__ import annotations

import numpy as np
import pytest

import wbos_kernel  # built by `make venv`, which `make test` runs first: missing, these tests fail
from core_controller.compiled import to_kernel
from core_controller.controller import ControllerParams, WalkingController
from core_controller.gait import PROFILES, GaitState, SwingParams, SwingProfile, swing_reference
from core_controller.planner import REACH_ORIGINS, PlannerParams, ReachOrigin, StrideVelocity, foot_target, reach_origin
from core_controller.robot import ACTUATED_JOINTS, SIDES, foot_link
from core_controller.tasks import Gains, Reference
from core_controller.wbos import contact_force, guarded_torques, project_contact

from .conftest import random_state
from .test_wbos import N_ACTUATED, walking_tasks

# Relative to the largest value compared. The closed forms (gait, planner) differ only by rounding
# (x**3 against x*x*x, NumPy against Eigen); kinematics and tasks by Pinocchio's call paths (Python
# computeAllTerms, C++ only the passes a tick needs); WBOS by LAPACK's solves against Eigen's.
CLOSED_FORM = 1e-13
KINEMATICS = 1e-12
WBOS = 1e-10


def assert_close(actual, expected, tolerance: float, name: str = "") -> None:
    expected = np.asarray(expected, float)
    np.testing.assert_allclose(actual, expected, rtol=tolerance, atol=tolerance * max(1.0, np.abs(expected).max()), err_msg=name)


@pytest.fixture(scope="module")
def kernel_model(model):
    desc = model.description
    return wbos_kernel.BipedModel(desc.to_urdf(), list(ACTUATED_JOINTS), [foot_link(side) for side in SIDES], "torso")


def test_kinematics(model, kernel_model):
    rng = np.random.default_rng(21)
    for _ in range(100):
        q, v = random_state(model.description, rng)
        kin, twin = model.kinematics(*model.to_pinocchio(q, v)), kernel_model.kinematics(q, v)
        for name in ("A_inv", "nle", "torso_rotation", "torso_position"):
            assert_close(twin[name], getattr(kin, name), KINEMATICS, name)
        points = {"com": (kin.com, twin["com"]), "torso_angular": (kin.torso_angular, twin["torso_angular"])}
        points |= {side: (kin.feet[side], twin["feet"][i]) for i, side in enumerate(SIDES)}
        for point, (ours, theirs) in points.items():
            for field in ("vel", "J", "dJv") if point == "torso_angular" else ("pos", "vel", "J", "dJv"):
                assert_close(theirs[field], getattr(ours, field), KINEMATICS, f"{point}.{field}")


def random_swing(rng: np.random.Generator, profile: SwingProfile) -> SwingParams:
    return SwingParams(
        height=rng.uniform(0.05, 0.4),
        omega=rng.uniform(15.0, 40.0),
        touchdown_depth=rng.uniform(0.0, 0.2),
        velocity_feedforward=bool(rng.integers(2)),
        step_down_speed=rng.choice([0.0, rng.uniform(0.1, 0.5)]),
        step_down_after=rng.uniform(0.0, 0.3),
        step_delay=rng.uniform(0.0, 0.05),
        profile=profile,
        apex_fraction=rng.uniform(0.1, 0.5),
        max_acceleration=rng.uniform(20.0, 100.0),
        touchdown_speed=rng.uniform(0.0, 0.6),
    )


@pytest.mark.parametrize("profile", PROFILES)
def test_gait_swing_reference(profile):
    rng = np.random.default_rng(22)
    for _ in range(500):
        p = random_swing(rng, profile)
        t, liftoff, target = rng.uniform(0.0, 0.5), rng.normal(scale=0.3, size=3), rng.normal(scale=0.3, size=2)
        ref, (pos, vel, acc) = swing_reference(t, liftoff, target, p), wbos_kernel.swing_reference(t, liftoff, target, to_kernel(p))
        assert_close(pos, ref.pos, CLOSED_FORM, "pos")
        assert_close(vel, ref.vel, CLOSED_FORM, "vel")
        assert_close(acc, ref.acc, CLOSED_FORM, "acc")


def test_gait_switches_stance_on_touchdown_after_the_minimum_swing():
    rng = np.random.default_rng(23)
    p = SwingParams(min_swing_time=0.05)
    ours, theirs = GaitState(stance="left"), wbos_kernel.GaitState()
    theirs.stance = SIDES.index("left")
    t, switches = 0.0, 0
    for _ in range(1000):
        t += rng.uniform(0.0, 0.03)
        touching = bool(rng.integers(2))
        feet = {side: rng.normal(size=3) for side in SIDES}
        switched = ours.update(t, touching, feet, p)
        assert theirs.update(t, touching, feet["left"], feet["right"], to_kernel(p)) == switched
        assert SIDES[theirs.stance] == ours.stance
        assert theirs.liftoff_time == ours.liftoff_time
        np.testing.assert_array_equal(theirs.liftoff_pos, ours.liftoff_pos)
        switches += switched
    assert 100 < switches < 500  # both early touchdowns (ignored) and switches


def random_planner(rng: np.random.Generator, origin: ReachOrigin) -> PlannerParams:
    gains = rng.choice([0.0, rng.uniform(0.05, 0.3)], size=2)
    return PlannerParams(
        step_width=rng.uniform(0.0, 0.15),
        max_reach=rng.uniform(0.88, 1.1),
        min_vertical_acceleration=rng.uniform(-0.95, -0.5),
        velocity_gain=gains[0],
        desired_velocity=tuple(rng.normal(scale=0.3, size=2)),
        position_gain=gains[1] or 0.1,
        commanded_velocity=tuple(rng.normal(scale=0.3, size=2)),
        reach_origin=origin,
    )


@pytest.mark.parametrize("origin", REACH_ORIGINS)
def test_planner_foot_target(origin):
    rng = np.random.default_rng(24)
    clamped = 0
    for _ in range(500):
        p = random_planner(rng, origin)
        twin = to_kernel(p)
        torso = rng.normal(scale=0.1, size=3) + [0.0, 0.0, 0.9]
        rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        side, hip_width = rng.choice([-1.0, 1.0]), rng.uniform(0.1, 0.3)
        centre = reach_origin(torso, rotation, side, hip_width, p)
        assert_close(wbos_kernel.reach_origin(torso, rotation, side, hip_width, twin), centre, CLOSED_FORM, "reach_origin")
        args = (
            rng.normal(scale=0.3, size=2),
            rng.normal(scale=1.0, size=2),
            rng.normal(scale=0.5, size=2),
            rng.normal(scale=0.3, size=2),
            rng.uniform(0.6, 1.1),
            rng.uniform(-15.0, 15.0),
            side,
            rng.uniform(-np.pi, np.pi),
            centre,
            rng.normal(scale=0.02, size=3),
        )
        target = foot_target(*args, p)
        assert_close(wbos_kernel.foot_target(*args, twin), target, CLOSED_FORM, "target")
        radius = np.sqrt(max(p.max_reach**2 - (centre[2] - args[9][2]) ** 2, 0.0))
        clamped += np.hypot(*(target - centre[:2])) > radius - 1e-9
    assert 100 < clamped < 400  # targets inside the reachable disc and clamped to it


def test_planner_stride_velocity():
    rng = np.random.default_rng(25)
    ours, theirs = StrideVelocity(), wbos_kernel.StrideVelocity()
    t = 0.0
    for _ in range(50):
        t += rng.uniform(0.1, 0.3)
        com = rng.normal(scale=0.2, size=2)
        ours.touchdown(t, com)
        theirs.touchdown(t, com)
        assert_close(np.array(theirs.value), ours.value, CLOSED_FORM, "stride velocity")
    assert np.abs(ours.value).max() > 0


def test_tasks(model, kernel_model):
    rng = np.random.default_rng(26)
    for _ in range(100):
        gains = [Gains(*rng.uniform(0.0, 2000.0, size=2)) for _ in range(3)]
        params = ControllerParams(com_height=rng.uniform(0.7, 1.0), com_gains=gains[0], posture_gains=gains[1], swing_gains=gains[2])
        python = WalkingController(model, params)
        q, v = random_state(model.description, rng)
        swing = SIDES[rng.integers(2)]
        ref = Reference(*rng.normal(scale=0.3, size=(3, 3)))
        tasks = python.tasks(model.kinematics(*model.to_pinocchio(q, v)), swing, ref)
        J, dJv, u = wbos_kernel.walking_tasks(kernel_model, q, v, SIDES.index(swing), ref.pos, ref.vel, ref.acc, to_kernel(params))
        assert_close(J, tasks.J, KINEMATICS, "J")
        assert_close(dJv, tasks.dJv, KINEMATICS, "dJv")
        assert_close(u, tasks.u, KINEMATICS, "u")


@pytest.mark.parametrize("floor", [None, 50.0, 250.0, 300.0])  # off, the default, near and above the robot's weight (285 N)
def test_wbos_torques_and_force(model, floor):
    rng = np.random.default_rng(27)
    guarded = 0
    for _ in range(100):
        q, v = random_state(model.description, rng)
        kin = model.kinematics(*model.to_pinocchio(q, v))
        stance = SIDES[rng.integers(2)]
        swing = SIDES[1 - SIDES.index(stance)]
        J, dJv = walking_tasks(kin, swing)
        u = rng.normal(scale=20.0, size=N_ACTUATED)
        foot = kin.feet[stance]
        c = project_contact(kin.A_inv, foot.J)
        tau, s = guarded_torques(c, kin.nle, foot.dJv, J, dJv, u, N_ACTUATED, floor)
        tau_twin, s_twin = wbos_kernel.guarded_torques(kin.A_inv, kin.nle, foot.J, foot.dJv, J, dJv, u, floor)
        assert_close(tau_twin, tau, WBOS, "tau")
        assert s_twin == pytest.approx(s, rel=WBOS, abs=WBOS)
        assert_close(
            wbos_kernel.contact_force(kin.A_inv, kin.nle, foot.J, foot.dJv, tau), contact_force(c, kin.nle, foot.dJv, tau), WBOS, "force"
        )
        guarded += s < 1
    assert guarded == 0 if floor is None else guarded > 10
