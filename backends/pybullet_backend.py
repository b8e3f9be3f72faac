"""PyBullet adapter.

Translation notes: PyBullet reports and sets the base pose of the torso's INERTIAL frame (its CoM,
0.25 m above the URDF link origin), with the CoM's world linear velocity and the world angular
velocity; link states are likewise given at each link's CoM (getLinkState's URDF-frame pose is only
float-accurate, so link frames are derived here from the exact CoM frames). Its model queries
(calculateMassMatrix, calculateJacobian) use base velocity coordinates [angular, linear velocity of
the base CoM], both in the base inertial frame, and calculateJacobian takes its point in the URDF
link frame; both are mapped to Pinocchio's coordinates here. The floating-base
calculateInverseDynamics of PyBullet 3.2.7 raises without flags and corrupts the heap with
flags=1, so gravity comes from PyBullet's CoM Jacobians and link masses instead.

Inertia is read from the URDF (URDF_USE_INERTIA_FROM_FILE; otherwise PyBullet recomputes it from
the collision shapes). PyBullet's default velocity motors are switched off once and joint torques
are sent with TORQUE_CONTROL every step (which takes any torque: `Backend.actuated` limits it); the default
linear/angular damping is zeroed. URDF joint limits are enforced by PyBullet. External forces are
cleared by PyBullet after every step, so `apply_force` stores them until the next step.

Contact: only the feet have collision shapes; self-collision is off (PyBullet's default), so the
feet do not touch each other. Contact is rigid (constraint-based, no penetration model), so landing
impacts show as short force peaks. Friction (docs/design.md §5): Bullet combines the two bodies'
coefficients, sliding friction as their PRODUCT, spinning friction as foot_spin x surface_friction
+ surface_spin x foot_friction; so the feet get sliding friction 1 and spinning friction 0, and each
surface its own sliding friction and the robot's spinning friction: the pair has exactly the
surface's sliding friction and the robot's torsional friction. The spinning friction is a torsional
constraint about the contact normal bounded by coefficient [m] x normal force (checked: a sphere
starts to spin at 0.05 x N): the passive foot's yaw friction. Rolling friction is 0 (it would be an
ankle torque). `contacts()` reads the contact points of the last stepSimulation (none before the
first step). Solver: sequential impulse, no restitution; its iterations (PyBullet's default 50)
and contact ERP (PyBullet's contactERP, default 0.08: found by setting it and comparing the time
series bit for bit; the share of a contact's penetration corrected per step; the plain `erp` acts
on joints only, not on contacts) are the run's engine settings (`PybulletSettings`, at PyBullet's
defaults unless set).

(Past 300 lines by these notes, which stand beside the translation they explain: the code is one
adapter, and it only translates.)
"""

from __future__ import annotations

from collections.abc import Sequence
from importlib import metadata
from typing import Any

import numpy as np
import pybullet as p

from core_controller.robot import SIDES, RobotDescription

from .base import Backend, FootContact, World
from .coordinates import rotation_from_xyzw, urdf_file
from .introspection import Introspection
from .settings import PybulletSettings

BASE = -1  # PyBullet's link index of the base (the torso)


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors; np.cross's overhead on 3-vectors would dominate a tick."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _quat_multiply(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> tuple[float, float, float, float]:
    """Hamilton product of xyzw quaternions, in double precision (p.multiplyTransforms loses ~1e-8):
    w_a v_b + w_b v_a + v_a x v_b, w_a w_b - v_a . v_b, on scalars (the same roundings as on arrays)."""
    (ax, ay, az, aw), (bx, by, bz, bw) = a, b
    return (
        aw * bx + bw * ax + (ay * bz - az * by),
        aw * by + bw * ay + (az * bx - ax * bz),
        aw * bz + bw * az + (ax * by - ay * bx),
        aw * bw - float(np.dot(a[:3], b[:3])),  # numpy's dot, as before: its rounding, not a Python sum's
    )


def _quat_conjugate(a: np.ndarray) -> np.ndarray:
    return np.array([-a[0], -a[1], -a[2], a[3]])


