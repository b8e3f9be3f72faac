"""The reference engine (backends/rigid_contact.py, backends/reference_backend.py) against answers
known without it. Rigid Coulomb contact with a round cone: a sliding body decelerates at exactly
mu g along its motion, whatever its heading (a pyramid gives mu g / sqrt 2 or sqrt 2 mu g at one of
0 and 45 degrees, and turns the force off the motion between), and stops where the discrete
semi-implicit Euler slide does; on an incline it sticks below atan(mu) and slides at
g (sin - mu cos) above it; at rest two feet carry the weight as statics splits it; a foot landing
with its contact closing stops dead as Pinocchio's inelastic impact map says (impulseDynamics, the
spin about the normal stopped too)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from backends import World, resolve_engines
from backends.reference_backend import ReferenceBackend
from backends.rigid_contact import PointContact, RigidContactStep
from backends.settings import ReferenceSettings
from backends.surfaces import GROUND, near_surfaces
from core_controller.dynamics import BipedModel
from core_controller.robot import ACTUATED_JOINTS, SIDES, BipedDescription, foot_link

G = 9.81
MU = 0.3
DT = 0.001
TOLERANCE = ReferenceSettings().tolerance


def point_mass(gravity: np.ndarray, mass: float = 2.0) -> pin.Model:
    """A point of `mass` free to translate: no rotation for friction to excite."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelTranslation(), pin.SE3.Identity(), "point")
    model.appendBodyToJoint(joint, pin.Inertia(mass, np.zeros(3), np.zeros((3, 3))), pin.SE3.Identity())
    model.gravity.linear[:] = gravity
    return model


def on_the_ground(step: RigidContactStep, q: np.ndarray, friction: float) -> list[PointContact]:
    """The point's contact with the plane z = 0 (its own height is the gap)."""
    step.place(q)
    return [PointContact(1, np.array([q[0], q[1], 0.0]), np.array([0.0, 0.0, 1.0]), float(q[2]), friction, 0.0)]


@pytest.mark.parametrize("heading", [0.0, 30.0, 45.0, 90.0, 200.0])
def test_a_sliding_point_decelerates_at_mu_g_along_its_motion_and_stops_where_euler_does(heading):
    step = RigidContactStep(point_mass(np.array([0.0, 0.0, -G])), DT, ReferenceSettings(), 0.1)
    direction = np.array([math.cos(math.radians(heading)), math.sin(math.radians(heading)), 0.0])
    speed = 1.0
    q, v = np.zeros(3), speed * direction
    for k in range(1, 500):
        result = step.step(q, v, np.zeros(3), on_the_ground(step, q, MU))
        expected = max(0.0, speed - k * MU * G * DT)  # speed: what friction of exactly mu m g leaves
        assert result.v == pytest.approx(expected * direction, abs=1e-9)
        q, v = result.q, result.v
    # x_k = x_(k-1) + dt v_k: the discrete slide's length, v^2 / (2 mu g) - v dt / 2 + O(dt^2)
    distance = DT * sum(max(0.0, speed - k * MU * G * DT) for k in range(1, 500))
    assert distance == pytest.approx(speed**2 / (2 * MU * G), abs=speed * DT)
    np.testing.assert_allclose(q, distance * direction, atol=1e-9)


def test_a_spinning_point_contact_is_braked_by_e_times_its_load_and_stops():
    """A body on one point of its axis, spinning about the normal: the torsional friction's torque
    is exactly e m g while it spins (alpha = e m g / I_zz), and holds it once stopped."""
    model, mass, inertia, e = pin.Model(), 2.0, np.diag([0.02, 0.02, 0.01]), 0.05
    joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "body")
    model.appendBodyToJoint(joint, pin.Inertia(mass, np.zeros(3), inertia), pin.SE3.Identity())
    step = RigidContactStep(model, DT, ReferenceSettings(), 0.1)
    q, v = pin.neutral(model), np.array([0.0, 0.0, 0.0, 0.0, 0.0, 2.0])
    q[2] = 0.05  # the contact point, 5 cm below the centre, on the ground
    alpha = e * mass * G / inertia[2, 2]
    for k in range(1, 40):
        step.place(q)
        contact = PointContact(joint, np.array([q[0], q[1], 0.0]), np.array([0.0, 0.0, 1.0]), 0.0, 1.0, e)
        result = step.step(q, v, np.zeros(6), [contact])
        q, v = result.q, result.v
        assert v[5] == pytest.approx(max(0.0, 2.0 - k * alpha * DT), abs=1e-8)
        assert result.impulses[0][2] == pytest.approx(mass * G * DT, abs=10 * TOLERANCE)
    assert np.abs(v).max() < 1e-8


