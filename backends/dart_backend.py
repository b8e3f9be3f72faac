"""DART adapter (dartpy).

Translation notes: the URDF is loaded with DartLoader from an absolute path (relative paths fail
silently) with a floating root, so the root joint is a FreeJoint whose child frame is the torso
link frame. Its positions are [rotation vector, translation]; its velocities in dartpy 6.20 are
[angular, linear] of the torso frame origin, both in the WORLD frame (checked against the body
node's world velocities), so the base block maps as v_dart = [[0, R], [R, 0]] v_pinocchio. The
URDF's fixed ankles become WeldJoints, so the feet stay bodies of their own; joints are found by
name. DART leaves joint limits off: they are switched on, which enforces the URDF's position AND
velocity limits. `World.step` clears joint forces (so torques are set every step) and external
forces (so `apply_force` acts for exactly one step). Sleeping bodies (on by default) are off.

Contact: rigid LCP contacts (BoxedLcpConstraintSolver; `DartSettings.lcp_solver` "dantzig", DART's
default: Dantzig with PGS where it fails, or "pgs": PGS alone), a friction pyramid of two tangent
directions. Friction (docs/design.md §5): DART gives a pair min(foot, surface), so the feet get
the largest surface coefficient of the world and the pair has exactly the surface's. DART has no torsional
friction (no such contact row or surface property in 6.20; DART issue #473), so the adapter
adds the robot's `foot_torsional_friction` as a Coulomb torque about the contact normal
(`_torsional_friction`; `torsional_friction=False` shows DART without it), bounded by the last
step's contact forces, which `set_state` clears: the first step from a restored state has none.
Collision detector (`DartSettings.collision_detector`): ODE by default. ODE, FCL and DART's own
give the same sphere-box contacts (on a face and on an edge); Bullet misses the sphere resting on
a box edge. Penetration is corrected down to `contact_slop`, not to zero (see
`_set_contact_error_allowance`). The ground is a static box whose top face is z = 0. Only the feet
have collision shapes and self-collision is off, so the feet touch the world, not each other.
"""

from __future__ import annotations

import ctypes
from importlib import metadata
from typing import Any

import dartpy as dart
import numpy as np

from core_controller.robot import SIDES, RobotDescription

from .base import Backend, FootContact, World
from .coordinates import as_slice, rotation_from_xyzw, urdf_file
from .introspection import Introspection
from .point_contact import Contact, feet_contacts, spin_axes, spin_stopping_torque
from .settings import DartSettings

GROUND_SIZE = (200.0, 200.0, 1.0)  # [m] a slab, top face at z = 0
DETECTORS = {
    "ode": dart.collision.OdeCollisionDetector,
    "bullet": dart.collision.BulletCollisionDetector,
    "fcl": dart.collision.FCLCollisionDetector,
    "dart": dart.collision.DARTCollisionDetector,
}


def _xyzw(quat: dart.math.Quaternion) -> tuple[float, float, float, float]:
    return quat.x(), quat.y(), quat.z(), quat.w()


