"""The QP inverse-dynamics law, the baseline beside WBOS (docs/design.md §3.1): TSID's formulation,
written in our words and solved with proxsuite's ProxQP (libtsid has no wheel here, see §3.1).

Decision variables x = [qddot (nv), f (3)], f the force of the ground on the stance foot (world frame):

    minimise   sum_i w_i |J_i qddot + Jdot_i qdot - u_i|^2           the tasks of WBOS, same u
    subject to A_b qddot + h_b = J_c,b^T f                           floating-base rows of the dynamics
               J_c qddot + Jdot_c qdot = 0                           the stance foot held still
               f_z >= min_normal_force,  |f_x|, |f_y| <= mu / sqrt(2) f_z   unilateral, inside the cone
               |A_a qddot + h_a - J_c,a^T f| <= max_torque           the torques, rows a of the dynamics

(b: the 6 floating-base rows, a: the actuated ones; A mass matrix, h = b + g.) With six tasks and one
point contact the equalities leave six free directions, the tasks' number: when no inequality binds
the QP's optimum meets every task exactly and its torques are WBOS's. When WBOS's force would pull
or slip, the QP gives up task accuracy (by the weights) instead. Knows no engine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from proxsuite import proxqp

from .dynamics import Kinematics, PointKinematics
from .tasks import TaskStack
from .wbos import contact_force, project_contact

UNBOUNDED = 1e20  # proxsuite's infinity: a bound this large is never active
FRICTION_ROWS = 5  # f_z >= min, and two facets per tangent axis of the inscribed pyramid


@dataclass(frozen=True)
class QpParams:
    # Task weights: they matter only when the tasks cannot all be met (an inequality binds).
    com_weight: float = 1.0
    posture_weight: float = 1.0
    swing_weight: float = 1.0
    min_normal_force: float = 0.0  # [N] least normal force of the ground on the stance foot
    # The friction coefficient the cone assumes: the controller is not told the ground's (a scenario's).
    friction: float = 1.0
    tolerance: float = 1e-9  # ProxQP's absolute accuracy (eps_abs)
    max_iterations: int = 1000  # ProxQP's iteration cap per tick

    def __post_init__(self) -> None:
        if min(self.com_weight, self.posture_weight, self.swing_weight) <= 0:
            raise ValueError("the QP task weights must be > 0")
        if not self.friction > 0:
            raise ValueError(f"the QP's friction coefficient must be > 0, got {self.friction}")
        if not (self.tolerance > 0 and self.max_iterations > 0):
            raise ValueError(f"the QP tolerance and iteration cap must be > 0, got {self.tolerance}, {self.max_iterations}")


class QpLaw:
    """One QP object per controller: the problem's shape never changes, each tick warm-starts from
    the last solution (walking, a tick takes about 3 iterations). A tick whose QP has no solution
    (infeasible: no force in the cone and torque in the limits holds the foot, as before a fall) or
    reaches the iteration cap is counted in `unsolved`; it sends ProxQP's last iterate's torques
    clipped to the limits, and reports the force those make (eq. 13), not the iterate's."""

    def __init__(self, params: QpParams, nv: int, n_actuated: int, task_dims: tuple[int, int, int], max_torque: float):
        self.params, self.nv, self.n_actuated = params, nv, n_actuated
        self.weights = np.repeat([params.com_weight, params.posture_weight, params.swing_weight], task_dims)
        n = nv + 3
        self.n_eq, self.n_in = (nv - n_actuated) + 3, FRICTION_ROWS + n_actuated
        self._qp = proxqp.dense.QP(n, self.n_eq, self.n_in)
        settings = self._qp.settings
        settings.eps_abs, settings.eps_rel, settings.max_iter = params.tolerance, 0.0, params.max_iterations
        settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._initialised = False
        self.unsolved = 0  # ticks without a solution
        self._H, self._g = np.zeros((n, n)), np.zeros(n)
        self._A, self._b = np.zeros((self.n_eq, n)), np.zeros(self.n_eq)
        self._C, self._l, self._u = np.zeros((self.n_in, n)), np.zeros(self.n_in), np.zeros(self.n_in)
        mu = params.friction / math.sqrt(2.0)  # the pyramid inscribed in the cone: every force it allows is in the cone
        f = slice(nv, n)
        self._C[0, f] = (0.0, 0.0, 1.0)
        self._C[1:5, f] = ((1.0, 0.0, -mu), (1.0, 0.0, mu), (0.0, 1.0, -mu), (0.0, 1.0, mu))
        self._l[:5] = (params.min_normal_force, -UNBOUNDED, 0.0, -UNBOUNDED, 0.0)
        self._u[:5] = (UNBOUNDED, 0.0, UNBOUNDED, 0.0, UNBOUNDED)
        self._max_torque = max_torque

    def solve(self, kin: Kinematics, stance: PointKinematics, tasks: TaskStack) -> tuple[np.ndarray, np.ndarray]:
        """Actuated torques (Pinocchio's order) and the stance force of this tick's QP."""
        nv, base, A = self.nv, self.nv - self.n_actuated, kin.A
        WJ = tasks.J.T * self.weights
        self._H[:nv, :nv] = WJ @ tasks.J
        self._g[:nv] = WJ @ (tasks.dJv - tasks.u)
        self._A[:base, :nv], self._A[:base, nv:] = A[:base], -stance.J[:, :base].T
        self._b[:base] = -kin.nle[:base]
        self._A[base:, :nv], self._b[base:] = stance.J, -stance.dJv
        rows = slice(FRICTION_ROWS, None)
        self._C[rows, :nv], self._C[rows, nv:] = A[base:], -stance.J[:, base:].T
        self._l[rows] = -self._max_torque - kin.nle[base:]
        self._u[rows] = self._max_torque - kin.nle[base:]
        qp = self._qp
        if self._initialised:
            qp.update(self._H, self._g, self._A, self._b, self._C, self._l, self._u)
        else:
            qp.init(self._H, self._g, self._A, self._b, self._C, self._l, self._u)
            self._initialised = True
        qp.solve()
        x = qp.results.x
        qdd, force = x[:nv], x[nv:]
        tau = A[base:] @ qdd + kin.nle[base:] - stance.J[:, base:].T @ force
        if qp.results.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED:
            return tau, force.copy()
        self.unsolved += 1
        np.clip(tau, -self._max_torque, self._max_torque, out=tau)
        return tau, contact_force(project_contact(kin.A_inv, stance.J), kin.nle, stance.dJv, tau)
