"""Drake adapter (pydrake MultibodyPlant, discrete).

Translation notes: the URDF (as a file) is parsed into a discrete MultibodyPlant (time step = dt) beside
a SceneGraph. The torso, the URDF root, becomes a free body whose QuaternionFloatingJoint has
positions [quat wxyz, xyz of the torso link frame] and velocities [angular, linear velocity of the
torso frame origin], both in the WORLD frame, so the base block maps as
v_drake = [[0, R], [R, 0]] v_pinocchio (as DART's). The fixed ankles stay welded bodies of their
own; joints and bodies are found by name. Drake's URDF parser makes actuators only from
<transmission> elements, which the URDF has none of, so one JointActuator per actuated joint is
added here, without an effort limit of Drake's (`Backend.actuated` limits the torques, as on every engine). The
URDF's position limits are enforced by the contact solver; its velocity limits are not.

Stepping: the plant's periodic discrete update is evaluated and written back to the context. The
output ports are not sampled, so the contact results are evaluated from the state and inputs of the
step being taken, before its result is written back: the same solver pass as the update (one cache
entry), the contacts of the last step as the other engines report them. (After a Simulator step
the port would solve the next step's contact problem again, for the new state.) Inputs are written
into the ports' fixed values in place (a new FixValue each step costs more): joint torques into
the actuation port; `apply_force` into the applied spatial force port, for exactly the next step.

Contact: by default point contact (`DrakeSettings.contact_model` "point"), Drake's default
point-contact material (1e6 N/m per geometry, combined in series; Hunt-Crossley dissipation 50 s/m,
or for "sap" a 0.1 s relaxation time), solved with the discrete approximation
`DrakeSettings.discrete_solver`, by default "lagged", Drake's default: the convex SAP solver,
Hunt-Crossley dissipation, the friction bound from the previous step's normal force. The settings
sweep runs the others beside it (docs/design.md §5); "tamsi" is the cheapest per step, but it is
not convex and is deprecated for removal
from Drake after 2026-09. `contact_model` "hydroelastic" makes the feet compliant hydroelastic
spheres (modulus HYDROELASTIC_MODULUS, Hunt-Crossley dissipation as above) on a rigid ground and
rigid boxes: each contact is a pressure patch, read as its total force at the patch's centroid
along its area-weighted normal; the patch's own yaw friction is small beside the added one (below).
The ground is a half space, top face z = 0; a box is a massless body welded to an anchor frame on
the world, moved by that frame's pose in the context (anchored geometry moved in the context with
SceneGraph.ChangeShape touched nothing afterwards, at its old place or its new, in Drake 1.51).
Only the feet collide, with the world and not with each other (a collision filter: Drake filters only
the collisions of bodies joined by a joint). Friction: the ground-foot (box-foot) coefficient is the scenario's surface
friction whatever Drake's combination rule, 2 a b / (a + b): the feet get the largest surface
coefficient and each surface the one that combines with it to its own (`_surface`). Drake's point
contact has no torsional friction, so the adapter adds the robot's `foot_torsional_friction` as a
Coulomb torque about the contact normal, as on DART (`_torsional_friction`;
`torsional_friction=False` shows Drake without it), bounded by the last step's contact forces, which
`set_state` clears: the first step from a restored state has none.

(Past 300 lines by these notes, which stand beside the translation they explain: the code is one
adapter, and it only translates.)
"""

from __future__ import annotations

import logging
import math
import xml.etree.ElementTree as ET
from importlib import metadata
from typing import Any

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    CollisionFilterDeclaration,
    GeometrySet,
    HalfSpace,
    ProximityProperties,
    RoleAssign,
    SceneGraph,
)
from pydrake.geometry import Box as BoxShape
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    ContactResults,
    CoulombFriction,
    ExternallyAppliedSpatialForce,
    HydroelasticContactInfo,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import FixedOffsetFrame, JacobianWrtVariable, Joint, RotationalInertia, SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from scipy.linalg.lapack import dposv

from core_controller.robot import SIDES, RobotDescription

from .base import Backend, FootContact, World
from .coordinates import rotate_into_base, rotation_from_xyzw, urdf_file
from .introspection import Introspection
from .point_contact import Contact, feet_contacts, spin_axes, spin_stopping_torque
from .settings import DrakeSettings

