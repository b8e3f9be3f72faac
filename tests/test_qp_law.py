"""The QP law against WBOS: the same task accelerations when no inequality binds, a force that neither
pulls nor leaves the cone when WBOS's would, its force eq. (13) of its torques, and a walk on every engine."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from backends import ENGINES
from core_controller.controller import ControllerParams
from core_controller.qp_law import QpLaw, QpParams
from core_controller.robot import STANDARD_GRAVITY
from core_controller.tasks import TaskStack
from core_controller.wbos import contact_force, project_contact, wbos_torques
from scenarios.config import RunConfig
from scenarios.definitions import get_scenario
from scenarios.runner import simulate

from .test_wbos import N_ACTUATED, constrained_dynamics, states, walking_tasks

TASK_DIMS = (1, 2, 3)


def qp_law(model, **params) -> QpLaw:
    desc = model.description
    return QpLaw(QpParams(**params), model.nv, N_ACTUATED, TASK_DIMS, desc.max_torque)


def stack(kin, swing: str, u: np.ndarray) -> TaskStack:
    J, dJv = walking_tasks(kin, swing)
    return TaskStack(J, dJv, u)


def inside_pyramid(f: np.ndarray, mu: float, margin: float) -> bool:
    return f[2] > margin and max(abs(f[0]), abs(f[1])) < mu / math.sqrt(2) * f[2] - margin


@pytest.mark.parametrize("stance", ["left", "right"])
def test_with_no_constraint_binding_the_tasks_accelerate_as_wbos_makes_them(model, stance):
    swing = "right" if stance == "left" else "left"
    mu, limit = QpParams().friction, model.description.max_torque
    compared = 0
    for q, v, kin, M, rng in states(model, 80, seed=11 if stance == "left" else 12):
        tasks = stack(kin, swing, rng.normal(scale=2.0, size=6))
        foot = kin.feet[stance]
        c = project_contact(kin.A_inv, foot.J)
        tau_wbos = wbos_torques(c, kin.nle, foot.dJv, tasks.J, tasks.dJv, tasks.u, N_ACTUATED)
        f_wbos = contact_force(c, kin.nle, foot.dJv, tau_wbos)
        if not (inside_pyramid(f_wbos, mu, 1.0) and np.abs(tau_wbos).max() < limit - 1.0):
            continue  # an inequality would bind: that case is the next test's
        law = qp_law(model)
        tau, force = law.solve(kin, foot, tasks)
        assert law.unsolved == 0
        qdd, _ = constrained_dynamics(M, kin.nle, foot.J, foot.dJv, tau)
        np.testing.assert_allclose(tasks.J @ qdd + tasks.dJv, tasks.u, atol=1e-6)
        np.testing.assert_allclose(tau, tau_wbos, atol=1e-5 * max(1.0, np.abs(tau_wbos).max()))
        np.testing.assert_allclose(force, f_wbos, atol=1e-5 * max(1.0, np.abs(f_wbos).max()))
        compared += 1
    assert compared >= 10  # enough states where nothing binds to mean something


def test_when_the_wbos_force_pulls_the_qp_force_pushes_and_stays_in_the_cone(model):
    """A z_CoM command of -1.5 g: no ground can give it, and eq. (13) of WBOS's torques pulls the foot down."""
    mu, limit = QpParams().friction, model.description.max_torque
    mass = model.mass
    for q, v, kin, M, rng in states(model, 10, seed=13):
        u = rng.normal(scale=0.5, size=6)
        u[0] = -1.5 * STANDARD_GRAVITY
        tasks = stack(kin, "left", u)
        foot = kin.feet["right"]
        c = project_contact(kin.A_inv, foot.J)
        f_wbos = contact_force(c, kin.nle, foot.dJv, wbos_torques(c, kin.nle, foot.dJv, tasks.J, tasks.dJv, u, N_ACTUATED))
        assert f_wbos[2] < 0  # the construction works: WBOS pulls
        law = qp_law(model)
        tau, force = law.solve(kin, foot, tasks)
        assert law.unsolved == 0
        assert force[2] >= -1e-6
        assert max(abs(force[0]), abs(force[1])) <= mu / math.sqrt(2) * force[2] + 1e-6
        assert np.abs(tau).max() <= limit + 1e-6
        qdd, f_dynamics = constrained_dynamics(M, kin.nle, foot.J, foot.dJv, tau)
        np.testing.assert_allclose(f_dynamics, force, atol=1e-5 * max(1.0, np.abs(force).max()))
        # with the ground only pushing, the CoM can fall no faster than gravity
        com_zdd = kin.com.J[2] @ qdd + kin.com.dJv[2]
        assert com_zdd >= -STANDARD_GRAVITY - 1e-6
        assert com_zdd == pytest.approx((force[2] - mass * STANDARD_GRAVITY) / mass, abs=1e-5)


def test_its_force_is_eq_13_of_its_torques(model):
    """Binding or not, the force the QP reports is the one its torques make (eq. 13, the run's grf_model)."""
    for q, v, kin, M, rng in states(model, 15, seed=14):
        tasks = stack(kin, "right", rng.normal(scale=10.0, size=6))
        foot = kin.feet["left"]
        tau, force = qp_law(model).solve(kin, foot, tasks)
        implied = contact_force(project_contact(kin.A_inv, foot.J), kin.nle, foot.dJv, tau)
        np.testing.assert_allclose(implied, force, atol=1e-5 * max(1.0, np.abs(force).max()))


def test_a_tick_without_solution_is_counted_and_sends_torques_inside_the_limits(model):
    """A 1000 N push on the ground through a leg of 1 N*m joints: no QP solution; the torques are
    clipped and the force is theirs."""
    desc = model.description
    law = QpLaw(QpParams(min_normal_force=1000.0), model.nv, N_ACTUATED, TASK_DIMS, max_torque=1.0)
    q, v, kin, M, rng = next(states(model, 1, seed=15))
    foot = kin.feet["right"]
    tau, force = law.solve(kin, foot, stack(kin, "left", np.zeros(6)))
    assert law.unsolved == 1
    assert np.abs(tau).max() <= 1.0
    np.testing.assert_allclose(force, contact_force(project_contact(kin.A_inv, foot.J), kin.nle, foot.dJv, tau))


def test_the_law_is_checked():
    with pytest.raises(ValueError, match="law must be one of"):
        ControllerParams(law="lqr")
    with pytest.raises(ValueError, match="weights must be > 0"):
        QpParams(swing_weight=0.0)


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_the_qp_law_walks_on_every_engine(engine):
    scenario = dataclasses.replace(get_scenario("flat"), duration=3.0)
    config = RunConfig(engine, scenario, controller=ControllerParams(law="qp"), recording=False)
    s = simulate(config, progress=False).summary
    assert s["controller_law"] == "qp" and s["controller_kernel"] == "python"  # the compiled tick is WBOS only
    assert s["params"]["controller"]["kernel"] == "python"
    assert s["fell"] is False and s["steps"] >= 8
    assert abs(s["com_z_min"] - 0.9) < 0.02 and abs(s["com_z_max"] - 0.9) < 0.02
    assert s["grf_model_pulling_fraction"] == 0.0 and s["grf_model_outside_cone_fraction"] == 0.0
    assert s["law_unsolved_ticks"] == 0
