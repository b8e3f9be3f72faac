"""Operational-space tasks. Each gives its Jacobian J, drift Jdot*v and a PD acceleration command
u = acc_ff + kp * e + kd * edot (paper eq. 6)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from .dynamics import Kinematics, PointKinematics


@dataclass(frozen=True)
class Gains:
    kp: float
    kd: float

    def __post_init__(self) -> None:
        if self.kp < 0 or self.kd < 0:
            raise ValueError(f"gains must be non-negative, got kp={self.kp}, kd={self.kd}")


@dataclass
class Reference:
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray


class Task(ABC):
    dim: int

    def __init__(self, gains: Gains):
        self.gains = gains

    @abstractmethod
    def point(self, kin: Kinematics) -> PointKinematics:
        """Current value, rate, Jacobian and drift of the task coordinates."""

    def error(self, kin: Kinematics, ref: Reference) -> tuple[np.ndarray, np.ndarray]:
        p = self.point(kin)
        return ref.pos - p.pos, ref.vel - p.vel

    def command(self, kin: Kinematics, ref: Reference) -> np.ndarray:
        e, edot = self.error(kin, ref)
        return ref.acc + self.gains.kp * e + self.gains.kd * edot


class ComHeightTask(Task):
    dim = 1

    def point(self, kin: Kinematics) -> PointKinematics:
        c = kin.com
        return PointKinematics(c.pos[2:], c.vel[2:], c.J[2:], c.dJv[2:])


class TorsoTiltTask(Task):
    """Torso [pitch, roll] held level, yaw left free (paper: desired pitch and roll are constants, 0).

    Rows: world angular velocity y, x. The error is the rotation vector of the smallest rotation
    that brings the torso's up axis z_b back to world z: axis z_b x e_z, angle acos(z_b . e_z)."""

    dim = 2
    _rows = [1, 0]

    def point(self, kin: Kinematics) -> PointKinematics:
        w = kin.torso_angular
        return PointKinematics(np.zeros(2), w.vel[self._rows], w.J[self._rows], w.dJv[self._rows])

    def error(self, kin: Kinematics, ref: Reference) -> tuple[np.ndarray, np.ndarray]:
        a, b, c = kin.torso_rotation[:, 2]
        s = math.hypot(a, b)
        k = math.atan2(s, c) / s if s > 1e-12 else 1.0
        return np.array([-a * k, b * k]), ref.vel - kin.torso_angular.vel[self._rows]


class FootPositionTask(Task):
    dim = 3

    def __init__(self, gains: Gains, side: str):
        super().__init__(gains)
        self.side = side

    def point(self, kin: Kinematics) -> PointKinematics:
        return kin.feet[self.side]


def heading(R: np.ndarray) -> float:
    return math.atan2(R[1, 0], R[0, 0])
