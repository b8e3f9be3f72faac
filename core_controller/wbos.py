"""Whole-body operational-space control with contact constraints (Luo et al. 2017, eqs. 1-5, 13).

Contact-constrained dynamics, stance foot held still (J_c qddot + Jdot_c qdot = 0):

    A qddot + N_c^T (b + g) + J_c^T Lambda_c Jdot_c qdot = (S N_c)^T tau

    Lambda_c = (J_c A^-1 J_c^T)^-1      Jbar_c = A^-1 J_c^T Lambda_c      N_c = I - Jbar_c J_c
    Phi      = S N_c A^-1 N_c^T S^T     SNc_bar = A^-1 N_c^T S^T Phi^+    J* = J SNc_bar
    Lambda*  = (J* Phi J*^T)^+
    tau      = J*^T Lambda* (u + J A^-1 N_c^T (b + g) + J A^-1 J_c^T Lambda_c Jdot_c qdot - Jdot qdot)

gives J qddot + Jdot qdot = u. (The printed eq. 3 has dimension typos; this is the derivation.)

Useful identity: N_c A^-1 = A^-1 N_c^T, so A^-1 N_c^T = A^-1 - Jbar_c J_c A^-1 is symmetric.
S selects the last n_actuated velocities (the floating base comes first).

Not in the paper, the unilateral guard (docs/design.md §3.2): tau and eq. (13)'s force are affine
in u, so when the normal force f_z(u) would fall below a floor f_min, the tasks are slowed to s u with
the largest s in [0, 1] that keeps f_z(s u) >= f_min (s = 0 when even u = 0 falls short). A foot the
law would pull on leaves the ground, and the law, still holding it, then flings the free leg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .linalg import solve, spd_inverse


@dataclass(frozen=True)
class WbosParams:
    # [N] the unilateral guard's floor on the normal force; None is the paper's law as printed. A tick
    # whose force stays above it runs the paper's law unchanged (docs/design.md §3.2).
    min_normal_force: float | None = 50.0

    def __post_init__(self) -> None:
        if self.min_normal_force is not None and not math.isfinite(self.min_normal_force):
            raise ValueError(f"wbos.min_normal_force must be a finite number of N or None (off), got {self.min_normal_force}")


@dataclass
class ContactProjection:
    Lambda_c: np.ndarray
    Jbar_c: np.ndarray
    A_inv_NcT: np.ndarray  # A^-1 N_c^T


def project_contact(A_inv: np.ndarray, J_c: np.ndarray) -> ContactProjection:
    A_inv_JcT = A_inv @ J_c.T
    Lambda_c = spd_inverse(J_c @ A_inv_JcT)
    Jbar_c = A_inv_JcT @ Lambda_c
    return ContactProjection(Lambda_c, Jbar_c, A_inv - Jbar_c @ A_inv_JcT.T)


def wbos_torques(
    c: ContactProjection,
    nle: np.ndarray,
    dJc_v: np.ndarray,
    J: np.ndarray,
    dJ_v: np.ndarray,
    u: np.ndarray,
    n_actuated: int,
    general: bool = False,
) -> np.ndarray:
    """Actuated torques that make the tasks J accelerate as u while the contacts of `c` hold.

    When the task set is square and S N_c has full rank (one point contact, six tasks),
    J A^-1 N_c^T S^T is invertible and tau is one 6x6 solve; `general` forces the
    pseudo-inverse form, which is what double support and redundant task sets need."""
    A_inv_NcT_St = c.A_inv_NcT[:, -n_actuated:]
    rhs = u + J @ (c.A_inv_NcT @ nle + c.Jbar_c @ dJc_v) - dJ_v
    J_A_inv_NcT_St = J @ A_inv_NcT_St
    if not general and J.shape[0] == n_actuated and c.Lambda_c.shape[0] == 3:
        return solve(J_A_inv_NcT_St, rhs)
    Phi = A_inv_NcT_St[-n_actuated:]
    J_star = J_A_inv_NcT_St @ np.linalg.pinv(Phi, rcond=1e-10, hermitian=True)
    Lambda_star = np.linalg.pinv(J_star @ Phi @ J_star.T, rcond=1e-10, hermitian=True)
    return J_star.T @ (Lambda_star @ rhs)


def pushing_scale(f_z: float, f_z_at_rest: float, min_force: float) -> float:
    """The largest s in [0, 1] with f_z(s u) = f_z_at_rest + s (f_z - f_z_at_rest) >= min_force, where
    f_z is the normal force at the tasks' u and f_z_at_rest at u = 0; 0 when none is."""
    if f_z >= min_force:
        return 1.0
    if f_z_at_rest <= min_force:
        return 0.0
    return (f_z_at_rest - min_force) / (f_z_at_rest - f_z)


def guarded_torques(
    c: ContactProjection,
    nle: np.ndarray,
    dJc_v: np.ndarray,
    J: np.ndarray,
    dJ_v: np.ndarray,
    u: np.ndarray,
    n_actuated: int,
    min_force: float | None,
) -> tuple[np.ndarray, float]:
    """`wbos_torques` for the tasks at s u, with the unilateral guard's s (1 when off or untouched)."""
    tau = wbos_torques(c, nle, dJc_v, J, dJ_v, u, n_actuated)
    if min_force is None:
        return tau, 1.0
    f_z = contact_force(c, nle, dJc_v, tau)[2]
    if f_z >= min_force:
        return tau, 1.0
    at_rest = wbos_torques(c, nle, dJc_v, J, dJ_v, np.zeros_like(u), n_actuated)
    s = pushing_scale(f_z, contact_force(c, nle, dJc_v, at_rest)[2], min_force)
    return at_rest + s * (tau - at_rest), s


def contact_force(c: ContactProjection, nle: np.ndarray, dJc_v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Force the ground exerts on the stance foot (world frame) for torques tau, eq. (13):
    f = -Lambda_c (J_c A^-1 (S^T tau - b - g) + Jdot_c qdot).

    The paper's F_c is the same expression with the opposite sign (the foot on the ground)."""
    generalized = -nle.copy()
    generalized[-tau.shape[0] :] += tau
    return -(c.Jbar_c.T @ generalized + c.Lambda_c @ dJc_v)
