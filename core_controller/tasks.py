"""Operational-space tasks (mink-style: one small class per task). Each gives its Jacobian J, its
drift Jdot*v and its error; the command is u = acc_ff + kp * e + kd * edot (paper eq. 6)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .dynamics import Kinematics
from .robot import Side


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
    def jacobian(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        """J and Jdot*v of the task coordinates."""

    @abstractmethod
    def error(self, kin: Kinematics, ref: Reference) -> tuple[np.ndarray, np.ndarray]:
        """e and edot against the reference."""

    def command(self, kin: Kinematics, ref: Reference) -> np.ndarray:
        e, edot = self.error(kin, ref)
        return ref.acc + self.gains.kp * e + self.gains.kd * edot


class ComHeightTask(Task):
    dim = 1

    def jacobian(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        return kin.com.J[2:], kin.com.dJv[2:]

    def error(self, kin: Kinematics, ref: Reference) -> tuple[np.ndarray, np.ndarray]:
        return ref.pos - kin.com.pos[2:], ref.vel - kin.com.vel[2:]


class TorsoTiltTask(Task):
    """Torso [pitch, roll] held level, yaw left free (the paper's desired pitch and roll are 0).

    Rows: world angular velocity y, x. The error is the rotation vector of the smallest rotation
    that brings the torso's up axis z_b back to world z: axis z_b x e_z, angle acos(z_b . e_z)."""

    dim = 2
    _rows = slice(1, None, -1)  # y, x

    def jacobian(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        return kin.torso_angular.J[self._rows], kin.torso_angular.dJv[self._rows]

    def error(self, kin: Kinematics, ref: Reference) -> tuple[np.ndarray, np.ndarray]:
        a, b, c = kin.torso_rotation[:, 2]
        s = math.hypot(a, b)
        k = math.atan2(s, c) / s if s > 1e-12 else 1.0
        return np.array([-a * k, b * k]), ref.vel - kin.torso_angular.vel[self._rows]


class FootPositionTask(Task):
    dim = 3

    def __init__(self, gains: Gains, side: Side):
        super().__init__(gains)
        self.side = side

    def jacobian(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        foot = kin.feet[self.side]
        return foot.J, foot.dJv

    def error(self, kin: Kinematics, ref: Reference) -> tuple[np.ndarray, np.ndarray]:
        foot = kin.feet[self.side]
        return ref.pos - foot.pos, ref.vel - foot.vel


@dataclass
class TaskStack:
    """The tasks' rows one under the other: the WBOS law makes J qddot + dJv = u hold."""

    J: np.ndarray
    dJv: np.ndarray
    u: np.ndarray

    @classmethod
    def zeros(cls, n_tasks: int, nv: int) -> TaskStack:
        return cls(np.zeros((n_tasks, nv)), np.zeros(n_tasks), np.zeros(n_tasks))

    def fill(self, kin: Kinematics, tasks: Sequence[tuple[Task, Reference]]) -> TaskStack:
        """Stack `tasks` (each with its reference) at this state, in order, in place."""
        row = 0
        for task, ref in tasks:
            rows = slice(row, row + task.dim)
            self.J[rows], self.dJv[rows] = task.jacobian(kin)
            self.u[rows] = task.command(kin, ref)
            row += task.dim
        return self


def heading(R: np.ndarray) -> float:
    return math.atan2(R[1, 0], R[0, 0])
