"""The reference engine: rigid contact, the exact Coulomb cone, solved to a stated tolerance
(`backends.rigid_contact`, docs/design.md §5.1), on the robot's own Pinocchio model.

Translation notes: the model is `core_controller.dynamics.BipedModel`'s, built from the same URDF,
so the contract's state is Pinocchio's with the joints in `ACTUATED_JOINTS` order; its mass matrix,
gravity and kinematics are the validation's answer by construction. Gravity is the world's vector
(tilted for an incline). Joint position limits are the URDF's; torques are held within the robot's
effort limit (`Backend.actuated`), joint velocities are not limited. `apply_force` maps the force
through the point's Jacobian at the state the next step starts from, for that step only.

Contact: each foot is a sphere; per foot, one point contact with each surface within
CONTACT_MARGIN of it (the ground, and each box: the box's nearest point and its face, edge or corner
normal; `backends.surfaces`), with that surface's friction coefficient, exactly, and the robot's
torsional friction (`foot_torsional_friction` x normal force) as a spin row of the same solve, not
a torque added beside it. A foot reports contact when one of its contacts pushed in the step (a
normal impulse above the solver's tolerance); its force is the step's impulses over dt, its point
the surface's. A step depends on (q, v, tau) alone: nothing is kept from one step to the next.
"""

from __future__ import annotations

from importlib import metadata

import numpy as np
import pinocchio as pin

from core_controller.dynamics import BipedModel
from core_controller.robot import ACTUATED_JOINTS, SIDES, RobotDescription

from .base import Backend, FootContact, World
from .introspection import Introspection
from .point_contact import Contact, feet_contacts
from .rigid_contact import LWA, PointContact, RigidContactStep
from .settings import ReferenceSettings
from .surfaces import GROUND, near_surfaces

# [m] a surface farther than this from a foot is no contact this step: a foot reaches it within a
# step only faster than 2.5 m/s at dt = 4 ms. A nearer one that the step does not reach pushes nothing.
CONTACT_MARGIN = 0.01
LIMIT_MARGIN = 0.1  # [rad] likewise of a joint to its limit (25 rad/s at 4 ms)