@pytest.mark.parametrize("margin, slides", [(-0.02, False), (0.02, True)])
def test_on_an_incline_a_point_sticks_below_atan_mu_and_slides_at_g_sin_minus_mu_cos_above(margin, slides):
    """Gravity tilted by theta about y is the plane tilted by theta: the same physics, no sloped mesh."""
    theta = math.atan(MU) + margin
    mass = 2.0
    step = RigidContactStep(point_mass(G * np.array([math.sin(theta), 0.0, -math.cos(theta)]), mass), DT, ReferenceSettings(), 0.1)
    q, v = np.zeros(3), np.zeros(3)
    for _ in range(1000):
        result = step.step(q, v, np.zeros(3), on_the_ground(step, q, MU))
        q, v = result.q, result.v
        assert result.impulses[0][2] == pytest.approx(mass * G * math.cos(theta) * DT, abs=10 * TOLERANCE)
    acceleration = G * (math.sin(theta) - MU * math.cos(theta)) if slides else 0.0
    np.testing.assert_allclose(v, [acceleration * 1.0, 0.0, 0.0], atol=1e-7)  # 1000 steps' solver tolerance, over the mass
    assert bool(v[0] > 0.01) is slides


def test_a_falling_point_lands_on_the_surface_in_the_step_that_would_cross_it():
    """The gap over dt on the normal row: the step that would carry the point through the ground
    ends it on the ground exactly, and the next holds it there; no step before it is touched."""
    step = RigidContactStep(point_mass(np.array([0.0, 0.0, -G])), DT, ReferenceSettings(), 0.1)
    q, v, heights = np.array([0.0, 0.0, 0.005]), np.zeros(3), []  # within the 1 cm margin from the start
    for _ in range(100):
        result = step.step(q, v, np.zeros(3), on_the_ground(step, q, MU))
        q, v = result.q, result.v
        heights.append(q[2])
    free = [0.005 - G * DT**2 * k * (k + 1) / 2 for k in range(1, 101)]  # semi-implicit Euler's fall
    landing = next(k for k, z in enumerate(free) if z < 0)
    np.testing.assert_allclose(heights[:landing], free[:landing], atol=1e-12)  # no push before it
    np.testing.assert_allclose(heights[landing:], 0.0, atol=1e-12)
    assert v == pytest.approx(np.zeros(3), abs=1e-12)


def test_a_sphere_meets_a_box_at_its_nearest_point_along_the_face_or_edge_normal():
    center, half = np.array([[0.0, 0.0, 0.05]]), np.array([[0.2, 0.1, 0.05]])  # a box on the ground, top at 0.1
    near = near_surfaces(np.array([0.0, 0.0, 0.125]), 0.02, center, half, 0.01)  # above its top, 5 mm clear
    assert [(s.surface, round(s.gap, 12)) for s in near] == [(0, 0.005)]
    np.testing.assert_allclose(near[0].normal, [0.0, 0.0, 1.0])
    edge = np.array([0.2 + 0.012, 0.0, 0.1 + 0.012])  # beyond the top's edge at x = 0.2, diagonally
    (contact,) = near_surfaces(edge, 0.02, center, half, 0.01)
    np.testing.assert_allclose(contact.point, [0.2, 0.0, 0.1], atol=1e-15)
    np.testing.assert_allclose(contact.normal, [math.sqrt(0.5), 0.0, math.sqrt(0.5)])
    assert contact.gap == pytest.approx(0.012 * math.sqrt(2) - 0.02)
    low = near_surfaces(np.array([0.3, 0.0, 0.015]), 0.02, center, half, 0.01)  # on the ground, facing the box's side
    assert [s.surface for s in low] == [GROUND]
    (inside,) = near_surfaces(np.array([0.19, 0.0, 0.05]), 0.02, center, half, 0.01)  # sunk into it: out by the nearest face
    np.testing.assert_allclose(inside.normal, [1.0, 0.0, 0.0])
    assert inside.gap == pytest.approx(-0.01 - 0.02)


