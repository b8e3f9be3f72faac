"""Foot placement planner (paper eqs. 11-12), re-evaluated every tick of the swing.

    rho = xi + lambda * xidot + w_side,   lambda = 1 / omega,   omega = sqrt((g + zddot) / z)

xi is the CoM's horizontal position. Pure eq. (11) sends both feet to the same capture point when
stepping in place (the CoM hovers between the feet, so consecutive targets coincide and the legs
collide); w_side = +-step_width along the heading's lateral axis keeps the left foot left and the
right foot right, and the CoM sways between them. The target is then clamped to the reachable
set |r_foot - r_torso| <= l with r_foot on the plane of the stance foot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from .robot import STANDARD_GRAVITY

ReachOrigin = Literal["torso", "hip"]
REACH_ORIGINS: tuple[ReachOrigin, ...] = get_args(ReachOrigin)


@dataclass(frozen=True)
class PlannerParams:
    step_width: float = 0.08  # [m] lateral offset of each foot from the capture point
    max_reach: float = 0.88  # [m] l of eq. 12: torso origin to foot
    gravity: float = STANDARD_GRAVITY
    min_vertical_acceleration: float = -0.8  # [g] clamp on zddot so that omega stays real
    # Raibert-style bias, not in the paper: rho += velocity_gain * (v_stride - v_des), with
    # v_stride the CoM velocity averaged over the last stride (two steps, so the lateral sway
    # cancels) and v_des (forward, lateral) in the heading frame. 0 is the paper's planner.
    velocity_gain: float = 0.0  # [s]
    desired_velocity: tuple[float, float] = (0.0, 0.0)  # [m/s]
    # Station keeping, not in the paper: rho += position_gain * (xi - xi_home), xi_home the CoM's
    # starting point. Eq. (11) alone regulates velocity, not position, so the CoM wanders
    # (docs/design.md §4). 0 is the paper's planner.
    position_gain: float = 0.1
    # Walking, not in the paper: the station-keeping home moves at this velocity (world x, y), so the
    # CoM is pulled along it and eq. (11) places the feet to follow; (0, 0) steps in place. The
    # scenario's `walk_velocity` sets it (docs/design.md §4).
    commanded_velocity: tuple[float, float] = (0.0, 0.0)  # [m/s]
    # An option that widens the push envelope (not in the paper; "torso" is the paper's): the
    # reachable set centred on the swing leg's own hip. At the standing height |r_foot - r_torso|
    # <= 0.88 m allows only 0.11 m horizontally, the leg's own reach ~0.2 m. `make sweep` maps the
    # push envelope with it too (sweep id hip-reach).
    reach_origin: ReachOrigin = "torso"

    def __post_init__(self) -> None:
        if self.step_width < 0 or self.max_reach <= 0:
            raise ValueError("planner: step_width must be >= 0 and max_reach > 0")
        if any(self.commanded_velocity) and self.position_gain <= 0:
            raise ValueError("planner.commanded_velocity needs planner.position_gain > 0: the moving home is what the CoM follows")
        if self.reach_origin not in REACH_ORIGINS:
            raise ValueError(f"planner.reach_origin must be one of {REACH_ORIGINS}, got {self.reach_origin!r}")


def capture_point(com_xy: np.ndarray, com_vel_xy: np.ndarray, com_z: float, com_zdd: float, p: PlannerParams) -> np.ndarray:
    omega = math.sqrt(max(p.gravity + com_zdd, (1 + p.min_vertical_acceleration) * p.gravity) / com_z)
    return com_xy + com_vel_xy / omega


class StrideVelocity:
    """CoM velocity averaged over the last complete stride, updated at each touchdown."""

    def __init__(self) -> None:
        self._touchdowns: list[tuple[float, np.ndarray]] = []
        self.value = np.zeros(2)

    def touchdown(self, t: float, com_xy: np.ndarray) -> None:
        self._touchdowns = [*self._touchdowns[-2:], (t, com_xy.copy())]
        if len(self._touchdowns) == 3:
            (t0, c0), (t1, c1) = self._touchdowns[0], self._touchdowns[2]
            self.value = (c1 - c0) / (t1 - t0)


def reach_origin(
    torso_position: np.ndarray, torso_rotation: np.ndarray, side_sign: float, hip_width: float, p: PlannerParams
) -> np.ndarray:
    """The centre of the reachable disc: the torso's origin (the paper's) or the swing leg's hip."""
    if p.reach_origin == "torso":
        return torso_position
    return torso_position + torso_rotation @ np.array([0.0, side_sign * hip_width / 2, 0.0])


def foot_target(
    com_xy: np.ndarray,
    com_vel_xy: np.ndarray,
    stride_velocity: np.ndarray,
    home_xy: np.ndarray,
    com_z: float,
    com_zdd: float,
    side_sign: float,
    heading: float,
    reach_origin: np.ndarray,
    stance_foot: np.ndarray,
    p: PlannerParams,
) -> np.ndarray:
    """Target (x, y) for the swing foot; side_sign is +1 for the left foot, -1 for the right."""
    c, s = math.cos(heading), math.sin(heading)
    forward, lateral = np.array([c, s]), np.array([-s, c])
    rho = capture_point(com_xy, com_vel_xy, com_z, com_zdd, p) + side_sign * p.step_width * lateral
    if p.velocity_gain:
        desired = p.desired_velocity[0] * forward + p.desired_velocity[1] * lateral
        rho = rho + p.velocity_gain * (stride_velocity - desired)
    if p.position_gain:
        rho = rho + p.position_gain * (com_xy - home_xy)
    return clamp_to_reach(rho, reach_origin, stance_foot[2], p.max_reach)


def clamp_to_reach(target_xy: np.ndarray, origin: np.ndarray, ground_z: float, reach: float) -> np.ndarray:
    """The point of the disc {|r - origin| <= reach, r on the ground plane} nearest the target."""
    height = origin[2] - ground_z
    radius = math.sqrt(max(reach * reach - height * height, 0.0))
    offset = target_xy - origin[:2]
    distance = math.hypot(offset[0], offset[1])
    if distance <= radius:
        return target_xy
    return origin[:2] + offset * (radius / distance)
