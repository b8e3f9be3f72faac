"""What every engine adapter must do, checked the same way for each (a new adapter joins ENGINES
and must pass this file unchanged), on every robot (a new robot joins ROBOTS and must too): each
figure is the paper biped's, scaled to the robot as its profile scales it (core_controller.profile)."""

from __future__ import annotations

import tempfile

import numpy as np
import pinocchio as pin
import pytest

from backends import ENGINES, Box, World, backend_class
from backends.base import Backend
from backends.coordinates import rotate_into_base, rotation_from_xyzw
from backends.introspection import Introspection, introspection
from core_controller.dynamics import BipedModel
from core_controller.profile import Scale, controller_params, scale
from core_controller.robot import ACTUATED_JOINTS, SIDES, BipedDescription, RobotDescription
from core_controller.robots import ROBOTS
from experiments.accuracy.replay import determinism, state_contract

from .conftest import random_state


@pytest.fixture(params=sorted(ENGINES))
def engine(request) -> str:
    return request.param


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request) -> RobotDescription:
    return ROBOTS[request.param]()


@pytest.fixture(scope="module")
def model(robot: RobotDescription) -> BipedModel:
    return BipedModel(robot)


@pytest.fixture(scope="module")
def scaled(robot: RobotDescription) -> Scale:
    return scale(robot)


def standing(model: BipedModel) -> np.ndarray:
    return model.standing_configuration(controller_params(type(model.description)).com_height)


def make(engine: str, robot: RobotDescription, world: World = World(), dt: float = 0.001) -> Backend:
    return backend_class(engine)(robot, world, dt)


def inspected(engine: str, robot: RobotDescription) -> tuple[Backend, Introspection]:
    """An adapter and, the same object, its engine's own model."""
    backend = make(engine, robot)
    return backend, introspection(backend)


def pinocchio_order(model):
    """Index arrays that put Pinocchio's v (and M) in the contract's order (joints by name)."""
    return np.concatenate([np.arange(6), model.v_index])


def same_rotation(qa: np.ndarray, qb: np.ndarray) -> bool:
    return abs(abs(float(np.dot(qa, qb))) - 1.0) < 1e-9


def test_state_read_back_equals_state_set(engine, robot):
    backend = make(engine, robot)
    rng = np.random.default_rng(10)
    for _ in range(5):
        q, v = random_state(robot, rng)
        backend.set_state(q, v)
        q_back, v_back = backend.state()
        np.testing.assert_allclose(q_back[:3], q[:3], atol=1e-9)
        assert same_rotation(q_back[3:7], q[3:7])
        np.testing.assert_allclose(q_back[7:], q[7:], atol=1e-9)
        np.testing.assert_allclose(v_back, v, atol=1e-9)


@pytest.mark.parametrize("axis", range(6))
def test_base_rotated_90deg_about_z_with_unit_twist_moves_links_as_pinocchio(engine, robot, model, axis):
    q = standing(model)
    q[3:7] = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]  # 90 deg about z, xyzw
    v = np.zeros(6 + len(ACTUATED_JOINTS))
    v[axis] = 1.0
    v[6:] = np.linspace(-0.5, 0.5, len(ACTUATED_JOINTS))
    backend, engine_model = inspected(engine, robot)
    backend.set_state(q, v)
    q_pin, v_pin = model.to_pinocchio(q, v)
    pin.forwardKinematics(model.model, model.data, q_pin, v_pin)
    pin.updateFramePlacements(model.model, model.data)
    for link in robot.link_names():
        frame = model.model.getFrameId(link)
        position, velocity = engine_model.link_state(link)
        np.testing.assert_allclose(position, model.data.oMf[frame].translation, atol=1e-9, err_msg=link)
        expected = pin.getFrameVelocity(model.model, model.data, frame, pin.LOCAL_WORLD_ALIGNED).linear
        np.testing.assert_allclose(velocity, expected, atol=1e-9, err_msg=link)


def test_model_agrees_with_pinocchio(engine, robot, model):
    backend, engine_model = inspected(engine, robot)
    assert engine_model.total_mass() == pytest.approx(model.mass, rel=1e-9)
    order = pinocchio_order(model)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, v = random_state(robot, rng)
        backend.set_state(q, np.zeros_like(v))
        q_pin, _ = model.to_pinocchio(q, v)
        M = model.mass_matrix(q_pin)[np.ix_(order, order)]
        np.testing.assert_allclose(engine_model.mass_matrix(), M, atol=1e-8 * np.abs(M).max())
        g = model.gravity(q_pin)[order]
        np.testing.assert_allclose(engine_model.gravity_torques(), g, atol=1e-8 * np.abs(g).max())
        np.testing.assert_allclose(engine_model.center_of_mass(), model.com(q_pin), atol=1e-9)


