"""The TSID law against WBOS: given the same tasks, gains and references, the same torques and task
accelerations when no inequality binds; a force that neither pulls nor leaves the cone when WBOS's
would; its force eq. (13) of its torques; and a walk on every engine."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from backends import ENGINES
from core_controller.controller import ControllerParams
from core_controller.dynamics import Kinematics
from core_controller.robot import ACTUATED_JOINTS, STANDARD_GRAVITY, Side
from core_controller.tasks import ComHeightTask, FootPositionTask, Reference, TaskStack, TorsoTiltTask
from core_controller.tsid_law import TsidLaw, TsidParams, level_rotation
from core_controller.wbos import contact_force, project_contact, wbos_torques
from scenarios.config import RunConfig
from scenarios.definitions import get_scenario
from scenarios.runner import simulate

from .test_wbos import N_ACTUATED, constrained_dynamics

GAINS = ControllerParams()
STANCE: Side = "right"
SWING: Side = "left"


@dataclasses.dataclass
class Tick:
    """A state in single support on the right foot and the references of one control tick."""

    q: np.ndarray
    v: np.ndarray
    kin: Kinematics
    M: np.ndarray
    com_height: float
    swing_ref: Reference


# Walking postures: joint angles drawn from these ranges [rad], the torso tilted by at most 0.1 rad.
POSTURE = {"hip_roll": (-0.1, 0.1), "hip_pitch": (-0.7, 0.3), "knee": (0.3, 1.3)}


def walking_state(rng: np.random.Generator, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """A state near walking, in backend conventions."""
    q = np.zeros(7 + len(ACTUATED_JOINTS))
    q[2] = 1.0
    q[3:7] = pin.Quaternion(pin.exp3(rng.uniform(-0.1, 0.1, 3))).coeffs()  # x, y, z, w
    q[7:] = [rng.uniform(*POSTURE[name.split("_", 1)[1]]) for name in ACTUATED_JOINTS]
    return q, speed * rng.normal(size=6 + len(ACTUATED_JOINTS))


def ticks(model, count: int, seed: int, speed: float = 0.1, offset: float = 0.005):
    """States near walking moving slowly towards nearby references: most ask for a force the ground
    can give, so nothing binds (the callers check when it does)."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q_pin, v_pin = model.to_pinocchio(*walking_state(rng, speed))
        kin = model.kinematics(q_pin, v_pin)
        foot = kin.feet[SWING]
        ref = Reference(foot.pos + rng.normal(scale=offset, size=3), foot.vel + rng.normal(scale=10 * offset, size=3), np.zeros(3))
        yield Tick(q_pin, v_pin, kin, model.mass_matrix(q_pin), float(kin.com.pos[2] + rng.normal(scale=offset)), ref)


def wbos_tasks(tick: Tick, com_height: float | None = None) -> TaskStack:
    """WBOS's task stack at the tick, as the walking controller fills it."""
    height = tick.com_height if com_height is None else com_height
    level = Reference(np.zeros(2), np.zeros(2), np.zeros(2))
    return TaskStack.zeros(6, tick.kin.com.J.shape[1]).fill(
        tick.kin,
        (
            (ComHeightTask(GAINS.com_gains), Reference(np.array([height]), np.zeros(1), np.zeros(1))),
            (TorsoTiltTask(GAINS.posture_gains), level),
            (FootPositionTask(GAINS.swing_gains, SWING), tick.swing_ref),
        ),
    )


def tsid_law(model, com_height: float, max_torque: float | None = None, **params) -> TsidLaw:
    limit = model.description.max_torque if max_torque is None else max_torque
    return TsidLaw(model, TsidParams(**params), GAINS.com_gains, GAINS.posture_gains, GAINS.swing_gains, com_height, limit)


def solve(model, tick: Tick, com_height: float | None = None, **params) -> tuple[TsidLaw, np.ndarray, np.ndarray]:
    height = tick.com_height if com_height is None else com_height
    law = tsid_law(model, height, **params)
    tau, force = law.solve(0.0, tick.q, tick.v, tick.kin, STANCE, SWING, tick.swing_ref)
    return law, tau, force