Foot = tuple[float, float, np.ndarray, np.ndarray]  # normal force, |friction|, force, slip velocity


def held_robot_slide(heading: float, friction: float, steps: int = 40) -> list[tuple[np.ndarray, list[Foot]]]:
    """The robot, legs straight and held stiff, torso held level by a pure couple on it (no net
    force), sliding at 1 m/s along `heading` on ground of `friction`: per step, the CoM's
    acceleration over it, and per foot in contact its normal force, its friction force's magnitude,
    that force, and the slip velocity of the sphere's lowest point after the step."""
    robot = BipedDescription()
    model = BipedModel(robot)
    backend = ReferenceBackend(robot, World(ground_friction=friction), DT)
    q0 = np.zeros(7 + len(ACTUATED_JOINTS))
    q0[2], q0[6] = robot.thigh_length + robot.shank_length + robot.foot_radius, 1.0
    v0 = np.zeros(6 + len(ACTUATED_JOINTS))
    v0[:3] = [math.cos(math.radians(heading)), math.sin(math.radians(heading)), 0.0]
    backend.set_state(q0, v0)
    lever = np.array([0.0, 0.0, 0.25])  # the couple's forces at the torso's origin +- lever
    found = []
    for _ in range(steps):
        q, v = backend.state()
        com_velocity = model.com_state(q, v)[1]
        R = pin.Quaternion(q[3:7]).toRotationMatrix()
        couple = 1000.0 * np.cross(R[:, 2], [0.0, 0.0, 1.0]) - 50.0 * (R @ v[3:6]) * np.array([1.0, 1.0, 0.0])  # levels the torso
        arm = R @ lever
        force = np.cross(couple, arm) / (2 * arm @ arm)  # (arm) x F - (-arm) x F = couple, F perpendicular to arm
        backend.apply_force("torso", force, lever)
        backend.apply_force("torso", -force, -lever)
        backend.step(-2000.0 * (q[7:] - q0[7:]) - 40.0 * v[6:])
        q, v = backend.state()
        acceleration = (model.com_state(q, v)[1] - com_velocity) / DT
        q_pin, v_pin = model.to_pinocchio(q, v)
        pin.forwardKinematics(model.model, model.data, q_pin, v_pin)
        feet = []
        contacts = backend.contacts()
        for side in SIDES:
            contact = contacts[side]
            if contact.in_contact:
                foot = pin.getFrameVelocity(model.model, model.data, model.foot_frame[side], pin.LOCAL_WORLD_ALIGNED)
                slip = foot.linear + np.cross(foot.angular, [0.0, 0.0, -robot.foot_radius])
                feet.append((contact.normal_force, float(np.hypot(*contact.force[:2])), contact.force, slip))
        found.append((acceleration, feet))
    return found


@pytest.mark.parametrize("heading", [0.0, 45.0, 90.0, 210.0])
def test_each_sliding_foot_of_the_held_robot_is_braked_by_mu_times_its_load_against_its_slip(heading):
    """Per foot and step, the round cone: |F_t| = mu F_n exactly, antiparallel to the slip of the
    foot's lowest point; so the CoM, its normal forces near its weight, decelerates at mu g."""
    found = held_robot_slide(heading, MU)
    feet = [foot for _, step in found for foot in step]
    sliding = [(fn, ft, f, slip) for fn, ft, f, slip in feet if np.hypot(*slip[:2]) > 1e-3]
    assert len(sliding) > 20  # the light feet on stiff joints stick now and then: those steps are inside the cone
    for fn, ft, force, slip in sliding:
        assert ft == pytest.approx(MU * fn, rel=1e-7)
        assert force[:2] @ slip[:2] == pytest.approx(-ft * np.hypot(*slip[:2]), rel=1e-7)
    assert all(ft <= MU * fn * (1 + 1e-7) for fn, ft, *_ in feet)
    motion = np.array([math.cos(math.radians(heading)), math.sin(math.radians(heading))])
    assert np.mean([-a[:2] @ motion for a, _ in found[:10]]) == pytest.approx(MU * G, rel=0.03)


