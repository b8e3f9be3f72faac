"""Pinocchio's coordinates against an engine's: the quaternion's order, rotations, the base
velocity map, index views into an engine's arrays, and the robot as a URDF file for engines that
load one only from a path."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pinocchio as pin

from core_controller.robot import RobotDescription


def quat_xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    return np.array([q[3], q[0], q[1], q[2]])


def rotation_from_xyzw(q: np.ndarray) -> np.ndarray:
    # Pinocchio's (Eigen's) quaternion: cheaper than the same algebra in numpy.
    return pin.Quaternion(np.asarray(q, dtype=float)).normalized().toRotationMatrix()


def rotate_into_base(quat_xyzw: np.ndarray, vector: np.ndarray) -> None:
    """vector <- R^T vector in place, R the rotation of the quaternion (normalized, as
    `rotation_from_xyzw`): a world-frame vector in the base frame. On floats, in about a microsecond
    (building R and the product on numpy took four)."""
    x, y, z, w = quat_xyzw.tolist()
    scale = 1.0 / math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x * scale, y * scale, z * scale, w * scale
    vx, vy, vz = vector.tolist()
    tx, ty, tz = 2.0 * (z * vy - y * vz), 2.0 * (x * vz - z * vx), 2.0 * (y * vx - x * vy)  # t = 2 v x u
    vector[0], vector[1], vector[2] = vx + w * tx - (y * tz - z * ty), vy + w * ty - (z * tx - x * tz), vz + w * tz - (x * ty - y * tx)


def base_velocity_map(q: np.ndarray) -> np.ndarray:
    """T with v_engine = T v_pinocchio for engines whose free-joint velocity is [world linear of the
    root frame origin, angular in the body frame] (MuJoCo): T = diag(R, I, I). Mass matrices
    then map as M_pin = T^T M_engine T and generalized forces as g_pin = T^T g_engine."""
    T = np.eye(6 + len(q) - 7)
    T[:3, :3] = rotation_from_xyzw(q[3:7])
    return T


def as_slice(indices: Sequence[int] | np.ndarray) -> slice | np.ndarray:
    """Consecutive indices as a slice, which numpy reads and writes through faster than
    through an index array (and without a copy); other indices as they are."""
    array = np.asarray(indices)
    first = int(array[0]) if len(array) else 0
    return slice(first, first + len(array)) if np.array_equal(array, np.arange(first, first + len(array))) else array


@contextmanager
def urdf_file(robot: RobotDescription) -> Iterator[Path]:
    """The robot's URDF in a temporary file of this user's alone, with an absolute path (DART
    fails on relative ones), for an engine to load while the context lasts; removed after it."""
    with tempfile.TemporaryDirectory(prefix="wbos-urdf-") as directory:
        path = Path(directory, f"{robot.name}.urdf").resolve()
        path.write_text(robot.to_urdf())
        yield path
