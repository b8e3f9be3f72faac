"""Gait: which foot stands, when stance switches, and the swing foot's reference.

Stance switches on the touchdown the backend reports (after a minimum swing time against lift-off
chatter), never on a clock, so swing time varies with the terrain. Double support is instantaneous.
Swing height follows the paper, z = alpha sin(omega_f t) above the lift-off height, or (an option)
a smooth curve tracked with its velocity and acceleration; x, y move from the lift-off point to the
(moving) planner target along a smooth step over half a period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

from .robot import Side
from .tasks import Reference

OTHER: dict[Side, Side] = {"left": "right", "right": "left"}
SwingProfile = Literal["paper", "smooth"]
PROFILES: tuple[SwingProfile, ...] = get_args(SwingProfile)


@dataclass(frozen=True)
class SwingParams:
    height: float = 0.2  # alpha [m]
    omega: float = 30.0  # omega_f [rad/s]
    min_swing_time: float = 0.05  # [s] touchdowns earlier than this are lift-off chatter
    # Past the apex the paper's sine heads for -alpha, driving the foot into the ground; the impact
    # launches the CoM upward and the stance foot then hops. The descent is clamped
    # `touchdown_depth` below the lift-off height; touchdown_depth = height is the paper's curve.
    touchdown_depth: float = 0.05
    # The paper's alpha*omega_f*cos(omega_f t) as a velocity reference asks for 6 m/s at lift-off
    # and makes the stance GRF pull on the ground; off by default, the PD tracks position only.
    velocity_feedforward: bool = False
    # Stepping down, not in the paper: a swing that has not touched down `step_down_after` seconds
    # after lift-off keeps reaching down at `step_down_speed`. The descent's clamp is relative to
    # the lift-off height, so a foot leaving a box holds its reference just at the ground beyond it,
    # hovers, and the robot tips forward and runs away (docs/design.md §4). 0 is off, the paper's swing.
    step_down_speed: float = 0.0  # [m/s]
    step_down_after: float = 0.25  # [s], later than a swing on flat ground ends
    # Not in the paper: x, y start towards the target this long after lift-off, so that the foot
    # rises before it moves on. Moving at once, a foot lifting off just before a box runs into its
    # face (docs/design.md §4). 0 is the paper's swing.
    step_delay: float = 0.03  # [s]
    # The height curve. "paper": the sine above, position tracked; clamped, it lands softly but its
    # swings are longer than the paper's. "smooth" (the default, not in the paper,
    # docs/design.md §4): tracked with its velocity and acceleration, from rest (z' = z'' = 0; a step in z'' at
    # lift-off made DART's robot hop) up to `apex_fraction` alpha and back to the lift-off height at
    # `touchdown_speed`, in the shortest time whose |z''| stays within `max_acceleration` (so the
    # swing lasts as sqrt(alpha)), then on down at that speed to the clamp. The stance foot's friction
    # need grows with z'' (the bent leg rising pushes the robot fore and aft), so the apex is low and
    # the acceleration bounded.
    profile: SwingProfile = "smooth"
    apex_fraction: float = 0.25  # of alpha
    max_acceleration: float = 50.0  # [m/s^2]
    touchdown_speed: float = 0.3  # [m/s]

    def __post_init__(self) -> None:
        if self.height <= 0 or self.omega <= 0 or self.min_swing_time < 0 or self.touchdown_depth < 0:
            raise ValueError("swing: height and omega must be > 0, min_swing_time and touchdown_depth >= 0")
        if self.step_down_speed < 0 or self.step_down_after < 0 or self.step_delay < 0:
            raise ValueError("swing: step_down_speed, step_down_after and step_delay must be >= 0")
        if self.profile not in PROFILES:
            raise ValueError(f"swing: profile must be one of {PROFILES}, got {self.profile!r}")
        if self.apex_fraction <= 0 or self.max_acceleration <= 0 or self.touchdown_speed < 0:
            raise ValueError("swing: apex_fraction and max_acceleration must be > 0, touchdown_speed >= 0")

    @property
    def nominal_duration(self) -> float:
        return math.pi / self.omega

    @property
    def smooth_duration(self) -> float:
        """[s] lift-off to the smooth curve's return: its largest |z''| is 24 apex / duration^2, at the apex."""
        return math.sqrt(24.0 * self.apex_fraction * self.height / self.max_acceleration)