def test_two_feet_at_rest_carry_the_weight_as_statics_splits_it(robot, model):
    """Legs straight, both hip rolls at 0.04 rad: the legs lean in parallel, the CoM sits off the
    feet's midpoint along y, over the line between them. Moments about that line at the ground split
    the weight by the CoM's place between the feet (the feet's lateral forces have no arm there)."""
    backend = ReferenceBackend(robot, World(), DT)
    q0 = np.zeros(7 + len(ACTUATED_JOINTS))
    q0[6] = 1.0
    for i, name in enumerate(ACTUATED_JOINTS):
        q0[7 + i] = 0.04 if name.endswith("hip_roll") else 0.0
    legs = robot.thigh_length + robot.shank_length
    q0[2] = legs * math.cos(0.04) + robot.foot_radius  # feet exactly on the ground
    backend.set_state(q0, np.zeros(6 + len(ACTUATED_JOINTS)))
    for _ in range(2000):  # the sway of the legs' parallelogram, damped
        q, v = backend.state()
        backend.step(-2000.0 * (q[7:] - q0[7:]) - 150.0 * v[6:])
    q, v = backend.state()
    assert np.abs(v).max() < 1e-6  # at rest
    com = model.com_state(q, v)[0]
    q_pin, _ = model.to_pinocchio(q, v)
    pin.framesForwardKinematics(model.model, model.data, q_pin)
    y = {side: model.data.oMf[model.model.getFrameId(foot_link(side))].translation[1] for side in SIDES}
    contacts = backend.contacts()
    share = (com[1] - y["right"]) / (y["left"] - y["right"])
    assert abs(share - 0.5) > 0.1  # off the middle: a split of its own
    weight = model.mass * G
    assert contacts["left"].normal_force == pytest.approx(share * weight, rel=1e-6)
    assert contacts["right"].normal_force == pytest.approx((1 - share) * weight, rel=1e-6)


def test_a_foot_landing_stops_dead_as_the_inelastic_impact_map_says(robot, model):
    """The left foot touches the ground (gap 0) moving down and sideways, the right one bent clear:
    one step's velocity is Pinocchio's impulseDynamics of the contact-free step's velocity, with the
    foot's point and its spin about the normal held (rigid, inelastic, sticking: mu = 1 holds it)."""
    backend = ReferenceBackend(robot, World(ground_friction=1.0), DT)
    q = model.standing_configuration(0.9)
    q[7 + ACTUATED_JOINTS.index("right_knee")] += 0.5
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.02, -0.03, 0.1)).coeffs()
    q_pin, _ = model.to_pinocchio(q, np.zeros(model.nv))
    pin.framesForwardKinematics(model.model, model.data, q_pin)
    q[2] -= model.data.oMf[model.foot_frame["left"]].translation[2] - robot.foot_radius  # the left foot on the ground
    rng = np.random.default_rng(3)
    v = np.concatenate([[0.05, -0.03, -0.4], rng.normal(scale=0.02, size=3), rng.normal(scale=0.05, size=len(ACTUATED_JOINTS))])
    tau = rng.normal(scale=5.0, size=len(ACTUATED_JOINTS))
    backend.set_state(q, v)
    backend.step(tau)
    _, v_after = backend.state()

    q_pin, v_pin = model.to_pinocchio(q, v)
    tau_pin = np.zeros(model.nv)
    tau_pin[model.v_index] = tau
    v_free = v_pin + DT * pin.aba(model.model, model.data, q_pin, v_pin, tau_pin)
    pin.computeJointJacobians(model.model, model.data, q_pin)
    pin.updateFramePlacements(model.model, model.data)
    knee = model.model.frames[model.foot_frame["left"]].parentJoint
    bottom = model.data.oMi[knee].actInv(model.data.oMf[model.foot_frame["left"]].translation - [0.0, 0.0, robot.foot_radius])
    J = pin.getFrameJacobian(model.model, model.data, knee, pin.SE3(np.eye(3), bottom), pin.LOCAL_WORLD_ALIGNED)
    held = np.vstack([J[:3], J[5]])  # the point, and the spin about the normal (world z)
    expected = pin.impulseDynamics(model.model, model.data, q_pin, v_free, held, 0.0)
    order = np.concatenate([np.arange(6), model.v_index])
    np.testing.assert_allclose(v_after, expected[order], atol=1e-7)
    contact = backend.contacts()["left"]
    impulse = contact.force * DT
    assert np.hypot(*impulse[:2]) < impulse[2]  # inside the cone of mu = 1: sticking was the answer
    assert not backend.contacts()["right"].in_contact