class DartBackend(Backend, Introspection):
    name = "dart"
    package = "dartpy"
    restored_step_tolerance = 0.05  # the yaw friction a restored state's first step lacks (above)

    def __init__(
        self,
        robot: RobotDescription,
        world: World,
        dt: float,
        settings: DartSettings = DartSettings(),
        contact_slop: float = 1e-4,
        torsional_friction: bool = True,
    ):
        super().__init__(robot, world, dt)
        self.lcp_solver, self.contact_slop = settings.lcp_solver, contact_slop
        self.torsional_friction = torsional_friction and robot.foot_torsional_friction > 0
        _set_contact_error_allowance(contact_slop)
        loader = dart.utils.DartLoader()
        with urdf_file(robot) as urdf:
            self.skeleton = loader.parseSkeleton(str(urdf))
        if self.skeleton is None:
            raise RuntimeError("DART could not load the robot's URDF")
        root = self.skeleton.getRootJoint()
        if root.getType() != "FreeJoint":
            raise RuntimeError(f"DART made the URDF root a {root.getType()}, not a FreeJoint")
        self._torso = self.skeleton.getRootBodyNode()
        joints = [self.skeleton.getJoint(name) for name in robot.joint_names]
        self._dof = np.array([joint.getIndexInSkeleton(0) for joint in joints])
        self._joint_dofs = as_slice(self._dof)
        self._forces = np.zeros(self.skeleton.getNumDofs())  # the base's entries stay zero
        for joint in joints:
            joint.setActuatorType(dart.dynamics.ActuatorType.FORCE)
            joint.setLimitEnforcement(True)
        self._feet: dict[str, Any] = {side: self.skeleton.getBodyNode(robot.foot_link(side)) for side in SIDES}
        self._contacts: list[Contact] = []
        # The feet's collision shapes, held: pybind hands back these same objects for a contact's
        # shape frame, a dict lookup instead of four calls to the body's name.
        self._foot_shapes: dict[dart.dynamics.ShapeNode, str] = {}
        for side in SIDES:
            for shape_node in self.skeleton.getBodyNode(robot.foot_link(side)).getShapeNodes():
                if shape_node.hasCollisionAspect():
                    shape_node.getDynamicsAspect().setFrictionCoeff(world.largest_friction)
                    self._foot_shapes[shape_node] = side
        self.skeleton.setSelfCollisionCheck(False)
        self.sim = self._make_world(world, dt, settings.collision_detector)

    def _make_world(self, world: World, dt: float, collision_detector: str) -> dart.simulation.World:
        """The robot, the ground and the boxes (kept in self._boxes for `move_box`) in one DART world."""
        sim = dart.simulation.World()
        sim.setTimeStep(dt)
        sim.setGravity(world.gravity_vector)
        # On by default in 6.20: bodies slower than 1 cm/s for 0.5 s are frozen, which is not physics.
        deactivation = sim.getDeactivationOptions()
        deactivation.mEnabled = False
        sim.setDeactivationOptions(deactivation)
        sim.addSkeleton(self.skeleton)
        sim.addSkeleton(_static_box("ground", (0.0, 0.0, -GROUND_SIZE[2] / 2), GROUND_SIZE, world.ground_friction))
        self._boxes = [_static_box(f"box{i}", box.center, box.size, box.friction) for i, box in enumerate(world.boxes)]
        for box_skeleton in self._boxes:
            sim.addSkeleton(box_skeleton)
        solver = sim.getConstraintSolver()
        solver.setCollisionDetector(DETECTORS[collision_detector]())
        if self.lcp_solver == "pgs":
            # dartpy cannot construct a PGS solver: the fallback's becomes the primary, and DART
            # ignores a primary that is also the secondary, so the fallback goes first.
            pgs = solver.getSecondaryBoxedLcpSolver()
            solver.setSecondaryBoxedLcpSolver(None)
            solver.setBoxedLcpSolver(pgs)
        return sim

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        R = rotation_from_xyzw(q[3:7])
        positions = np.zeros(self.skeleton.getNumDofs())
        positions[:6] = dart.dynamics.FreeJoint.convertToPositions(dart.math.Isometry3(R, q[:3]))
        positions[self._dof] = q[7:]
        velocities = np.zeros_like(positions)
        velocities[:3], velocities[3:6] = R @ v[3:6], R @ v[:3]
        velocities[self._dof] = v[6:]
        self.skeleton.setPositions(positions)
        self.skeleton.setVelocities(velocities)
        # The last step's contacts belong to a state that no longer exists.
        self.sim.getConstraintSolver().clearLastCollisionResult()
        self._contacts = []

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        # The root's transform relative to its parent, the world: the world transform itself, at
        # half the cost of getWorldTransform's binding.
        transform = self._torso.getTransform()
        R = transform.rotation()
        joints = self._joint_dofs
        positions, velocities = self.skeleton.getPositions(), self.skeleton.getVelocities()
        q, v = np.empty(7 + len(self._dof)), np.empty(6 + len(self._dof))
        q[:3], q[3:7], q[7:] = transform.translation(), _xyzw(transform.quaternion()), positions[joints]
        v[:3], v[3:6], v[6:] = R.T @ velocities[3:6], R.T @ velocities[:3], velocities[joints]
        return q, v

    def step(self, tau: np.ndarray) -> None:
        self._forces[self._joint_dofs] = self.actuated(tau)
        self.skeleton.setForces(self._forces)
        if self.torsional_friction:
            self._torsional_friction()
        self.sim.step()
        self._contacts = self._read_contacts()  # a non-finite state is caught by the runner's check

    def apply_force(self, link: str, force: np.ndarray, point: np.ndarray) -> None:
        self.skeleton.getBodyNode(link).addExtForce(np.asarray(force, float), np.asarray(point, float), False, True)

    def _read_contacts(self) -> list[Contact]:
        """Each foot contact of the last step; read once per step, each pybind call costs microseconds."""
        found = []
        for contact in self.sim.getLastCollisionResult().getContacts():
            # The contact force acts on collisionObject1's body along the normal (which points towards it).
            side = self._foot_shapes.get(contact.collisionObject1.getShapeFrame())
            force, normal = np.array(contact.force), np.array(contact.normal)  # copies: views would outlive their contact
            if side is None:
                side = self._foot_shapes.get(contact.collisionObject2.getShapeFrame())
                force, normal = -force, -normal
            if side is not None:
                found.append(Contact(side, force, normal, np.asarray(contact.point), float(force @ normal)))
        return found

    def contacts(self) -> dict[str, FootContact]:
        return feet_contacts(self._contacts)

    def _torsional_friction(self) -> None:
        """DART has no torsional friction, so the adapter supplies the robot's: about each stance
        foot's contact normal, the torque that stops the foot's spin within this step, bounded by
        foot_torsional_friction x normal force (Coulomb). Without it nothing holds the passive foot's
        yaw: the torso spins stepping in place and the robot falls (docs/design.md §2)."""
        axes = spin_axes(self._contacts)
        if not axes:
            return
        inverse_mass, velocities = self.skeleton.getInvMassMatrix(), self.skeleton.getVelocities()
        for side, (load, axis) in axes.items():
            body = self._feet[side]
            j = axis @ self.skeleton.getAngularJacobian(body)  # spin rate about the normal = j v
            torque = spin_stopping_torque(
                float(j @ velocities), float(j @ inverse_mass @ j), load, self.robot.foot_torsional_friction, self.dt
            )
            if torque is not None:
                body.addExtTorque(torque * axis, False)

    def move_box(self, index: int, center: np.ndarray) -> None:
        # The weld joint places the box; the collision detector reads its new pose at the next step.
        joint = self._boxes[index].getRootJoint()
        joint.setTransformFromParentBodyNode(dart.math.Isometry3(np.eye(3), np.asarray(center, float)))

    def version(self) -> str:
        return metadata.version("dartpy")

    def settings(self) -> dict[str, object]:
        solver = self.sim.getConstraintSolver()
        return {
            "dt": self.dt,
            "collision_detector": solver.getCollisionDetector().getType(),
            "contact_slop": self.contact_slop,
            "lcp_solver": self.lcp_solver,
            "lcp_solvers": [type(s).__name__ for s in (solver.getBoxedLcpSolver(), solver.getSecondaryBoxedLcpSolver()) if s is not None],
            "friction": "pyramid, 2 directions, the surface's (min(foot, surface), the foot's the largest)",
            "torsional_friction": "added by the adapter (DART has none)" if self.torsional_friction else "none",
            "deactivation": False,
            "integrator": "semi-implicit Euler",
        }

    def _velocity_map(self) -> np.ndarray:
        """T with v_dart = T v_pinocchio."""
        R = self._torso.getWorldTransform().rotation()
        T = np.zeros((self.skeleton.getNumDofs(), 6 + len(self._dof)))
        T[:3, 3:6], T[3:6, :3] = R, R
        T[self._dof, 6 + np.arange(len(self._dof))] = 1.0
        return T

    def mass_matrix(self) -> np.ndarray:
        T = self._velocity_map()
        return T.T @ self.skeleton.getMassMatrix() @ T

    def gravity_torques(self) -> np.ndarray:
        return self._velocity_map().T @ self.skeleton.getGravityForces()

    def total_mass(self) -> float:
        return float(self.skeleton.getMass())

    def center_of_mass(self) -> np.ndarray:
        return np.asarray(self.skeleton.getCOM())

    def link_inertia(self, link: str) -> tuple[float, np.ndarray, np.ndarray]:
        body = self.skeleton.getBodyNode(link)
        R = body.getWorldTransform().rotation()
        inertia = body.getInertia()  # its moment about the CoM, in the body frame
        return float(inertia.getMass()), np.asarray(body.getCOM()), R @ inertia.getMoment() @ R.T

    def link_state(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        body = self.skeleton.getBodyNode(link)
        return np.asarray(body.getWorldTransform().translation()), np.asarray(body.getLinearVelocity())

    def close(self) -> None:
        self.sim.removeAllSkeletons()


def _set_contact_error_allowance(depth: float) -> None:
    """ContactConstraint::setErrorAllowance, which dartpy does not bind; a static, so process-wide.

    With DART's default of 0 the penetration is corrected to exactly zero, then the next step's
    round-off lifts the foot clear, the contact drops out for one step and the robot falls onto it
    again: a standing robot loses both contacts now and then.
    """
    setter = ctypes.CDLL(dart.__file__)._ZN4dart10constraint17ContactConstraint17setErrorAllowanceEd
    setter.argtypes, setter.restype = [ctypes.c_double], None
    setter(depth)


def _static_box(name: str, center: tuple[float, float, float], size: tuple[float, float, float], friction: float) -> dart.dynamics.Skeleton:
    skeleton = dart.dynamics.Skeleton(name)
    joint, body = skeleton.createWeldJointAndBodyNodePair()
    joint.setTransformFromParentBodyNode(dart.math.Isometry3(np.eye(3), np.asarray(center, float)))
    shape_node = body.createShapeNode(dart.dynamics.BoxShape(np.asarray(size, float)))
    shape_node.createCollisionAspect()
    shape_node.createDynamicsAspect().setFrictionCoeff(friction)
    skeleton.setMobile(False)
    return skeleton
