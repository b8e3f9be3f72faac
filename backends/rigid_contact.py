"""One time step of rigid contact dynamics: the reference engine's physics (docs/design.md §5.1).

Time stepping at the velocity level (Moreau; Stewart and Trinkle; Anitescu and Potra), semi-implicit
Euler on the configuration manifold:

    v_free = v + dt ABA(q, v, tau)                tau: generalized forces (joint torques, applied forces)
    v+     = v_free + M^-1 J^T lambda             lambda: the constraints' impulses over the step
    q+     = q (+) dt v+                          pin.integrate

Per constraint row, the velocity sigma that the solver makes complementary to lambda:

    sigma  = J v+ + phi / dt  =  G lambda + g      G = J M^-1 J^T (Delassus),  g = J v_free + phi / dt

phi is a contact's gap on its normal row and a joint's distance to its limit on its row (zero on the
other rows), so sigma_N >= 0 says that the gap linearised to the end of the step, phi + dt v_N+, is
not negative: a gap closes exactly where the step would cross it, and a penetration (second order in
dt: the arc a point follows within one step) is taken out by the next step. That is the
stabilisation of penetration; nothing else corrects positions.

    contact i, in its frame (tangents T, normal N towards the robot), Coulomb coefficient mu:
        lambda_i in K = {|lambda_T| <= mu lambda_N}              the round cone, not a pyramid
        K  ∋  lambda_i  ⊥  sigma_i + mu |sigma_T| e_N  ∈  K*      De Saxce's NCP of Coulomb's law with
                                                                  maximum dissipation: stick (sigma_i = 0),
                                                                  slide (on the cone, opposite sigma_T,
                                                                  sigma_N = 0), or part (lambda_i = 0)
    joint limit:  0 <= lambda  ⊥  sigma >= 0
    spin of contact i (torsional friction, coefficient e [m]): sigma = n . omega, the touching body's
        rate about the normal; lambda (a torque impulse about n) in [-e lambda_N, e lambda_N]; inside
        the box sigma = 0, on a bound sigma is opposite it

A spin's box depends on its contact's lambda_N, which no set of Pinocchio's does, and Pinocchio has no
constraint for the spin row. The solver reads a constraint model for its set only (the rows, G and g
are built here), so a spin row is given the box set of a one-row `JointFrictionConstraintModel` (of
a one-joint model of its own), with the bounds set here. The problem is solved first without the
spin rows, then again with each box from the last solution's lambda_N (Tresca's friction, the bound
given, towards Coulomb's, the bound the normal's: the successive approximation of Haslinger and
Panagiotopoulos), until a solution also solves the problem with the boxes of its own lambda_N.

The iteration converges because it is a contraction: a spin's bound moves the normal impulses only
through the Delassus coupling of a torque about the normal with the normal rows, which is weak
(the feet's normals are parallel to the spin axes), so each pass moves the bounds by a small
fraction of the last move, and e (5 cm) makes it smaller still. It stops where the bounds no longer
move by more than what a solve resolves: a solve holds the velocities to the tolerance, so a
normal impulse is known to within the tolerance over the Delassus operator's least eigenvalue
(ill-conditioned when two feet's spin rows are nearly dependent, a double support on one rigid
block), and a bound, e times it, to within e times that. A bound that moved by no more than that
is at the fixed point as far as any solve at the tolerance can tell; asking more makes the passes
cycle on the solver's own round-off, never converging.

The solver is Pinocchio's PGS constraint solver, and its ADMM solver on a problem PGS does not
solve (or either alone), on the NCP (`solve_ncp`), to an absolute tolerance on the impulses' and
velocities' feasibility and their complementarity (its relative criteria off), started cold at
every step, so that a step is a function of (q, v, tau) alone. A problem that no solver solves to
the tolerance within its iterations is an error (`Unconverged`), never a step taken on an
unconverged answer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .settings import ReferenceSettings

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
ANDERSON = 4  # iterates of the ADMM's Anderson acceleration
# The ADMM's proximal parameters, tried in turn: it changes how fast ADMM converges, not to what.
# The first suits a walk's problems; on two feet's nearly dependent spin rows it can crawl, where
# the stronger one converges, or the weakest, on a slide whose rows are nearly singular (the two
# feet's spin impulses' difference moves nothing). The first is also the least conditioning it solves at.
PROXIMAL = (1e-4, 1e-3, 1e-7)
SPIN_PASSES = 20  # of the spin boxes' fixed point; each moves the bounds less (a spin barely changes a normal impulse)


def _one_joint_model() -> pin.Model:
    model = pin.Model()
    model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "spin")
    return model


BOX_MODEL = _one_joint_model()  # whose joint friction model lends a spin row its box set
BOX_DATA = BOX_MODEL.createData()


class Unconverged(RuntimeError):
    """The constraint solver did not reach its tolerance within its iterations."""


class PointContact(NamedTuple):
    """A point of the robot near a static surface, this step."""

    joint: int  # the joint whose body touches
    point: np.ndarray  # world: the surface's point nearest the body
    normal: np.ndarray  # world, unit, from the surface towards the body
    gap: float  # [m] the body's point is at point + gap * normal (negative: penetration)
    friction: float  # Coulomb coefficient
    spin_friction: float  # [m] the largest torque about the normal over the normal force; 0: none


@dataclass
class StepResult:
    q: np.ndarray
    v: np.ndarray
    impulses: list[np.ndarray]  # per contact, in its frame [T1, T2, N] [N*s]
    spin_impulses: list[float]  # per contact, about its normal [N*m*s]
    frames: list[np.ndarray]  # per contact, world_R_contact (its normal the last column)
    solves: int  # of the constraint problem this step (0 with no constraint, more with spin rows)
    iterations: int  # the solver's, summed over the solves


def contact_frame(normal: np.ndarray) -> np.ndarray:
    """A rotation whose third column is `normal` (unit); its first, the normal's cross product with
    the world axis least along it, normalised (on floats: numpy's cross costs more than the rest)."""
    nx, ny, nz = normal.tolist()
    if abs(nx) <= abs(ny) and abs(nx) <= abs(nz):
        t = (0.0, -nz, ny)  # x cross n
    elif abs(ny) <= abs(nz):
        t = (nz, 0.0, -nx)  # y cross n
    else:
        t = (-ny, nx, 0.0)  # z cross n
    scale = 1.0 / math.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
    tx, ty, tz = t[0] * scale, t[1] * scale, t[2] * scale
    return np.array([[tx, ny * tz - nz * ty, nx], [ty, nz * tx - nx * tz, ny], [tz, nx * ty - ny * tx, nz]])


class RigidContactStep:
    """Steps a Pinocchio model, its joint position limits enforced, with the contacts it is given."""

    def __init__(self, model: pin.Model, dt: float, settings: ReferenceSettings, limit_margin: float):
        self.model, self.data, self.dt = model, model.createData(), dt
        # the one-dof joints (revolute, prismatic); a limit is a row only within limit_margin of it
        one_dof = [j for j in range(1, model.njoints) if model.joints[j].nq == 1]
        self._limits = (
            pin.JointLimitConstraintModel(
                model, pin.StdVec_Index(one_dof), model.lowerPositionLimit, model.upperPositionLimit, np.full(model.nq, limit_margin)
            )
            if one_dof
            else None
        )
        self._spin_sets: list[pin.ConstraintModel] = []
        # the solvers to try in turn on each problem, each to the tolerance
        self._solvers = [solver for name in settings.solver.split("+") for solver in _solvers(name, settings)]
        self.fallbacks = 0  # problems the first solver did not solve and a later one did
        self.tolerance = settings.tolerance

    def place(self, q: np.ndarray) -> pin.Data:
        """Kinematics at q (joint placements and Jacobians, frame placements), for the contacts'
        geometry and the step from q."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        self.data.q_in = q
        return self.data

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, contacts: list[PointContact]) -> StepResult:
        """From (q, v) under generalized forces tau, after `place(q)`."""
        m, d, dt = self.model, self.data, self.dt
        rows = self._rows(contacts)  # before the dynamics, which leave the kinematics of q but not all of it
        v_free = v + dt * pin.aba(m, d, q, v, tau)
        impulses, spins, solves, iterations = [np.zeros(3) for _ in contacts], [0.0] * len(contacts), 0, 0
        v_plus = v_free
        if len(rows.error):
            M_inv_Jt = pin.computeMinverse(m, d, q) @ rows.J.T
            G, g = rows.J @ M_inv_Jt, rows.J @ v_free + rows.error
            lam, solves, iterations = self._solve(rows, contacts, G, g)
            v_plus = v_free + M_inv_Jt @ lam
            impulses = [lam[3 * i : 3 * i + 3].copy() for i in range(len(contacts))]
            for i, spin in zip(rows.spin_contacts, lam[len(lam) - len(rows.spin_contacts) :]):
                spins[i] = float(spin)
        return StepResult(pin.integrate(m, q, v_plus * dt), v_plus, impulses, spins, rows.frames, solves, iterations)

    def _rows(self, contacts: list[PointContact]) -> _Rows:
        """The rows of this step: each contact's three, the joint limits' near their limits, then
        one spin row per contact with torsional friction (whose sets `_solve` adds)."""
        m, d = self.model, self.data
        models, datas, jacobians, errors, frames = [], [], [], [], []
        for contact in contacts:
            R = contact_frame(contact.normal)
            body = d.oMi[contact.joint].actInv(pin.SE3(R, contact.point + contact.gap * contact.normal))
            point = pin.PointContactConstraintModel(m, 0, pin.SE3(R, contact.point), contact.joint, body)
            point.setFriction(contact.friction)
            frames.append(R)
            models.append(pin.ConstraintModel(point))
            errors.append(np.array([0.0, 0.0, contact.gap]))
        limits = self._limits is not None and self._near_limits(d.q_in)
        if limits:
            models.append(pin.ConstraintModel(self._limits))
        for model in models:
            datas.append(model.createData())
            model.calc(m, d, datas[-1])
            jacobians.append(model.jacobian(m, d, datas[-1]))
        if limits:
            errors.append(datas[-1].extract().constraint_residual.copy())
        spin_contacts = [i for i, c in enumerate(contacts) if c.spin_friction > 0.0]
        for i in spin_contacts:
            jacobians.append(contacts[i].normal @ pin.getJointJacobian(m, d, contacts[i].joint, LWA)[3:])
            errors.append(np.zeros(1))
        J = np.vstack(jacobians) if jacobians else np.zeros((0, m.nv))
        error = np.concatenate(errors) / self.dt if errors else np.zeros(0)
        return _Rows(models, datas, J, error, frames, spin_contacts)

    def _near_limits(self, q: np.ndarray) -> bool:
        """Select the joint limits within their margin at q; whether there is one."""
        assert self._limits is not None
        self._limits.makeSelectionFilteredByLimitProximity(q)
        return bool(self._limits.residualSize())

    def _solve(self, rows: _Rows, contacts: list[PointContact], G: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, int, int]:
        """lambda of every row, the spin rows' at their fixed point; the solves and iterations it took.
        A spin row whose box is empty (its contact pushes nothing) has lambda 0 and is left out of
        the solve: a row whose only answer is 0 only slows the solver down."""
        n = len(g) - len(rows.spin_contacts)
        lam, iterations = self._solve_once(rows.models, rows.datas, G[:n, :n], g[:n])
        if not rows.spin_contacts:
            return lam, 1, iterations
        full = np.zeros(len(g))
        normal = [3 * i + 2 for i in rows.spin_contacts]
        coefficients = np.array([contacts[i].spin_friction for i in rows.spin_contacts])
        bounds = coefficients * lam[normal]
        slack = np.maximum(self.tolerance, coefficients * self.tolerance / max(float(np.linalg.eigvalsh(G)[0]), PROXIMAL[0]))
        for passes in range(2, SPIN_PASSES + 2):
            loaded = np.flatnonzero(bounds > self.tolerance)
            keep = np.concatenate([np.arange(n), n + loaded])
            sets, datas = self._spin_boxes(bounds[loaded])
            lam, more = self._solve_once([*rows.models, *sets], [*rows.datas, *datas], G[np.ix_(keep, keep)], g[keep])
            iterations += more
            full[:] = 0.0
            full[keep] = lam
            if self._spins_hold(full[n:], bounds, coefficients * full[normal], slack):
                return full, passes, iterations
            bounds = coefficients * full[normal]
        raise Unconverged(f"the spin friction's bounds still moved after {SPIN_PASSES} passes")

    @staticmethod
    def _spins_hold(spins: np.ndarray, bounds: np.ndarray, new_bounds: np.ndarray, slack: np.ndarray) -> bool:
        """Whether spin impulses solved within `bounds` also solve the problem with `new_bounds`,
        those of their own solution's normal impulses, to what a solve resolves of a bound
        (`slack`): each inside the new box, and either strictly inside the old one (it did not
        slip: the bound did not act) or on a bound that stayed put."""
        inside = np.abs(spins) <= new_bounds + slack
        stuck = np.abs(spins) < bounds - slack
        return bool(np.all(inside & (stuck | (np.abs(new_bounds - bounds) <= slack))))

    def _spin_boxes(self, bounds: np.ndarray) -> tuple[list[pin.ConstraintModel], list[pin.ConstraintData]]:
        """One box set [-bound, bound] per spin row, lent by the friction model of a one-joint model
        of its own (the solver reads the set only), and its data."""
        while len(self._spin_sets) < len(bounds):
            self._spin_sets.append(pin.ConstraintModel(pin.JointFrictionConstraintModel(BOX_MODEL, pin.StdVec_Index([1]))))
        models, datas = self._spin_sets[: len(bounds)], []
        for model, bound in zip(models, bounds):
            box = model.extract()
            box.setFrictionLowerLimit(np.array([-bound]))
            box.setFrictionUpperLimit(np.array([bound]))
            datas.append(model.createData())
            model.calc(BOX_MODEL, BOX_DATA, datas[-1])
        return models, datas

    def _solve_once(
        self, models: list[pin.ConstraintModel], datas: list[pin.ConstraintData], G: np.ndarray, g: np.ndarray
    ) -> tuple[np.ndarray, int]:
        """lambda with G lambda + g in the models' sets (their datas calculated), from the first
        solver that reaches the tolerance; the iterations of all that ran."""
        iterations = 0
        for k, (solver, options, result) in enumerate(self._solvers):
            if isinstance(options, pin.ADMMSolverSettings):
                options.lanczos_size = len(g)  # the spectrum's bounds from a full basis
            converged = solver.solve(pin.DelassusOperatorDense(G), g, models, datas, options, result)
            iterations += int(result.iterations)
            if converged:
                self.fallbacks += k > 0
                return result.retrieveConstraintImpulses().copy(), iterations
        raise Unconverged(
            f"the contact solver stopped after {result.iterations} iterations at primal {result.primal_feasibility:.3g}, "
            f"dual {result.dual_feasibility:.3g}, complementarity {result.complementarity:.3g} (tolerance {self.tolerance:g})"
        )


Solver = tuple[
    pin.ADMMConstraintSolver | pin.PGSConstraintSolver,
    pin.ADMMSolverSettings | pin.PGSSolverSettings,
    pin.ADMMSolverResult | pin.PGSSolverResult,
]


def _solvers(name: str, settings: ReferenceSettings) -> list[Solver]:
    """Pinocchio's solver `name` set to the tolerance: PGS, or ADMM at each proximal parameter."""
    return [_solver(name, settings, proximal) for proximal in (PROXIMAL if name == "admm" else (0.0,))]


def _solver(name: str, settings: ReferenceSettings, proximal: float) -> Solver:
    """Pinocchio's solver `name` (admm, pgs) set to the tolerance, absolute, on the NCP."""
    solver: Solver = (
        (pin.ADMMConstraintSolver(), pin.ADMMSolverSettings(), pin.ADMMSolverResult())
        if name == "admm"
        else (pin.PGSConstraintSolver(), pin.PGSSolverSettings(), pin.PGSSolverResult())
    )
    s = solver[1]
    s.absolute_feasibility_tol = s.absolute_complementarity_tol = settings.tolerance
    s.relative_feasibility_tol = s.relative_complementarity_tol = 0.0
    s.max_iterations = settings.admm_max_iterations if name == "admm" else settings.pgs_max_iterations
    s.solve_ncp = True
    if isinstance(s, pin.ADMMSolverSettings):
        # its penalty from the Delassus' spectrum, Anderson acceleration and a stronger proximal
        # term: with Pinocchio's defaults (the OSQP rule, none, 1e-6) ADMM stalls short of 1e-10
        # on a walk's contact problems, and on two feet's nearly dependent spin rows
        s.admm_update_rule, s.anderson_capacity, s.mu_prox = pin.ADMMUpdateRule.SPECTRAL, ANDERSON, proximal
    return solver


class _Rows(NamedTuple):
    models: list[pin.ConstraintModel]  # the contacts', then the joint limits' (if near one)
    datas: list[pin.ConstraintData]
    J: np.ndarray  # their rows, then the spin rows
    error: np.ndarray  # position error over dt per row
    frames: list[np.ndarray]  # per contact, world_R_contact
    spin_contacts: list[int]  # the contacts with a spin row, in the spin rows' order