def test_a_step_depends_on_the_state_alone_and_the_solver_says_how_hard_it_worked(robot, model):
    backend = ReferenceBackend(robot, World(), DT, ReferenceSettings(solver="pgs"))
    q0 = model.standing_configuration(0.9)
    backend.set_state(q0, np.zeros(model.nv))
    for _ in range(20):
        q, v = backend.state()
        backend.step(800.0 * (q0[7:] - q[7:]) - 40.0 * v[6:])
    q, v = backend.state()
    tau = 800.0 * (q0[7:] - q[7:]) - 40.0 * v[6:]
    backend.step(tau)
    after = backend.state()
    backend.set_state(q, v)
    backend.step(tau)
    for a, b in zip(after, backend.state()):
        np.testing.assert_array_equal(a, b)
    settings = backend.settings()
    iterations, solves = settings["iterations_per_step"], settings["solves_per_step"]
    assert settings["solver"] == "pgs" and isinstance(iterations, float) and iterations > 0 and isinstance(solves, float) and solves >= 1


@pytest.mark.slow
def test_the_reference_converges_in_its_step_and_its_tolerance():
    from experiments.accuracy.reference_convergence import ConvergenceParams, agreeing_step, convergence

    p = ConvergenceParams(
        steps=(0.004, 0.002, 0.001), tolerances=(1e-6, 1e-12), walk_duration=3.0, walk_settle=1.5, windows_per_kind=1, window=0.024
    )
    tables = convergence(p)
    steps = tables["dt"].set_index("dt")
    errors = steps["error_mean"].to_numpy()
    assert (errors[:-1] > errors[1:]).all() and (errors > 0).all()  # each smaller step closer to its quarter
    assert (steps["observed_order"].dropna() > 0.5).all()  # semi-implicit Euler: first order, impacts included
    assert agreeing_step(tables["dt"]) == max((dt for dt in p.steps if steps.at[dt, "error_max"] <= p.agreement), default=None)
    loose = tables["tolerance"].set_index("tolerance").at[1e-6, "error_max"]
    assert 0 < loose < 1e-3  # a loose tolerance moves the answer, a little


def test_engine_all_leaves_the_reference_out_and_its_name_runs_it():
    assert resolve_engines("all", skip_missing=False) == ["dart", "drake", "mujoco", "pybullet"]
    assert resolve_engines("reference,mujoco", skip_missing=False) == ["reference", "mujoco"]


def test_the_reference_passes_every_known_answer_case():
    """Each kind of case and motion (forward, along the feet's diagonal, sideways; the incline below
    and above atan(mu); rest off centre; the landing) at one heading off the world's axes: rigid
    Coulomb contact on the exact cone is what the answers are, so every row passes, none invalid.
    The diagonal slide holds both feet's nearly dependent spin rows on their bounds while sliding."""
    from experiments.accuracy.known_answers import KnownAnswerParams, known_answer_rows
    from experiments.accuracy.stepping import Case

    p = KnownAnswerParams(1.0, (MU,), (45.0,), MU, (45.0,), 2.0)
    rows = known_answer_rows(Case("reference", "default", DT), BipedDescription(), p)
    assert [r["case"] for r in rows] == ["slide"] * 3 + ["incline_stick", "incline_slip", "rest", "touchdown"]
    for row in rows:
        assert row["verdict"] == "pass", (row["case"], row.get("motion"), row["reason"])


def test_the_reference_converges_on_a_diagonal_slides_nearly_singular_problems():
    """Sliding along the feet's diagonal at mu 0.5, the two feet's spin impulses' difference moves
    nothing: the Delassus operator is nearly singular there, and the solvers crawl for thousands of
    iterations; every step must still converge, and the slide keep its known answer."""
    from experiments.accuracy.sliding import SlideParams, slide
    from experiments.accuracy.stepping import Case

    row = slide(Case("reference", "default", DT), BipedDescription(), SlideParams(1.0, 0.5, 45.0, 45.0, 0.2, 150.0, 0.001))
    assert row["valid"], row["invalid_reasons"]
    assert row["verdict"] == "pass", row["reason"]
