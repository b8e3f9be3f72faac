"""The WBOS law makes the tasks accelerate as commanded in the contact-constrained dynamics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from core_controller.wbos import contact_force, project_contact, pushing_scale, wbos_torques

from .conftest import random_state

N_ACTUATED = 6


def walking_tasks(kin, swing: str) -> tuple[np.ndarray, np.ndarray]:
    """[z_CoM, pitch, roll, swing foot x, y, z]: Jacobian and drift."""
    J = np.vstack([kin.com.J[2:], kin.torso_angular.J[[1, 0]], kin.feet[swing].J])
    dJv = np.concatenate([kin.com.dJv[2:], kin.torso_angular.dJv[[1, 0]], kin.feet[swing].dJv])
    return J, dJv


def constrained_dynamics(M, nle, J_c, dJc_v, tau):
    """qddot and contact force from the KKT system, independent of the projections under test:
    M qddot + b + g = S^T tau + J_c^T f,  J_c qddot + Jdot_c v = 0."""
    n, k = M.shape[0], J_c.shape[0]
    kkt = np.zeros((n + k, n + k))
    kkt[:n, :n], kkt[:n, n:], kkt[n:, :n] = M, -J_c.T, J_c
    rhs = np.concatenate([-nle, -dJc_v])
    rhs[n - N_ACTUATED : n] += tau
    solution = np.linalg.solve(kkt, rhs)
    return solution[:n], solution[n:]


def states(model, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q, v = random_state(model.description, rng)
        q_pin, v_pin = model.to_pinocchio(q, v)
        yield q_pin, v_pin, model.kinematics(q_pin, v_pin), model.mass_matrix(q_pin), rng


@pytest.mark.parametrize("stance", ["left", "right"])
def test_single_support_tasks_accelerate_as_commanded(model, stance):
    swing = "right" if stance == "left" else "left"
    for _q, _v, kin, M, rng in states(model, 20, seed=1 if stance == "left" else 2):
        J, dJv = walking_tasks(kin, swing)
        u = rng.normal(scale=5.0, size=6)
        c_foot = kin.feet[stance]
        tau = wbos_torques(project_contact(kin.A_inv, c_foot.J), kin.nle, c_foot.dJv, J, dJv, u, N_ACTUATED)
        qdd, _ = constrained_dynamics(M, kin.nle, c_foot.J, c_foot.dJv, tau)
        np.testing.assert_allclose(J @ qdd + dJv, u, atol=1e-8)
        np.testing.assert_allclose(c_foot.J @ qdd + c_foot.dJv, 0.0, atol=1e-8)


def test_square_solve_equals_general_pseudo_inverse_form(model):
    for _q, _v, kin, _M, rng in states(model, 10, seed=3):
        J, dJv = walking_tasks(kin, "left")
        u = rng.normal(scale=5.0, size=6)
        c = project_contact(kin.A_inv, kin.feet["right"].J)
        square = wbos_torques(c, kin.nle, kin.feet["right"].dJv, J, dJv, u, N_ACTUATED)
        general = wbos_torques(c, kin.nle, kin.feet["right"].dJv, J, dJv, u, N_ACTUATED, general=True)
        np.testing.assert_allclose(square, general, rtol=1e-7, atol=1e-7)


def test_double_support_phi_has_rank_five_and_posture_tasks_hold(model):
    for _q, _v, kin, M, rng in states(model, 20, seed=4):
        J_c = np.vstack([kin.feet["left"].J, kin.feet["right"].J])
        dJc_v = np.concatenate([kin.feet["left"].dJv, kin.feet["right"].dJv])
        c = project_contact(kin.A_inv, J_c)
        Phi = c.A_inv_NcT[-N_ACTUATED:, -N_ACTUATED:]
        assert np.linalg.matrix_rank(Phi, tol=1e-9 * np.abs(Phi).max()) == 5
        J = np.vstack([kin.com.J[2:], kin.torso_angular.J[[1, 0]]])
        dJv = np.concatenate([kin.com.dJv[2:], kin.torso_angular.dJv[[1, 0]]])
        u = rng.normal(scale=5.0, size=3)
        tau = wbos_torques(c, kin.nle, dJc_v, J, dJv, u, N_ACTUATED)
        qdd, _ = constrained_dynamics(M, kin.nle, J_c, dJc_v, tau)
        np.testing.assert_allclose(J @ qdd + dJv, u, atol=1e-8)


def test_contact_force_is_the_constraint_force_of_the_dynamics(model):
    """Eq. (13) gives the same force as the KKT solution, for any torque."""
    for _q, _v, kin, M, rng in states(model, 10, seed=5):
        foot = kin.feet["left"]
        tau = rng.normal(scale=20.0, size=N_ACTUATED)
        _, f = constrained_dynamics(M, kin.nle, foot.J, foot.dJv, tau)
        np.testing.assert_allclose(contact_force(project_contact(kin.A_inv, foot.J), kin.nle, foot.dJv, tau), f, rtol=1e-8, atol=1e-8)


def test_the_guard_slows_the_tasks_just_enough_to_keep_the_stance_force_at_its_floor(model):
    """Torques at s u, s from pushing_scale, give tasks accelerating as s u and a normal force at the
    floor, in the KKT dynamics; a floor the tasks meet leaves them whole, one out of reach stops them."""
    guarded = 0
    for _q, _v, kin, M, rng in states(model, 20, seed=6):
        J, dJv = walking_tasks(kin, "right")
        foot, c = kin.feet["left"], project_contact(kin.A_inv, kin.feet["left"].J)
        u = rng.normal(scale=20.0, size=6)
        tau, at_rest = (wbos_torques(c, kin.nle, foot.dJv, J, dJv, x, N_ACTUATED) for x in (u, np.zeros(6)))
        f_z, f_z_at_rest = (constrained_dynamics(M, kin.nle, foot.J, foot.dJv, t)[1][2] for t in (tau, at_rest))
        if f_z > f_z_at_rest:  # the floor must lie between the two, below the tasks' force
            continue
        floor = 0.5 * (f_z + f_z_at_rest)
        s = pushing_scale(f_z, f_z_at_rest, floor)
        qdd, f = constrained_dynamics(M, kin.nle, foot.J, foot.dJv, at_rest + s * (tau - at_rest))
        assert 0 < s < 1
        np.testing.assert_allclose(J @ qdd + dJv, s * u, atol=1e-8)
        assert f[2] == pytest.approx(floor, rel=1e-8)
        assert pushing_scale(f_z, f_z_at_rest, f_z - 1.0) == 1.0
        assert pushing_scale(f_z, f_z_at_rest, f_z_at_rest + 1.0) == 0.0
        guarded += 1
    assert guarded >= 5


def test_model_quantities_match_pinocchio_references(model):
    """A^-1 and the drift terms Jdot*v against independent computations (finite differences)."""
    for q, v, kin, M, _rng in states(model, 5, seed=6):
        np.testing.assert_allclose(kin.A_inv @ M, np.eye(model.nv), atol=1e-9)
        foot_J, foot_dJv = kin.feet["left"].J.copy(), kin.feet["left"].dJv.copy()
        com_J, com_dJv = kin.com.J.copy(), kin.com.dJv.copy()
        h = 1e-6
        later = model.kinematics(pin.integrate(model.model, q, v * h), v)
        np.testing.assert_allclose((later.feet["left"].J @ v - foot_J @ v) / h, foot_dJv, rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose((later.com.J[2] @ v - com_J[2] @ v) / h, com_dJv[2], rtol=1e-4, atol=1e-4)