def _foot_contact(points: list[tuple[Any, ...]]) -> FootContact:
    """One foot's contact from its contact points, summed on scalars (a few numpy calls per point
    cost more than the engine's query)."""
    if not points:
        return FootContact()
    normal_force, fx, fy, fz, px, py, pz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for point in points:
        # Fields: 6 position on B (the support), 7 normal from B to A (into the foot), 9 normal
        # force, 10-13 the two lateral friction forces and their directions.
        normal, (nx, ny, nz), (sx, sy, sz) = point[9], point[7], point[6]
        f1, (ax, ay, az), f2, (bx, by, bz) = point[10:14]
        friction = (f1 * ax + f2 * bx, f1 * ay + f2 * by, f1 * az + f2 * bz)
        # PyBullet flips the normal when it swaps A and B for the query, but not the friction:
        # the friction acts on Bullet's internal body A, whose normal is d1 x d2 (a unit vector
        # along the normal: only the sign of this product counts).
        if (ay * bz - az * by) * nx + (az * bx - ax * bz) * ny + (ax * by - ay * bx) * nz < 0.0:
            friction = (-friction[0], -friction[1], -friction[2])
        normal_force += normal
        fx, fy, fz = fx + normal * nx + friction[0], fy + normal * ny + friction[1], fz + normal * nz + friction[2]
        px, py, pz = px + normal * sx, py + normal * sy, pz + normal * sz
    if normal_force > 0.0:
        centre = np.array([px / normal_force, py / normal_force, pz / normal_force])
    else:
        centre = np.mean([pt[6] for pt in points], axis=0)
    return FootContact(True, float(normal_force), np.array([fx, fy, fz]), centre)


