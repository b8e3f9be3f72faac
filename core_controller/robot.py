"""The biped, described once. Every model (Pinocchio, each engine) is loaded from `to_urdf()`.

Masses are the paper's; lengths are ours (the paper gives none): 0.45 m thigh and shank, 0.2 m hip
width, and a torso whose CoM sits 0.25 m above the hip line, so that the standing CoM is 0.9 m
high with the knees bent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

STANDARD_GRAVITY = 9.81  # [m/s^2] the one value the planner, every engine and the validation use
Side = Literal["left", "right"]
SIDES: tuple[Side, ...] = get_args(Side)
JOINTS_PER_LEG = ("hip_roll", "hip_pitch", "knee")


def joint_name(side: str, joint: str) -> str:
    return f"{side}_{joint}"


ACTUATED_JOINTS: tuple[str, ...] = tuple(joint_name(s, j) for s in SIDES for j in JOINTS_PER_LEG)


def foot_link(side: str) -> str:
    return f"{side}_foot"


def shank_link(side: str) -> str:
    return f"{side}_shank"


@dataclass(frozen=True)
class Link:
    """A rigid body: a box of `size` whose centre (and CoM) is at `com` in the link frame."""

    mass: float
    size: tuple[float, float, float]
    com: tuple[float, float, float]

    def inertia(self) -> tuple[float, float, float]:
        x, y, z = self.size
        m = self.mass / 12.0
        return m * (y * y + z * z), m * (x * x + z * z), m * (x * x + y * y)


@dataclass(frozen=True)
class BipedDescription:
    torso_mass: float = 15.1
    hip_mass: float = 2.3
    thigh_mass: float = 3.5
    shank_mass: float = 1.1
    foot_mass: float = 0.05
    torso_size: tuple[float, float, float] = (0.2, 0.3, 0.5)
    torso_com_height: float = 0.25
    hip_width: float = 0.2
    thigh_length: float = 0.45
    shank_length: float = 0.45
    foot_radius: float = 0.02
    limb_width: float = 0.06
    # Joint limits [rad] and effort [N*m]; the engines enforce them, the controller does not plan with them.
    hip_roll_range: tuple[float, float] = (-0.8, 0.8)
    hip_pitch_range: tuple[float, float] = (-2.0, 1.2)
    knee_range: tuple[float, float] = (0.0, 2.5)
    max_torque: float = 300.0
    max_joint_velocity: float = 30.0
    name: str = "passive_foot_biped"
    # The foot's Coulomb friction is the surface's (docs/design.md §5); its torsional friction
    # torque = coefficient [m] x normal force.
    # 0.05 m is a foot of ~10 cm across; a smaller one lets the torso yaw more (docs/design.md §2).
    foot_torsional_friction: float = 0.05

    def links(self) -> dict[str, Link]:
        w = self.limb_width
        links = {"torso": Link(self.torso_mass, self.torso_size, (0.0, 0.0, self.torso_com_height))}
        for side in SIDES:
            links[f"{side}_hip"] = Link(self.hip_mass, (0.1, 0.1, 0.1), (0.0, 0.0, 0.0))
            links[f"{side}_thigh"] = Link(self.thigh_mass, (w, w, self.thigh_length), (0.0, 0.0, -self.thigh_length / 2))
            links[shank_link(side)] = Link(self.shank_mass, (w, w, self.shank_length), (0.0, 0.0, -self.shank_length / 2))
            d = 2 * self.foot_radius
            links[foot_link(side)] = Link(self.foot_mass, (d, d, d), (0.0, 0.0, 0.0))
        return links

    def joint_range(self, joint: str) -> tuple[float, float]:
        """Limits of a joint kind (hip_roll, hip_pitch, knee)."""
        return {"hip_roll": self.hip_roll_range, "hip_pitch": self.hip_pitch_range, "knee": self.knee_range}[joint]

    def actuated_joint_range(self, name: str) -> tuple[float, float]:
        """Limits of an actuated joint by its full name, e.g. left_knee."""
        return self.joint_range(name.split("_", 1)[1])

    def to_urdf(self) -> str:
        links = self.links()
        parts = [f'<?xml version="1.0"?>\n<robot name="{self.name}">']
        for name, link in links.items():
            parts.append(_link_xml(name, link, is_foot=name.endswith("_foot"), foot_radius=self.foot_radius))
        for side in SIDES:
            y = self.hip_width / 2 if side == "left" else -self.hip_width / 2
            chain = [
                ("hip_roll", "torso", f"{side}_hip", (0.0, y, 0.0), "1 0 0"),
                ("hip_pitch", f"{side}_hip", f"{side}_thigh", (0.0, 0.0, 0.0), "0 1 0"),
                ("knee", f"{side}_thigh", shank_link(side), (0.0, 0.0, -self.thigh_length), "0 1 0"),
            ]
            for joint, parent, child, xyz, axis in chain:
                lo, hi = self.joint_range(joint)
                parts.append(
                    f'  <joint name="{joint_name(side, joint)}" type="revolute">\n'
                    f'    <parent link="{parent}"/><child link="{child}"/>\n'
                    f'    <origin xyz="{_v(xyz)}" rpy="0 0 0"/><axis xyz="{axis}"/>\n'
                    f'    <limit lower="{lo}" upper="{hi}" effort="{self.max_torque}" velocity="{self.max_joint_velocity}"/>\n'
                    f'    <dynamics damping="0" friction="0"/>\n'
                    f"  </joint>"
                )
            parts.append(
                f'  <joint name="{side}_ankle_fixed" type="fixed">\n'
                f'    <parent link="{shank_link(side)}"/><child link="{foot_link(side)}"/>\n'
                f'    <origin xyz="0 0 {-self.shank_length}" rpy="0 0 0"/>\n'
                f"  </joint>"
            )
        parts.append("</robot>\n")
        return "\n".join(parts)


def _v(xyz: tuple[float, ...]) -> str:
    return " ".join(f"{c:.6g}" for c in xyz)


def _link_xml(name: str, link: Link, is_foot: bool, foot_radius: float) -> str:
    ixx, iyy, izz = link.inertia()
    com = _v(link.com)
    shape = f'<sphere radius="{foot_radius}"/>' if is_foot else f'<box size="{_v(link.size)}"/>'
    # Only the feet collide: the engines then agree on what touches the ground.
    collision = f'    <collision><origin xyz="{com}"/><geometry>{shape}</geometry></collision>\n' if is_foot else ""
    return (
        f'  <link name="{name}">\n'
        f'    <inertial><origin xyz="{com}" rpy="0 0 0"/><mass value="{link.mass}"/>'
        f'<inertia ixx="{ixx:.8g}" ixy="0" ixz="0" iyy="{iyy:.8g}" iyz="0" izz="{izz:.8g}"/></inertial>\n'
        f'    <visual><origin xyz="{com}"/><geometry>{shape}</geometry></visual>\n'
        f"{collision}"
        f"  </link>"
    )
