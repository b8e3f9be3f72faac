"""Gait: which foot stands, when stance switches, and the swing foot's reference.

Stance switches on the touchdown the backend reports (after a minimum swing time against lift-off
chatter), never on a clock, so swing time varies with the terrain. Double support is instantaneous.
Swing height follows the paper, z = alpha sin(omega_f t) above the lift-off height; x, y move
from the lift-off point to the (moving) planner target along a smooth step over half a period.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import math

import numpy as np

from .tasks import Reference

OTHER = {"left": "right", "right": "left"}


@dataclass(frozen=True)
class SwingParams:
    height: float = 0.2  # alpha [m]
    omega: float = 30.0  # omega_f [rad/s]
    min_swing_time: float = 0.05  # [s] touchdowns earlier than this are lift-off chatter
    # Past the apex the paper's sine heads for -alpha, driving the foot into the ground at ~2 m/s;
    # the impact launches the CoM upward and the stance foot then hops. The descent is clamped
    # `touchdown_depth` below the lift-off height; touchdown_depth = height is the paper's curve.
    touchdown_depth: float = 0.05
    # The paper's alpha*omega_f*cos(omega_f t) as a velocity reference asks for 6 m/s at lift-off
    # and makes the stance GRF pull on the ground; off by default, the PD tracks position only.
    velocity_feedforward: bool = False
    # Stepping down, not in the paper: a swing that has not touched down `step_down_after` seconds
    # after lift-off keeps reaching down at `step_down_speed`. The descent's clamp is relative to
    # the lift-off height, so a foot leaving a 5 cm box held its reference just at the ground beyond
    # it, hovered, and the robot tipped forward and ran away. 0 is off, the paper's swing.
    step_down_speed: float = 0.0  # [m/s]
    step_down_after: float = 0.25  # [s], after the flat ground's swing (0.22 s)
    # Not in the paper: x, y start towards the target this long after lift-off, so that the foot
    # rises before it moves on. Moving at once, a foot lifting off just before a 5 cm box ran into
    # its face (DART, Drake). 0 is the paper's swing.
    step_delay: float = 0.0  # [s]

    def __post_init__(self) -> None:
        if self.height <= 0 or self.omega <= 0 or self.min_swing_time < 0 or self.touchdown_depth < 0:
            raise ValueError("swing: height and omega must be > 0, min_swing_time and touchdown_depth >= 0")
        if self.step_down_speed < 0 or self.step_down_after < 0 or self.step_delay < 0:
            raise ValueError("swing: step_down_speed, step_down_after and step_delay must be >= 0")

    @property
    def nominal_duration(self) -> float:
        return math.pi / self.omega


def swing_reference(t: float, liftoff: np.ndarray, target_xy: np.ndarray, p: SwingParams) -> Reference:
    """Swing foot reference t seconds after lift-off from point `liftoff` (x, y, z)."""
    T = p.nominal_duration
    s = min(max(t - p.step_delay, 0.0) / T, 1.0)
    blend, blend_rate = 0.5 * (1 - math.cos(math.pi * s)), (0.5 * math.pi / T * math.sin(math.pi * s) if s < 1 else 0.0)
    phase = p.omega * min(t, 1.5 * T)  # descend until -alpha, then hold: touchdown ends the swing
    pos = np.empty(3)
    pos[:2] = liftoff[:2] + blend * (target_xy - liftoff[:2])
    lift = p.height * math.sin(phase)
    clamped = lift < -p.touchdown_depth
    pos[2] = liftoff[2] + (-p.touchdown_depth if clamped else lift)
    if p.step_down_speed and t > p.step_down_after:
        pos[2] -= p.step_down_speed * (t - p.step_down_after)
    vel = np.zeros(3)
    vel[:2] = blend_rate * (target_xy - liftoff[:2])
    if p.velocity_feedforward and t < 1.5 * T and not clamped:
        vel[2] = p.height * p.omega * math.cos(phase)
    return Reference(pos, vel, np.zeros(3))


@dataclass
class GaitState:
    stance: str = "right"
    liftoff_time: float = 0.0
    liftoff_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    swing_durations: list[float] = field(default_factory=list)

    @property
    def swing(self) -> str:
        return OTHER[self.stance]

    def start(self, t: float, swing_foot_pos: np.ndarray) -> None:
        self.liftoff_time, self.liftoff_pos = t, swing_foot_pos.copy()

    def update(self, t: float, swing_in_contact: bool, feet_pos: dict[str, np.ndarray], p: SwingParams) -> bool:
        """Switch stance on touchdown of the swing foot; returns True when it switched."""
        if not swing_in_contact or t - self.liftoff_time < p.min_swing_time:
            return False
        self.switch(t, feet_pos)
        return True

    def switch(self, t: float, feet_pos: dict[str, np.ndarray]) -> None:
        """Touchdown of the swing foot at t: it becomes the stance foot, the other one lifts off."""
        self.swing_durations.append(t - self.liftoff_time)
        self.stance = self.swing
        self.start(t, feet_pos[self.swing])