class PybulletBackend(Backend, Introspection):
    name = "pybullet"
    package = "pybullet"

    def __init__(self, robot: RobotDescription, world: World, dt: float, settings: PybulletSettings = PybulletSettings()):
        super().__init__(robot, world, dt)
        self._client = c = p.connect(p.DIRECT)
        self.contact_erp = settings.contact_erp
        p.setTimeStep(dt, physicsClientId=c)
        p.setPhysicsEngineParameter(numSolverIterations=settings.solver_iterations, contactERP=settings.contact_erp, physicsClientId=c)
        p.setGravity(*world.gravity_vector, physicsClientId=c)
        with urdf_file(robot) as urdf:
            self._body = b = p.loadURDF(str(urdf), useFixedBase=False, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        n = p.getNumJoints(b, physicsClientId=c)
        infos = [p.getJointInfo(b, j, physicsClientId=c) for j in range(n)]
        joint_index = {info[1].decode(): info[0] for info in infos}
        self._joints = [joint_index[name] for name in robot.joint_names]
        self._link_index = {robot.torso_link: BASE, **{info[12].decode(): info[0] for info in infos}}
        self._links = [BASE, *range(n)]  # link index i sits at position i + 1 of the per-link lists
        dynamics = [p.getDynamicsInfo(b, link, physicsClientId=c) for link in self._links]
        self._masses = np.array([info[0] for info in dynamics])
        self._inertia_diagonals = [np.array(info[2]) for info in dynamics]  # about the CoM, in the inertial frame
        # Each link's inertial (CoM) frame in its URDF frame: position, quaternion xyzw.
        self._com_local = [np.array(info[3]) for info in dynamics]
        self._com_local_quat = [np.array(info[4]) for info in dynamics]
        self._com_local_R_T = [rotation_from_xyzw(quat).T for quat in self._com_local_quat]
        self._base_from_com_quat = tuple(_quat_conjugate(self._com_local_quat[0]).tolist())  # floats: scalar algebra
        self._com_local_floats = tuple(self._com_local[0].tolist())
        for link in self._links:
            p.changeDynamics(b, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0, physicsClientId=c)
        p.setJointMotorControlArray(b, self._joints, p.VELOCITY_CONTROL, forces=[0.0] * len(self._joints), physicsClientId=c)
        self._foot_index = {side: self._link_index[robot.foot_link(side)] for side in SIDES}
        for foot in self._foot_index.values():
            p.changeDynamics(
                b,
                foot,
                lateralFriction=1.0,  # times the surface's: the surface's
                spinningFriction=0.0,  # the surface carries the robot's
                rollingFriction=0.0,
                restitution=0.0,
                physicsClientId=c,
            )
        ground = p.createMultiBody(0.0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c), physicsClientId=c)
        self._static(ground, world.ground_friction)
        self._boxes: list[int] = []
        for box in world.boxes:
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[s / 2 for s in box.size], physicsClientId=c)
            self._boxes.append(p.createMultiBody(0.0, shape, basePosition=box.center, physicsClientId=c))
            self._static(self._boxes[-1], box.friction)
        self._forces: list[tuple[int, np.ndarray, np.ndarray]] = []

    def _static(self, body: int, friction: float) -> None:
        p.changeDynamics(
            body,
            BASE,
            lateralFriction=friction,
            spinningFriction=self.robot.foot_torsional_friction,
            rollingFriction=0.0,
            restitution=0.0,
            physicsClientId=self._client,
        )

    def _com_state(self, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A link's CoM in the world: position, quaternion xyzw of its inertial frame, linear and angular velocity."""
        b, c = self._body, self._client
        if index == BASE:
            position, quat = p.getBasePositionAndOrientation(b, physicsClientId=c)
            linear, angular = p.getBaseVelocity(b, physicsClientId=c)
        else:
            s = p.getLinkState(b, index, computeLinkVelocity=True, computeForwardKinematics=True, physicsClientId=c)
            position, quat, linear, angular = s[0], s[1], s[6], s[7]
        return np.array(position), np.array(quat), np.array(linear), np.array(angular)

    def _link_frame(self, index: int, com: np.ndarray, com_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A link's URDF frame (origin, rotation) from its CoM frame. Computed here because
        getLinkState's own URDF-frame pose is only float-accurate (errors ~1e-8)."""
        R = rotation_from_xyzw(com_quat) @ self._com_local_R_T[index + 1]
        return com - R @ self._com_local[index + 1], R

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        b, c = self._body, self._client
        R = rotation_from_xyzw(q[3:7])
        com_local = self._com_local[0]
        orientation = _quat_multiply(q[3:7], self._com_local_quat[0])
        p.resetBasePositionAndOrientation(b, q[:3] + R @ com_local, orientation, physicsClientId=c)
        omega = v[3:6]
        p.resetBaseVelocity(b, R @ (v[:3] + _cross(omega, com_local)), R @ omega, physicsClientId=c)
        for i, joint in enumerate(self._joints):
            p.resetJointState(b, joint, q[7 + i], v[6 + i], physicsClientId=c)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        # Three engine calls (base pose, base velocity, joints) and the frame change on floats: on
        # 3-vectors each numpy call costs about a microsecond, which made this half the loop's overhead.
        b, c = self._body, self._client
        com, com_quat = p.getBasePositionAndOrientation(b, physicsClientId=c)
        (vx, vy, vz), (wx, wy, wz) = p.getBaseVelocity(b, physicsClientId=c)
        joints = p.getJointStates(b, self._joints, physicsClientId=c)
        quat = _quat_multiply(com_quat, self._base_from_com_quat)
        r = p.getMatrixFromQuaternion(quat)  # the base's rotation R, row-major
        cx, cy, cz = self._com_local_floats  # the base's CoM in its own frame
        ox, oy, oz = r[0] * wx + r[3] * wy + r[6] * wz, r[1] * wx + r[4] * wy + r[7] * wz, r[2] * wx + r[5] * wy + r[8] * wz  # R^T omega
        lx, ly, lz = r[0] * vx + r[3] * vy + r[6] * vz, r[1] * vx + r[4] * vy + r[7] * vz, r[2] * vx + r[5] * vy + r[8] * vz
        q, v = np.empty(7 + len(joints)), np.empty(6 + len(joints))
        q[:3] = (
            com[0] - (r[0] * cx + r[1] * cy + r[2] * cz),
            com[1] - (r[3] * cx + r[4] * cy + r[5] * cz),
            com[2] - (r[6] * cx + r[7] * cy + r[8] * cz),
        )
        q[3:7], q[7:] = quat, [s[0] for s in joints]
        # The origin's velocity: the CoM's less omega x (CoM offset), in the base frame.
        v[:6] = lx - (oy * cz - oz * cy), ly - (oz * cx - ox * cz), lz - (ox * cy - oy * cx), ox, oy, oz
        v[6:] = [s[1] for s in joints]
        return q, v

    def step(self, tau: np.ndarray) -> None:
        b, c = self._body, self._client
        p.setJointMotorControlArray(b, self._joints, p.TORQUE_CONTROL, forces=self.actuated(tau).tolist(), physicsClientId=c)
        for index, force, point in self._forces:
            com, com_quat, _, _ = self._com_state(index)
            origin, R = self._link_frame(index, com, com_quat)
            p.applyExternalForce(b, index, force, origin + R @ point, p.WORLD_FRAME, physicsClientId=c)
        self._forces.clear()
        p.stepSimulation(physicsClientId=c)

    def apply_force(self, link: str, force: np.ndarray, point: np.ndarray) -> None:
        # Resolved to world coordinates in `step`, as PyBullet forgets external forces after each step.
        self._forces.append((self._link_index[link], np.array(force, dtype=float), np.array(point, dtype=float)))

    def contacts(self) -> dict[str, FootContact]:
        touching: dict[int, list[tuple[Any, ...]]] = {}
        for point in p.getContactPoints(bodyA=self._body, physicsClientId=self._client):  # both feet, one call
            # Bullet keeps manifold points until they separate by its breaking threshold; a point
            # apart (distance > 0) and carrying no force is not a touch.
            if point[8] <= 0.0 or point[9] > 0.0:
                touching.setdefault(point[3], []).append(point)
        return {side: _foot_contact(touching.get(foot, [])) for side, foot in self._foot_index.items()}

    def move_box(self, index: int, center: np.ndarray) -> None:
        p.resetBasePositionAndOrientation(self._boxes[index], list(center), [0.0, 0.0, 0.0, 1.0], physicsClientId=self._client)

    def version(self) -> str:
        return metadata.version("pybullet")

    def settings(self) -> dict[str, object]:
        engine = p.getPhysicsEngineParameters(physicsClientId=self._client)
        return {
            "dt": self.dt,
            "solver": "btMultiBodyConstraintSolver (sequential impulse)",
            "num_solver_iterations": engine["numSolverIterations"],
            "contact_erp": self.contact_erp,
            "num_sub_steps": engine["numSubSteps"],
            "friction": "the surface's (foot 1 x surface, Bullet's product)",
            "spinning_friction": self.robot.foot_torsional_friction,
            "rolling_friction": 0.0,
            "restitution": 0.0,
        }

    def close(self) -> None:
        if p.isConnected(self._client):
            p.disconnect(self._client)

    # PyBullet's model queries use base coordinates u = [angular, linear velocity of the torso CoM],
    # both in the torso's inertial frame (checked against Pinocchio to 1e-15).

    def _velocity_map(self) -> np.ndarray:
        """T with u = T v_pinocchio."""
        Ri_T = rotation_from_xyzw(self._com_local_quat[0]).T
        T = np.eye(6 + len(self._joints))
        T[:3, :3] = 0.0
        T[:3, 3:6] = Ri_T
        T[3:6, :3] = Ri_T
        T[3:6, 3:6] = -Ri_T @ _skew(self._com_local[0])
        return T

    def _joint_positions(self) -> list[float]:
        return [s[0] for s in p.getJointStates(self._body, self._joints, physicsClientId=self._client)]

    def mass_matrix(self) -> np.ndarray:
        M = np.array(p.calculateMassMatrix(self._body, self._joint_positions(), physicsClientId=self._client))
        T = self._velocity_map()
        return T.T @ M @ T

    def gravity_torques(self) -> np.ndarray:
        _, com_quat, _, _ = self._com_state(BASE)
        # Minus gravity per unit mass, in the torso inertial frame that PyBullet's Jacobians use.
        up = rotation_from_xyzw(com_quat).T @ -self.world.gravity_vector
        q_joints = self._joint_positions()
        zeros = [0.0] * len(q_joints)
        g = np.zeros(6 + len(q_joints))
        g[3:6] = self._masses[0] * up  # the torso CoM's Jacobian is the identity on u's linear part
        for link in self._links[1:]:
            # calculateJacobian takes the point from the URDF link frame's origin (not from the CoM, as
            # documented) along the axes of the link's inertial frame, which PyBullet turns to the
            # inertia's principal axes: the CoM's offset there is R_inertial^T com_local.
            com = self._com_local_R_T[link + 1] @ self._com_local[link + 1]
            J, _ = p.calculateJacobian(self._body, link, list(com), q_joints, zeros, zeros, physicsClientId=self._client)
            g += self._masses[link + 1] * np.array(J).T @ up
        return self._velocity_map().T @ g

    def total_mass(self) -> float:
        return float(self._masses.sum())

    def center_of_mass(self) -> np.ndarray:
        positions = np.array([self._com_state(link)[0] for link in self._links])
        return self._masses @ positions / self._masses.sum()

    def link_inertia(self, link: str) -> tuple[float, np.ndarray, np.ndarray]:
        index = self._link_index[link]
        com, com_quat, _, _ = self._com_state(index)
        R = rotation_from_xyzw(com_quat)
        return float(self._masses[index + 1]), com, R @ np.diag(self._inertia_diagonals[index + 1]) @ R.T

    def link_state(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        index = self._link_index[link]
        com, com_quat, com_velocity, angular = self._com_state(index)
        origin, _ = self._link_frame(index, com, com_quat)
        return origin, com_velocity + _cross(angular, origin - com)
