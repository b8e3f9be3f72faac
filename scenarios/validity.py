"""Validity gates (docs/design.md §7): what a state must be before any figure computed from it is
published. A run or an accuracy measurement that fails one is shown as invalid, with the gate it
failed, never as a number."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .metrics import Q_COLUMNS


@dataclass(frozen=True)
class Gates:
    quaternion: float = 1e-6  # largest | |q_base| - 1 | a state may report: Pinocchio takes the quaternion as a rotation
    speed: float = 20.0  # [m/s] of the CoM: beyond any fall from the robot's height
    joint_rate: float = 100.0  # [rad/s] three times the URDF's velocity limit: an engine that blew up, not a fast leg


GATES = Gates()


def failed_gates(q: np.ndarray, joint_rates: np.ndarray, speeds: np.ndarray, gates: Gates = GATES) -> list[str]:
    """The gates a trajectory fails: q (n x 13, the contract's order), joint rates (n x 6) and a
    linear speed per state (n) [m/s]; empty when it passes them all."""
    failed = []
    if not (np.isfinite(q).all() and np.isfinite(joint_rates).all() and np.isfinite(speeds).all()):
        return ["non-finite state"]
    norm_error = float(np.abs(np.linalg.norm(q[:, 3:7], axis=1) - 1.0).max(initial=0.0))
    if norm_error > gates.quaternion:
        failed.append(f"base quaternion norm off by {norm_error:.1e} (> {gates.quaternion:g})")
    if (fastest := float(np.max(speeds, initial=0.0))) > gates.speed:
        failed.append(f"speed {fastest:.3g} m/s (> {gates.speed:g})")
    if (rate := float(np.abs(joint_rates).max(initial=0.0))) > gates.joint_rate:
        failed.append(f"joint rate {rate:.3g} rad/s (> {gates.joint_rate:g})")
    return failed


def run_validity(ts: pd.DataFrame) -> dict[str, object]:
    """A run's gates, on its true state at every tick (the CoM's speed for the speed gate)."""
    speeds = np.linalg.norm(ts[["com_vx", "com_vy", "com_vz"]].to_numpy(dtype=float), axis=1)
    joint_rates = ts[[c for c in ts.columns if c.startswith("dq_")]].to_numpy(dtype=float)
    failed = failed_gates(ts[list(Q_COLUMNS)].to_numpy(dtype=float), joint_rates, speeds)
    return {"valid": not failed, "invalid_reasons": "; ".join(failed) or None}