def smooth_height(t: float, p: SwingParams) -> tuple[float, float, float]:
    """z, z', z'' of the smooth curve above the lift-off height, t seconds after lift-off: a bump
    64 apex (s (1 - s))^3 plus vtd D (s^3 - s^4), s = t / D, both flat (z' = z'' = 0) at lift-off; the
    second gives z' = -vtd at s = 1 and no z'' at the apex, where the bump's is -24 apex / D^2."""
    D, v = p.smooth_duration, p.touchdown_speed
    if t >= D:
        return -v * (t - D), -v, 0.0
    apex, s = p.apex_fraction * p.height, t / D
    w = s * (1 - s)
    z = apex * 64 * w**3 + v * D * (s**3 - s**4)
    dz = apex * 192 * w**2 * (1 - 2 * s) / D + v * (3 * s**2 - 4 * s**3)
    ddz = apex * 384 * w * ((1 - 2 * s) ** 2 - w) / D**2 + v * (6 * s - 12 * s**2) / D
    return z, dz, ddz


def swing_reference(t: float, liftoff: np.ndarray, target_xy: np.ndarray, p: SwingParams) -> Reference:
    """Swing foot reference t seconds after lift-off from point `liftoff` (x, y, z)."""
    T = p.nominal_duration
    s = min(max(t - p.step_delay, 0.0) / T, 1.0)
    blend, blend_rate = 0.5 * (1 - math.cos(math.pi * s)), (0.5 * math.pi / T * math.sin(math.pi * s) if s < 1 else 0.0)
    pos, vel, acc = np.empty(3), np.zeros(3), np.zeros(3)
    pos[:2] = liftoff[:2] + blend * (target_xy - liftoff[:2])
    vel[:2] = blend_rate * (target_xy - liftoff[:2])
    if p.profile == "smooth":
        lift, vel[2], acc[2] = smooth_height(t, p)
    else:
        phase = p.omega * min(t, 1.5 * T)  # descend until -alpha, then hold: touchdown ends the swing
        lift = p.height * math.sin(phase)
        if p.velocity_feedforward and t < 1.5 * T:
            vel[2] = p.height * p.omega * math.cos(phase)
    if lift < -p.touchdown_depth:
        lift, vel[2], acc[2] = -p.touchdown_depth, 0.0, 0.0
    pos[2] = liftoff[2] + lift
    if p.step_down_speed and t > p.step_down_after:
        pos[2] -= p.step_down_speed * (t - p.step_down_after)
    return Reference(pos, vel, acc)


@dataclass
class GaitState:
    stance: Side = "right"
    liftoff_time: float = 0.0
    liftoff_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    swing_durations: list[float] = field(default_factory=list)

    @property
    def swing(self) -> Side:
        return OTHER[self.stance]

    def start(self, t: float, swing_foot_pos: np.ndarray) -> None:
        self.liftoff_time, self.liftoff_pos = t, swing_foot_pos.copy()

    def update(self, t: float, swing_in_contact: bool, feet_pos: dict[Side, np.ndarray], p: SwingParams) -> bool:
        """Switch stance on touchdown of the swing foot; returns True when it switched."""
        if not swing_in_contact or t - self.liftoff_time < p.min_swing_time:
            return False
        self.switch(t, feet_pos)
        return True

    def switch(self, t: float, feet_pos: dict[Side, np.ndarray]) -> None:
        """Touchdown of the swing foot at t: it becomes the stance foot, the other one lifts off."""
        self.swing_durations.append(t - self.liftoff_time)
        self.stance = self.swing
        self.start(t, feet_pos[self.swing])