def inside_pyramid(f: np.ndarray, mu: float, margin: float) -> bool:
    return f[2] > margin and max(abs(f[0]), abs(f[1])) < mu / math.sqrt(2) * f[2] - margin


def test_the_levelled_torso_reference_makes_tsids_error_the_tilt_error(model):
    """TSID's orientation error, log3(R_ref R^T) in the world, is TorsoTiltTask's [pitch, roll] error
    (rows y, x) with the torso's own yaw as reference; a test of the reference, not of TSID."""
    task = TorsoTiltTask(GAINS.posture_gains)
    for tick in ticks(model, 10, seed=21):
        R = tick.kin.torso_rotation
        e_tsid = pin.log3(level_rotation(R) @ R.T)
        e_ours, _ = task.error(tick.kin, Reference(np.zeros(2), np.zeros(2), np.zeros(2)))
        np.testing.assert_allclose(e_tsid[[1, 0]], e_ours, atol=1e-12)
        assert abs(e_tsid[2]) < 1e-12  # yaw is left free
        assert level_rotation(R)[2, 2] == pytest.approx(1.0)


def test_with_no_constraint_binding_it_gives_wbos_torques_and_the_commanded_accelerations(model):
    mu, limit = TsidParams().friction, model.description.max_torque
    compared = 0
    for tick in ticks(model, 60, seed=11):
        tasks = wbos_tasks(tick)
        foot = tick.kin.feet[STANCE]
        c = project_contact(tick.kin.A_inv, foot.J)
        tau_wbos = wbos_torques(c, tick.kin.nle, foot.dJv, tasks.J, tasks.dJv, tasks.u, N_ACTUATED)
        f_wbos = contact_force(c, tick.kin.nle, foot.dJv, tau_wbos)
        if not (inside_pyramid(f_wbos, mu, 1.0) and np.abs(tau_wbos).max() < limit - 1.0):
            continue  # an inequality would bind: that case is the next test's
        law, tau, force = solve(model, tick)
        assert law.unsolved == 0
        qdd, _ = constrained_dynamics(tick.M, tick.kin.nle, foot.J, foot.dJv, tau)
        # 1e-4, not 1e-9: TSID's solver adds 1e-8 to its Hessian's diagonal (a pull towards x = 0 that
        # the ill-conditioned rows, and the force, a mass times the accelerations' residual, amplify)
        np.testing.assert_allclose(tasks.J @ qdd + tasks.dJv, tasks.u, atol=1e-4 * max(1.0, np.abs(tasks.u).max()))
        np.testing.assert_allclose(tau, tau_wbos, atol=1e-4 * max(1.0, np.abs(tau_wbos).max()))
        np.testing.assert_allclose(force, f_wbos, atol=1e-4 * max(1.0, np.abs(f_wbos).max()))
        compared += 1
    assert compared >= 10  # enough states where nothing binds to mean something


def test_when_the_wbos_force_pulls_the_tsid_force_pushes_and_stays_in_the_cone(model):
    """A z_CoM reference 2 cm below the CoM at rest asks 1600 * 0.02 = 32 m/s^2 downwards: more than
    gravity, so eq. (13) of WBOS's torques pulls the foot down."""
    mu, limit, mass = TsidParams().friction, model.description.max_torque, model.mass
    checked = 0
    for tick in ticks(model, 10, seed=13):
        low = tick.kin.com.pos[2] - 0.02
        tasks = wbos_tasks(tick, low)
        foot = tick.kin.feet[STANCE]
        c = project_contact(tick.kin.A_inv, foot.J)
        f_wbos = contact_force(c, tick.kin.nle, foot.dJv, wbos_torques(c, tick.kin.nle, foot.dJv, tasks.J, tasks.dJv, tasks.u, N_ACTUATED))
        assert f_wbos[2] < 0  # the construction works: WBOS pulls
        law, tau, force = solve(model, tick, low)
        if law.unsolved:
            continue  # no force in the cone holds the foot with torques in the limits
        assert force[2] >= -1e-6
        assert max(abs(force[0]), abs(force[1])) <= mu / math.sqrt(2) * force[2] + 1e-6
        assert np.abs(tau).max() <= limit + 1e-6
        qdd, f_dynamics = constrained_dynamics(tick.M, tick.kin.nle, foot.J, foot.dJv, tau)
        np.testing.assert_allclose(f_dynamics, force, atol=1e-5 * max(1.0, np.abs(force).max()))
        # with the ground only pushing, the CoM can fall no faster than gravity
        com_zdd = tick.kin.com.J[2] @ qdd + tick.kin.com.dJv[2]
        assert com_zdd >= -STANDARD_GRAVITY - 1e-6
        assert com_zdd == pytest.approx((force[2] - mass * STANDARD_GRAVITY) / mass, abs=1e-5)
        checked += 1
    assert checked >= 5