class ReferenceBackend(Backend, Introspection):
    name = "reference"
    package = "pin"

    def __init__(self, robot: RobotDescription, world: World, dt: float, settings: ReferenceSettings = ReferenceSettings()):
        super().__init__(robot, world, dt)
        self.biped = biped = BipedModel(robot)
        self.options = settings
        biped.model.gravity.linear[:] = world.gravity_vector
        self.stepper = RigidContactStep(biped.model, dt, settings, LIMIT_MARGIN)
        self._foot_joints = {side: biped.model.frames[frame].parentJoint for side, frame in biped.foot_frame.items()}
        self._box_centers = np.array([box.center for box in world.boxes], float).reshape(-1, 3)
        self._box_halves = np.array([box.size for box in world.boxes], float).reshape(-1, 3) / 2
        self._frictions = {GROUND: world.ground_friction, **{i: box.friction for i, box in enumerate(world.boxes)}}
        self._applied = np.zeros(biped.nv)  # generalized, from apply_force, for the next step
        self._tau = np.zeros(biped.nv)
        self._contacts: list[Contact] = []
        self.solves = self.iterations = self.steps = 0
        self.set_state(*self._rest())

    def _rest(self) -> tuple[np.ndarray, np.ndarray]:
        q = np.zeros(7 + len(ACTUATED_JOINTS))
        q[6] = 1.0
        return q, np.zeros(6 + len(ACTUATED_JOINTS))

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        self._q, self._v = self.biped.to_pinocchio(np.asarray(q, float), np.asarray(v, float))
        self._contacts = []
        self._placed = False

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        q, v = np.empty(7 + len(ACTUATED_JOINTS)), np.empty(6 + len(ACTUATED_JOINTS))
        q[:7], v[:6] = self._q[:7], self._v[:6]
        q[7:], v[6:] = self._q[self.biped.q_index], self._v[self.biped.v_index]
        return q, v

    def _data(self) -> pin.Data:
        """Kinematics at the current configuration, computed once per state."""
        if not self._placed:
            self.stepper.place(self._q)
            self._placed = True
        return self.stepper.data

    def step(self, tau: np.ndarray) -> None:
        data = self._data()
        self._tau[self.biped.v_index] = self.actuated(tau)
        contacts, sides = [], []
        radius, spin = self.robot.foot_radius, self.robot.foot_torsional_friction
        for side in SIDES:
            center = data.oMf[self.biped.foot_frame[side]].translation
            for near in near_surfaces(center, radius, self._box_centers, self._box_halves, CONTACT_MARGIN):
                contacts.append(
                    PointContact(self._foot_joints[side], near.point, near.normal, near.gap, self._frictions[near.surface], spin)
                )
                sides.append(side)
        result = self.stepper.step(self._q, self._v, self._tau + self._applied, contacts)
        self._q, self._v = result.q, result.v
        self._q[3:7] /= np.linalg.norm(self._q[3:7])
        self._placed = False
        self._applied[:] = 0.0
        self.steps, self.solves, self.iterations = self.steps + 1, self.solves + result.solves, self.iterations + result.iterations
        self._contacts = [
            Contact(side, frame @ impulse / self.dt, contact.normal, contact.point, float(impulse[2]) / self.dt)
            for side, contact, impulse, frame in zip(sides, contacts, result.impulses, result.frames)
            if impulse[2] > self.options.tolerance
        ]

    def contacts(self) -> dict[str, FootContact]:
        return feet_contacts(self._contacts)

    def apply_force(self, link: str, force: np.ndarray, point: np.ndarray) -> None:
        m, data = self.biped.model, self._data()
        frame = m.frames[m.getFrameId(link)]
        at = pin.SE3(np.eye(3), frame.placement.act(np.asarray(point, float)))
        J = pin.getFrameJacobian(m, data, frame.parentJoint, at, LWA)[:3]
        self._applied += J.T @ np.asarray(force, float)

    def move_box(self, index: int, center: np.ndarray) -> None:
        self._box_centers[index] = center

    def version(self) -> str:
        return metadata.version("pin")

    def settings(self) -> dict[str, object]:
        return {
            "dt": self.dt,
            "solver": self.options.solver,
            "tolerance": self.options.tolerance,
            "pgs_max_iterations": self.options.pgs_max_iterations,
            "admm_max_iterations": self.options.admm_max_iterations,
            "contact": "rigid, velocity-level time stepping, the gap over dt on the normal row",
            "friction": "the exact Coulomb cone (De Saxce NCP), the surface's coefficient",
            "torsional_friction": "a spin row of the same solve, bounded by coefficient x normal impulse",
            "joint_limits": "position, JointLimitConstraintModel",
            "integrator": "semi-implicit Euler on the configuration manifold",
            "iterations_per_step": self.iterations / self.steps if self.steps else 0.0,
            "solves_per_step": self.solves / self.steps if self.steps else 0.0,
            "fallback_solves": self.stepper.fallbacks,
        }

    def mass_matrix(self) -> np.ndarray:
        order = np.concatenate([np.arange(6), self.biped.v_index])
        return self.biped.mass_matrix(self._q)[np.ix_(order, order)]

    def gravity_torques(self) -> np.ndarray:
        return self.biped.gravity(self._q)[np.concatenate([np.arange(6), self.biped.v_index])]

    def total_mass(self) -> float:
        return self.biped.mass

    def center_of_mass(self) -> np.ndarray:
        return self.biped.com(self._q)

    def link_inertia(self, link: str) -> tuple[float, np.ndarray, np.ndarray]:
        """Pinocchio merges the links welded to a joint's body into it: the whole body's inertia
        is the first of its links', the others' none (validation adds a body's links up)."""
        m, d = self.biped.model, self.biped.data
        pin.forwardKinematics(m, d, self._q)
        joint = m.frames[m.getFrameId(link)].parentJoint
        first = next(f.name for f in m.frames if f.type == pin.FrameType.BODY and f.parentJoint == joint)
        placement, inertia = d.oMi[joint], m.inertias[joint]
        if link != first:
            return 0.0, placement.act(inertia.lever), np.zeros((3, 3))
        R = placement.rotation
        return float(inertia.mass), placement.act(inertia.lever), R @ inertia.inertia @ R.T

    def link_state(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        m, d = self.biped.model, self.biped.data
        pin.forwardKinematics(m, d, self._q, self._v)
        frame = m.getFrameId(link)
        placement = pin.updateFramePlacement(m, d, frame)
        return placement.translation.copy(), pin.getFrameVelocity(m, d, frame, LWA).linear.copy()