def standing_joint_pd(q: np.ndarray, v: np.ndarray, q_ref: np.ndarray, s: Scale) -> np.ndarray:
    """Stiff joints; the gains [N*m/rad] scale as a torque, mass x length, kd with the time too."""
    return s.mass * s.length * (800.0 * (q_ref[7:] - q[7:]) - 40.0 * s.time * v[6:])


@pytest.mark.parametrize("support", ["ground", "box", "moved_box"])
def test_feet_resting_on_support_carry_the_weight(engine, robot, model, scaled, support):
    height = 0.0 if support == "ground" else 0.05 * scaled.length
    start = (30.0, 30.0) if support == "moved_box" else (0.0, 0.0)  # moved under the feet before the first step
    world = World(boxes=(Box(center=(*start, height / 2), size=(0.4, 0.5, height)),)) if height else World()
    backend = make(engine, robot, world)
    if support == "moved_box":
        backend.move_box(0, np.array([0.0, 0.0, height / 2]))
    q0 = standing(model)
    q0[2] += height
    backend.set_state(q0, np.zeros(6 + len(ACTUATED_JOINTS)))
    normal = []
    for k in range(400):
        q, v = backend.state()
        backend.step(standing_joint_pd(q, v, q0, scaled))
        if k >= 200:
            contacts = backend.contacts()
            assert all(contacts[s].in_contact for s in SIDES)
            normal.append(sum(contacts[s].normal_force for s in SIDES))
            vertical = sum(contacts[s].force[2] for s in SIDES)
            assert vertical == pytest.approx(normal[-1], rel=0.05)
            assert all(abs(contacts[s].point[2] - height) < 0.01 * scaled.length for s in SIDES)
    assert np.mean(normal) == pytest.approx(model.mass * 9.81, rel=0.05)


def test_the_feet_do_not_touch_each_other(engine, robot, model):
    """In the air, the hips rolled inward until the two foot spheres overlap: no contact."""
    q = standing(model)
    q[2] += 1.0
    left, right = ACTUATED_JOINTS.index("left_hip_roll"), ACTUATED_JOINTS.index("right_hip_roll")
    lo, hi = 0.0, 1.0
    for _ in range(50):  # the roll at which the feet's centres meet, above the line between the hips
        roll = 0.5 * (lo + hi)
        q[7 + left], q[7 + right] = -roll, roll
        q_pin, _ = model.to_pinocchio(q, np.zeros(model.nv))
        feet = model.frame_poses(list(model.foot_frame.values()), q_pin[None])[:, 0, :3, 3]
        lo, hi = (roll, hi) if feet[0][1] > feet[1][1] else (lo, roll)
    assert np.linalg.norm(feet[0] - feet[1]) < robot.foot_radius
    backend = make(engine, robot)
    backend.set_state(q, np.zeros(model.nv))
    for _ in range(3):
        backend.step(np.zeros(len(ACTUATED_JOINTS)))
        assert not any(contact.in_contact for contact in backend.contacts().values())


def airborne_state(model, rng) -> tuple[np.ndarray, np.ndarray]:
    q, v = random_state(model.description, rng)
    q[2] = 3.0  # far above the ground: no contact
    return q, v * 0.5


def test_one_step_gives_pinocchio_forward_dynamics(engine, robot, model, scaled):
    """No contact, a fixed torque: the velocity change over one step is ABA's acceleration, to
    what a first-order integrator at dt = 0.1 ms allows."""
    dt = 1e-4
    backend = make(engine, robot, dt=dt)
    rng = np.random.default_rng(12)
    order = pinocchio_order(model)
    for _ in range(3):
        q, v = airborne_state(model, rng)
        tau = rng.normal(scale=10.0 * scaled.mass * scaled.length, size=len(ACTUATED_JOINTS))
        assert np.abs(tau).max() < robot.max_torque  # not limited: this is the engine's dynamics
        backend.set_state(q, v)
        q0, v0 = backend.state()
        backend.step(tau)
        _, v1 = backend.state()
        q_pin, v_pin = model.to_pinocchio(q0, v0)
        tau_pin = np.zeros(model.nv)
        tau_pin[model.v_index] = tau
        expected = pin.aba(model.model, model.data, q_pin, v_pin, tau_pin)[order]
        measured = (v1 - v0) / dt
        np.testing.assert_allclose(measured, expected, atol=0.02 * np.abs(expected).max())


TILTED = World(gravity_tilt=0.4, gravity_tilt_heading=2.0)  # 3.8 m/s^2 of it horizontal, towards 115 deg