def test_its_force_is_eq_13_of_its_torques(model):
    """Binding or not, the force TSID reports is the one its torques make (eq. 13, the run's grf_model)."""
    for tick in ticks(model, 15, seed=14, speed=1.0, offset=0.05):
        law, tau, force = solve(model, tick)
        if law.unsolved:
            continue
        foot = tick.kin.feet[STANCE]
        implied = contact_force(project_contact(tick.kin.A_inv, foot.J), tick.kin.nle, foot.dJv, tau)
        np.testing.assert_allclose(implied, force, atol=1e-5 * max(1.0, np.abs(force).max()))


def test_the_contact_follows_the_stance_foot(model):
    """After a touchdown the other foot is the contact: its force is the one reported."""
    tick = next(ticks(model, 1, seed=16))
    law = tsid_law(model, tick.com_height)
    law.solve(0.0, tick.q, tick.v, tick.kin, STANCE, SWING, tick.swing_ref)
    foot = tick.kin.feet[SWING]
    ref = Reference(tick.kin.feet[STANCE].pos, tick.kin.feet[STANCE].vel, np.zeros(3))
    tau, force = law.solve(0.001, tick.q, tick.v, tick.kin, SWING, STANCE, ref)
    assert law.unsolved == 0
    implied = contact_force(project_contact(tick.kin.A_inv, foot.J), tick.kin.nle, foot.dJv, tau)
    np.testing.assert_allclose(implied, force, atol=1e-5 * max(1.0, np.abs(force).max()))


def test_a_tick_without_solution_is_counted_and_sends_the_last_solved_torques(model):
    """A 1000 N push on the ground through a leg of 1 N*m joints: no QP solution."""
    tick = next(ticks(model, 1, seed=15))
    law = tsid_law(model, tick.com_height, max_torque=1.0, min_normal_force=1000.0)
    tau, force = law.solve(0.0, tick.q, tick.v, tick.kin, STANCE, SWING, tick.swing_ref)
    assert law.unsolved == 1
    np.testing.assert_array_equal(tau, np.zeros(N_ACTUATED))  # nothing solved yet
    foot = tick.kin.feet[STANCE]
    np.testing.assert_allclose(force, contact_force(project_contact(tick.kin.A_inv, foot.J), tick.kin.nle, foot.dJv, tau))


def test_the_law_is_checked():
    with pytest.raises(ValueError, match="law must be one of"):
        ControllerParams(law="lqr")
    with pytest.raises(ValueError, match="weights must be > 0"):
        TsidParams(swing_weight=0.0)
    with pytest.raises(ValueError, match="friction coefficient must be > 0"):
        TsidParams(friction=0.0)


@pytest.mark.slow
@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_the_tsid_law_walks_on_every_engine(engine):
    scenario = dataclasses.replace(get_scenario("flat"), duration=3.0)
    config = RunConfig(engine, scenario, controller=ControllerParams(law="tsid"), recording=False)
    s = simulate(config, progress=False).summary
    assert s["controller_law"] == "tsid" and s["controller_kernel"] == "python"  # the compiled tick is WBOS only
    assert s["params"]["controller"]["kernel"] == "python"
    assert s["fell"] is False and s["steps"] >= 8
    assert abs(s["com_z_min"] - 0.9) < 0.02 and abs(s["com_z_max"] - 0.9) < 0.02
    assert s["grf_model_pulling_fraction"] == 0.0 and s["grf_model_outside_cone_fraction"] == 0.0
    assert s["law_unsolved_ticks"] == 0