CONTACT_MODELS = {"point": "point", "hydroelastic": "hydroelastic_with_fallback"}  # ours -> MultibodyPlantConfig's
HYDROELASTIC_MODULUS = 5e7  # [Pa] a stiff rubber: the foot sinks about a millimetre under the robot's weight
HYDROELASTIC_RESOLUTION = 0.01  # [m] of the foot sphere's pressure-field mesh

# Said once per process on registering the ground (the robot has no deformable bodies), and on
# parsing a link of no mass, which `_merge_massless_links` then sets right.
QUIET = ("Rigid (non-deformable) half spaces", "While re-expressing as central inertia")
logging.getLogger("drake").addFilter(lambda record: not any(text in record.getMessage() for text in QUIET))


class DrakeBackend(Backend, Introspection):
    name = "drake"
    package = "drake"
    restored_step_tolerance = 0.05  # the yaw friction a restored state's first step lacks (above)

    def __init__(
        self, robot: RobotDescription, world: World, dt: float, settings: DrakeSettings = DrakeSettings(), torsional_friction: bool = True
    ):
        super().__init__(robot, world, dt)
        self.contact_model = settings.contact_model
        self.torsional_friction = torsional_friction and robot.foot_torsional_friction > 0
        builder = DiagramBuilder()
        config = MultibodyPlantConfig(
            time_step=dt,
            contact_model=CONTACT_MODELS[settings.contact_model],
            discrete_contact_approximation=settings.discrete_solver,
            use_sampled_output_ports=False,
        )
        plant, scene_graph = AddMultibodyPlant(config, builder)
        self.plant = plant
        # From a file: Drake refuses the absolute mesh paths of a URDF given as a string.
        with urdf_file(robot) as urdf:
            (self._robot_instance,) = Parser(plant).AddModels(str(urdf))
        plant.mutable_gravity_field().set_gravity_vector(world.gravity_vector)
        joints = [plant.GetJointByName(name) for name in robot.joint_names]
        for joint in joints:  # in ACTUATED_JOINTS order: the actuation vector is tau itself
            plant.AddJointActuator(joint.name(), joint, math.inf)

        self._feet: dict[str, Any] = {side: plant.GetBodyByName(robot.foot_link(side)) for side in SIDES}
        self._box_anchors = self._add_contact_world(scene_graph, world)
        plant.Finalize()
        self._diagram = builder.Build()
        self._root_context = self._diagram.CreateDefaultContext()
        self.context = context = plant.GetMyMutableContextFromRoot(self._root_context)
        self._merge_massless_links(robot.to_urdf())
        self._index_state(joints)
        nv = plant.num_velocities()
        self._actuation = plant.get_actuation_input_port().FixValue(context, np.zeros(len(joints)))
        self._applied = plant.get_applied_spatial_force_input_port().FixValue(context, [])
        self._spin = plant.get_applied_generalized_force_input_port().FixValue(context, np.zeros(nv))
        self._contact_results = plant.get_contact_results_output_port()
        self._pending: list[ExternallyAppliedSpatialForce] = []
        self._pushed = False  # the spatial force port holds a force to clear at the next step
        self._spinning = False  # the generalized force port holds a torsional friction torque
        self._foot_bodies = {body.index(): side for side, body in self._feet.items()}
        self._foot_geometries = {g: side for side, body in self._feet.items() for g in plant.GetCollisionGeometriesForBody(body)}
        self._contacts: list[Contact] = []

    def _add_contact_world(self, scene_graph: SceneGraph, world: World) -> list[FixedOffsetFrame]:
        """The feet's friction, the ground and the boxes; each box on an anchor frame that
        `move_box` moves (SceneGraph's ChangeShape moved nothing). The feet do not touch each other,
        as on the other engines: Drake filters only the collisions of bodies joined by a joint."""
        plant = self.plant
        foot_mu = world.largest_friction
        inspector = scene_graph.model_inspector()
        feet = [geometry for body in self._feet.values() for geometry in plant.GetCollisionGeometriesForBody(body)]
        scene_graph.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeWithin(GeometrySet(feet)))
        for body in self._feet.values():
            for geometry in plant.GetCollisionGeometriesForBody(body):
                properties = ProximityProperties(inspector.GetProximityProperties(geometry))
                properties.UpdateProperty("material", "coulomb_friction", CoulombFriction(foot_mu, foot_mu))
                if self.contact_model == "hydroelastic":
                    AddCompliantHydroelasticProperties(HYDROELASTIC_RESOLUTION, HYDROELASTIC_MODULUS, properties)
                scene_graph.AssignRole(plant.get_source_id(), geometry, properties, RoleAssign.kReplace)
        ground_pose = HalfSpace.MakePose([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
        plant.RegisterCollisionGeometry(plant.world_body(), ground_pose, HalfSpace(), "ground", _surface(world.ground_friction, foot_mu))
        boxes = plant.AddModelInstance("boxes")
        anchors = []
        for i, box in enumerate(world.boxes):
            anchor = plant.AddFrame(FixedOffsetFrame(f"box{i}_anchor", plant.world_frame(), RigidTransform(list(box.center))))
            body = plant.AddRigidBody(f"box{i}", boxes, SpatialInertia.Zero())
            plant.WeldFrames(anchor, body.body_frame())
            plant.RegisterCollisionGeometry(body, RigidTransform(), BoxShape(*box.size), f"box{i}", _surface(box.friction, foot_mu))
            anchors.append(anchor)
        return anchors

    def _merge_massless_links(self, urdf: str) -> None:
        """Drake's URDF parser gives a link of zero mass (Bolt's feet) a mass of 1 kg and an inertia of
        its own, with a warning. Pinocchio merges a welded link into its parent, where a massless link
        adds its rotational inertia alone; so does this, in the context: the link gets none."""
        plant, context = self.plant, self.context
        for link in ET.fromstring(urdf).iter("link"):
            mass, inertia = link.find("inertial/mass"), link.find("inertial/inertia")
            if mass is None or float(mass.get("value", "0")) != 0.0 or inertia is None:
                continue
            body = plant.GetBodyByName(str(link.get("name")))
            (joint,) = [j for j in map(plant.get_joint, plant.GetJointIndices()) if j.child_body().index() == body.index()]
            if joint.num_velocities():
                raise RuntimeError(f"the URDF's link {link.get('name')} has no mass and moves on a joint of its own")
            ixx, iyy, izz, ixy, ixz, iyz = (float(inertia.get(k, "0")) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"))
            origin = link.find("inertial/origin")
            rpy = [float(c) for c in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
            parent = joint.parent_body()
            # The link's inertia in its parent's frame: R_PL R_LI I R_LI^T R_PL^T (about any point: no mass).
            R = plant.CalcRelativeTransform(context, parent.body_frame(), body.body_frame()).rotation().matrix()
            R = R @ RollPitchYaw(rpy).ToRotationMatrix().matrix()
            own = R @ np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]) @ R.T
            M = parent.CalcSpatialInertiaInBodyFrame(context)
            J = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3() + own
            merged = RotationalInertia(J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2])
            parent.SetSpatialInertiaInBodyFrame(context, SpatialInertia.MakeFromCentralInertia(M.get_mass(), M.get_com(), merged))
            body.SetSpatialInertiaInBodyFrame(context, SpatialInertia.Zero())

    def _index_state(self, joints: list[Joint]) -> None:
        """Where the contract's q and v sit in Drake's [q, v]."""
        plant = self.plant
        self._torso = torso = plant.GetBodyByName(self.robot.torso_link)
        if not torso.is_floating_base_body():
            raise RuntimeError("Drake did not make the torso a floating body")
        nq, nv = plant.num_positions(), plant.num_velocities()
        p, w = torso.floating_positions_start(), nq + torso.floating_velocities_start_in_v()
        # The contract's q and v, gathered from Drake's [q, v] in one index each: xyz, the quaternion's
        # wxyz read as xyzw, joints; linear then angular velocity (still world frame), joint rates.
        self._q_from = np.array([p + 4, p + 5, p + 6, p + 1, p + 2, p + 3, p, *(joint.position_start() for joint in joints)])
        self._v_from = np.array([w + 3, w + 4, w + 5, w, w + 1, w + 2, *(nq + joint.velocity_start() for joint in joints)])
        self._x = np.zeros(nq + nv)

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        R = rotation_from_xyzw(q[3:7])
        x, q_at, v_at = self._x, self._q_from, self._v_from
        x[q_at], x[v_at[:3]], x[v_at[3:6]], x[v_at[6:]] = q, R @ v[:3], R @ v[3:6], v[6:]
        self.plant.SetPositionsAndVelocities(self.context, x)
        self._contacts = []  # the last step's contacts belong to a state that no longer exists

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        x = self.plant.GetPositionsAndVelocities(self.context)
        q, v = x[self._q_from], x[self._v_from]
        # Drake's discrete update lets the quaternion's norm drift and normalizes it wherever Drake
        # uses it (Drake issue #14800); Pinocchio takes it as given, so it is normalized here.
        q[3:7] /= math.sqrt(q[3:7] @ q[3:7])
        rotate_into_base(q[3:7], v[:3])  # Drake's floating body velocities are in the world frame
        rotate_into_base(q[3:7], v[3:6])
        return q, v

    def step(self, tau: np.ndarray) -> None:
        context = self.context
        self._actuation.GetMutableData().get_mutable_value().SetFromVector(self.actuated(tau))
        if self._pending or self._pushed:
            self._applied.GetMutableData().set_value(self._pending)
            self._pushed, self._pending = bool(self._pending), []
        if self.torsional_friction:
            self._torsional_friction()
        update = self.plant.EvalUniquePeriodicDiscreteUpdate(context)
        self._contacts = self._read_contacts(self._contact_results.Eval(context))
        context.SetDiscreteState(update)

    def _read_contacts(self, results: ContactResults) -> list[Contact]:
        """Each foot contact of the step being taken; read once per step, since every pybind call costs time."""
        found, feet = [], self._foot_bodies
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            # contact_force acts on body B; nhat_BA_W points from B into A.
            force, nhat = info.contact_force(), info.point_pair().nhat_BA_W
            side = feet.get(info.bodyB_index())
            if side is not None:
                found.append(Contact(side, force, -nhat, info.contact_point(), -float(force @ nhat)))
            elif (side := feet.get(info.bodyA_index())) is not None:
                found.append(Contact(side, -force, nhat, info.contact_point(), -float(force @ nhat)))
        for i in range(results.num_hydroelastic_contacts()):
            found += self._patch(results.hydroelastic_contact_info(i))
        return found

    def _patch(self, info: HydroelasticContactInfo) -> list[Contact]:
        """A hydroelastic contact as one Contact: its force on the foot at the patch's centroid, along
        its area-weighted normal. Drake's force acts on geometry M's body, the face normals point into M."""
        surface, geometries = info.contact_surface(), self._foot_geometries
        normal = sum(surface.area(f) * surface.face_normal(f) for f in range(surface.num_faces()))
        normal = normal / np.linalg.norm(normal)
        force = info.F_Ac_W().translational()
        side = geometries.get(surface.id_M())
        if side is None:
            side, force, normal = geometries.get(surface.id_N()), -force, -normal
        return [] if side is None else [Contact(side, force, normal, surface.centroid(), float(force @ normal))]

    def contacts(self) -> dict[str, FootContact]:
        return feet_contacts(self._contacts)

    def _torsional_friction(self) -> None:
        """Drake's point contact has no torsional friction, so the adapter supplies the robot's, as the
        DART adapter does: about each stance foot's contact normal (from the last step's contacts), the
        torque that stops the foot's spin within this step, bounded by foot_torsional_friction x normal
        force (Coulomb), as a generalized force J_spin^T torque for this step. Without it nothing
        holds the passive foot's yaw and the torso spins stepping in place (docs/design.md §2)."""
        axes = spin_axes(self._contacts)
        if not axes:
            if self._spinning:
                self._spin.GetMutableData().get_mutable_value().SetFromVector(np.zeros(self.plant.num_velocities()))
                self._spinning = False
            return
        plant, context = self.plant, self.context
        mass_matrix, velocities, world = plant.CalcMassMatrix(context), plant.GetVelocities(context), plant.world_frame()
        generalized = np.zeros(len(velocities))
        for side, (load, axis) in axes.items():
            frame = self._feet[side].body_frame()
            j = axis @ plant.CalcJacobianAngularVelocity(context, JacobianWrtVariable.kV, frame, world, world)
            mobility = float(j @ dposv(mass_matrix, j)[1])  # LAPACK: cheaper than numpy's solve
            torque = spin_stopping_torque(float(j @ velocities), mobility, load, self.robot.foot_torsional_friction, self.dt)
            if torque is not None:
                generalized += torque * j
        self._spin.GetMutableData().get_mutable_value().SetFromVector(generalized)
        self._spinning = True

    def apply_force(self, link: str, force: np.ndarray, point: np.ndarray) -> None:
        applied = ExternallyAppliedSpatialForce()
        applied.body_index = self.plant.GetBodyByName(link).index()
        applied.p_BoBq_B = np.asarray(point, float)
        applied.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(force, float))
        self._pending.append(applied)

    def move_box(self, index: int, center: np.ndarray) -> None:
        self._box_anchors[index].SetPoseInParentFrame(self.context, RigidTransform(np.asarray(center, float)))

    def version(self) -> str:
        return metadata.version("drake")

    def settings(self) -> dict[str, object]:
        return {
            "dt": self.dt,
            "contact_model": self.contact_model,
            "plant_contact_model": self.plant.get_contact_model().name,
            "discrete_solver": self.plant.get_discrete_contact_approximation().name.removeprefix("k").lower(),
            "point_contact": "Drake's defaults: 1e6 N/m per geometry, Hunt-Crossley 50 s/m (SAP: relaxation 0.1 s)",
            **(
                {"hydroelastic_modulus": HYDROELASTIC_MODULUS, "hydroelastic_resolution": HYDROELASTIC_RESOLUTION}
                if self.contact_model == "hydroelastic"
                else {}
            ),
            "friction": "the surface's coefficient (the feet's combined to it)",
            "torsional_friction": "added by the adapter (Drake's point contact has none)" if self.torsional_friction else "none",
        }

    def _velocity_map(self) -> np.ndarray:
        """T with v_drake = T v_pinocchio."""
        R = self._torso.EvalPoseInWorld(self.context).rotation().matrix()
        w = self._torso.floating_velocities_start_in_v()
        n = self.plant.num_positions()
        joints = len(self._v_from) - 6
        T = np.zeros((self.plant.num_velocities(), 6 + joints))
        T[w : w + 3, 3:6], T[w + 3 : w + 6, :3] = R, R
        T[self._v_from[6:] - n, 6 + np.arange(joints)] = 1.0
        return T

    def mass_matrix(self) -> np.ndarray:
        T = self._velocity_map()
        return T.T @ self.plant.CalcMassMatrix(self.context) @ T

    def gravity_torques(self) -> np.ndarray:
        # Drake's gravity force is on the right-hand side (M vdot + C = tau_g + tau): g = -tau_g.
        return -self._velocity_map().T @ self.plant.CalcGravityGeneralizedForces(self.context)

    def total_mass(self) -> float:
        return float(self.plant.CalcTotalMass(self.context, [self._robot_instance]))

    def center_of_mass(self) -> np.ndarray:
        return np.asarray(self.plant.CalcCenterOfMassPositionInWorld(self.context, [self._robot_instance]))

    def link_inertia(self, link: str) -> tuple[float, np.ndarray, np.ndarray]:
        body = self.plant.GetBodyByName(link)
        M, pose = body.CalcSpatialInertiaInBodyFrame(self.context), body.EvalPoseInWorld(self.context)
        R = pose.rotation().matrix()
        central = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        return float(M.get_mass()), pose.multiply(M.get_com()), R @ central @ R.T

    def link_state(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        body = self.plant.GetBodyByName(link)
        pose, velocity = body.EvalPoseInWorld(self.context), body.EvalSpatialVelocityInWorld(self.context)
        return np.asarray(pose.translation()), np.asarray(velocity.translational())


def _surface(friction: float, foot_friction: float) -> ProximityProperties:
    """A world surface whose pair with the feet has `friction`: Drake combines coefficients a and b as
    2 a b / (a + b), which is `friction` for b = friction a / (2 a - friction) (a >= friction)."""
    coefficient = friction * foot_friction / (2 * foot_friction - friction) if friction > 0 else 0.0
    properties = ProximityProperties()
    AddContactMaterial(properties=properties, friction=CoulombFriction(coefficient, coefficient))
    AddRigidHydroelasticProperties(properties)  # read only under hydroelastic contact
    return properties