def test_tilted_gravity_is_the_engines_gravity(engine, robot, model):
    """`World.gravity_vector`: in the air, torques zero, the CoM accelerates at it; the engine's own
    gravity torques are Pinocchio's under it."""
    dt, steps = 0.001, 50
    backend = make(engine, robot, TILTED, dt)
    q, v = airborne_state(model, np.random.default_rng(14))
    backend.set_state(q, v)
    before = model.com_state(*backend.state())[1]
    for _ in range(steps):
        backend.step(np.zeros(len(ACTUATED_JOINTS)))
    after = model.com_state(*backend.state())[1]
    np.testing.assert_allclose((after - before) / (steps * dt), TILTED.gravity_vector, atol=0.01)
    tilted = pin.Model(model.model)
    tilted.gravity.linear[:] = TILTED.gravity_vector
    backend.set_state(q, np.zeros_like(v))
    q_pin, _ = model.to_pinocchio(q, v)
    g = pin.computeGeneralizedGravity(tilted, tilted.createData(), q_pin)[pinocchio_order(model)]
    np.testing.assert_allclose(introspection(backend).gravity_torques(), g, atol=1e-8 * np.abs(g).max())


def test_impulse_on_torso_changes_linear_momentum_by_the_impulse(engine, robot, model, scaled):
    """2100 N for 2 ms = 4.2 N*s (on the paper biped: the same velocity change on another), sideways
    on the torso, robot in the air."""
    dt = 0.001
    backend = make(engine, robot, dt=dt)
    q, v = airborne_state(model, np.random.default_rng(13))
    backend.set_state(q, v)

    def momentum() -> np.ndarray:
        q_now, v_now = backend.state()
        q_pin, v_pin = model.to_pinocchio(q_now, v_now)
        pin.centerOfMass(model.model, model.data, q_pin, v_pin)
        return model.mass * model.data.vcom[0].copy()

    before = momentum()
    force, impulse = 2100.0 * scaled.mass, 4.2 * scaled.mass
    point = np.array([0.0, robot.torso_half_size[1], robot.torso_com[2]])
    for _ in range(2):
        backend.apply_force(robot.torso_link, np.array([0.0, -force, 0.0]), point)
        backend.step(np.zeros(len(ACTUATED_JOINTS)))
    backend.step(np.zeros(len(ACTUATED_JOINTS)))  # the force must not linger
    change = momentum() - before
    assert change[1] == pytest.approx(-impulse, rel=0.05)
    assert abs(change[0]) < 0.05 * impulse
    assert change[2] == pytest.approx(-model.mass * 9.81 * 3 * dt, abs=0.05 * impulse)  # gravity only


def test_rotate_into_base_is_the_transposed_rotation_of_the_normalized_quaternion():
    rng = np.random.default_rng(5)
    for _ in range(50):
        quat, vector = rng.normal(size=4) * rng.uniform(0.5, 2.0), rng.normal(size=3)
        expected = rotation_from_xyzw(quat).T @ vector
        rotate_into_base(quat, vector)
        np.testing.assert_allclose(vector, expected, rtol=0, atol=1e-14)


@pytest.fixture(scope="module")
def replays() -> dict[str, dict[str, object]]:
    """L0 for every engine at once: one fresh interpreter for all (docs/design.md §9)."""
    return {str(row["engine"]): row for row in determinism(sorted(ENGINES), 1.0)}


@pytest.mark.slow
@pytest.mark.xdist_group("replays")
def test_replay_is_bit_for_bit_in_one_process_and_across_processes(engine, replays):
    row = replays[engine]
    assert row["same_in_process"], f"differs from tick {row['first_differing_tick_in_process']}"
    assert row["same_across_processes"], f"differs from tick {row['first_differing_tick_across_processes']}"


def test_a_restored_state_steps_as_the_engine_does_to_the_adapters_tolerance(engine):
    """L1: what an adapter keeps beyond (q, v) it declares, with its size (restored_step_tolerance);
    an adapter that declares more than round-off must indeed keep something (the paper biped's walk)."""
    row = state_contract(engine, BipedDescription(), samples=10, walk_time=1.0, seed=0)
    tolerance = backend_class(engine).restored_step_tolerance
    assert row["round_trip_q_error"] < 1e-12 and row["round_trip_v_error"] < 1e-12
    assert row["feet_in_contact"] >= 1
    assert row["restored_step_v_error"] <= tolerance and row["fresh_step_v_error"] <= tolerance
    if tolerance > 1e-6:
        assert row["restored_step_v_error"] > 1e-6


def test_an_engine_leaves_no_file_of_the_robots_in_the_temporary_folder(engine, robot, tmp_path, monkeypatch):
    """An engine that loads the robot from a file has it from a temporary one, removed once loaded."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    make(engine, robot).close()
    assert list(tmp_path.iterdir()) == []
