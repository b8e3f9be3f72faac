"""The known-answer contact cases (docs/design.md §9), each on an engine that must pass it and,
where one exists, on a physics that must fail it: a friction pyramid along its diagonal, DART's
Dantzig solver, a contact report that swaps the feet."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from backends import World
from backends.coordinates import rotation_from_xyzw
from core_controller.bolt import BoltDescription
from core_controller.dynamics import BipedModel
from core_controller.robot import STANDARD_GRAVITY, BipedDescription, RobotDescription
from experiments.accuracy import contact_statics
from experiments.accuracy import sliding as sliding_module
from experiments.accuracy.contact_statics import ImpactParams, RestParams, _contact_jacobian, rest, touchdown
from experiments.accuracy.held_statics import sliding_foot_loads
from experiments.accuracy.holding import step_held
from experiments.accuracy.sliding import InclineParams, SlideParams, _held, incline, slide
from experiments.accuracy.stepping import Case, open_backend
from experiments.accuracy.verdicts import FAIL, INVALID, PASS, Band, lacks_premise, verdict

FRICTION_ANGLE = math.degrees(math.atan(0.3))


def sliding(engine: str, setting: str, heading: float, across: float = 0.0, friction: float = 0.3) -> dict[str, Any]:
    return slide(Case(engine, setting, 0.001), BipedDescription(), SlideParams(1.0, friction, heading, across, 0.2, 150.0, 0.001))


def on_incline(engine: str, setting: str, below: bool, heading: float) -> dict[str, Any]:
    tilt = FRICTION_ANGLE + (-2.0 if below else 2.0)
    return incline(Case(engine, setting, 0.001), BipedDescription(), InclineParams(0.3, tilt, heading, 0.5, 0.5, 150.0, 0.001))


def test_a_verdict_names_what_is_out_of_its_band_and_an_invalid_row_counts_nothing() -> None:
    band = Band("x", "the x", 0.9, 1.1, "because")
    assert verdict({"x": 1.0}, (band,))["verdict"] == PASS
    failed = verdict({"x": 1.2}, (band,))
    assert failed["verdict"] == FAIL and "the x 1.2" in failed["reason"]
    assert verdict({"x": math.nan}, (band,))["verdict"] == FAIL
    gated = verdict({"x": 1.0}, (band,), ["non-finite state"])
    assert gated["verdict"] == INVALID and not gated["valid"] and gated["reason"] == "non-finite state"


@pytest.mark.parametrize(
    ("engine", "heading", "across"), [("pybullet", 0.0, 0.0), ("pybullet", 45.0, 0.0), ("pybullet", 45.0, 90.0), ("drake", 90.0, 45.0)]
)
def test_a_coulomb_engine_slides_at_mu_g_opposite_the_motion(engine: str, heading: float, across: float) -> None:
    """Forward, sideways and along the diagonal, at headings on and off the world's axes."""
    row = sliding(engine, "default", heading, across)
    assert row["verdict"] == PASS, row["reason"]
    assert row["deceleration_ratio"] == pytest.approx(1.0, abs=0.005)
    assert row["stopping_ratio"] == pytest.approx(1.0, abs=0.01)
    assert abs(row["direction_error"]) < 0.2


@pytest.mark.parametrize(("robot", "friction", "across"), [(BoltDescription(), 0.3, 90.0), (BipedDescription(), 0.5, 90.0)])
def test_the_held_blocks_statics_split_the_weight_between_the_feet_as_the_rigid_reference_does(
    robot: RobotDescription, friction: float, across: float
) -> None:
    """The friction's moment about the centre of mass loads the leading foot; what the feet do not
    carry of it, the hold's couple does. The reference's steady loads over its last 50 ms of
    sliding, against the statics (which leave out gravity's change with the hold's give)."""
    model, hold, q0 = _held(robot, math.radians(-across), 150.0)
    along = np.array([1.0, 0.0, 0.0])
    statics = sliding_foot_loads(model, hold, q0, friction, along)
    assert statics.sum() == pytest.approx(1.0, abs=1e-6) and statics.min() > 0.1
    engine = open_backend(Case("reference", "default", 0.001), robot, World(ground_friction=friction))
    try:
        settled = step_held(engine, hold, q0, np.zeros(model.nv), 0.2, 0.001, 0.001)
        q, v = settled.q[-1], np.zeros(model.nv)
        v[:3] = rotation_from_xyzw(q[3:7]).T @ along
        sliding_part = step_held(engine, hold, q, v, 0.15, 0.001, 0.001)
    finally:
        engine.close()
    assert sliding_part.probes is not None
    measured = sliding_part.probes[-50:, :2].mean(axis=0) / (model.mass * STANDARD_GRAVITY)
    np.testing.assert_allclose(measured, statics, atol=0.03)


def test_a_slide_that_would_lift_a_foot_has_no_premise_and_is_not_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """Bolt's feet, one behind the other along a sideways slide at mu 0.5, cannot hold the friction's
    moment under its CoM: the trailing foot would lift, and the block slide on the other."""

    def no_engine(*args: object) -> None:
        raise AssertionError("a case without its premise opened an engine")

    params = SlideParams(1.0, 0.5, 0.0, 90.0, 0.2, 150.0, 0.001)
    monkeypatch.setattr(sliding_module, "open_backend", no_engine)
    row = slide(Case("pybullet", "default", 0.001), BoltDescription(), params)
    assert row["verdict"] == INVALID and lacks_premise(row["reason"]) and row["trailing_load"] < 0
    assert "lifts a foot" in row["reason"] and "deceleration_ratio" not in row
    monkeypatch.undo()
    held_on_both = slide(Case("pybullet", "default", 0.001), BoltDescription(), dataclasses.replace(params, friction=0.3))
    assert held_on_both["trailing_load"] > 0 and not lacks_premise(held_on_both["reason"])


def test_a_friction_pyramid_fails_the_diagonal_slide() -> None:
    """MuJoCo's pyramidal cone is inscribed in the circle of radius mu: along its diagonal it
    gives mu / sqrt 2."""
    row = sliding("mujoco", "cone=pyramidal", 45.0)
    assert row["verdict"] == FAIL and "deceleration" in str(row["reason"])
    assert row["deceleration_ratio"] == pytest.approx(1 / math.sqrt(2), rel=0.03)


def test_pybullets_friction_off_the_motion_fails_the_diagonal_slide() -> None:
    row = sliding("pybullet", "default", 45.0, 45.0)  # the robot facing x, its feet on y
    assert row["verdict"] == FAIL and "friction direction" in str(row["reason"]) and abs(row["direction_error"]) > 3.0


def test_darts_dantzig_solver_fails_the_slide_with_too_much_friction() -> None:
    row = sliding("dart", "default", 0.0)
    assert row["verdict"] == FAIL and row["deceleration_ratio"] > 1.1
    assert sliding("dart", "lcp_solver=pgs", 0.0)["verdict"] == PASS


@pytest.mark.parametrize("heading", [0.0, 45.0])
def test_a_rigid_coulomb_engine_sticks_below_the_friction_angle_and_slips_above_it(heading: float) -> None:
    stick, slip = (on_incline("pybullet", "default", below, heading) for below in (True, False))
    assert stick["verdict"] == PASS and stick["creep_speed"] < 1e-4, stick["reason"]
    assert slip["verdict"] == PASS and slip["acceleration_ratio"] == pytest.approx(1.0, abs=0.02), slip["reason"]


def test_physics_that_get_the_incline_wrong_fail_it() -> None:
    """Along the pyramid's diagonal the friction is mu / sqrt 2: the robot slides below atan(mu);
    DART's Dantzig solver gives too much: it sticks above it."""
    assert on_incline("mujoco", "cone=pyramidal", True, 45.0)["verdict"] == FAIL
    stuck = on_incline("dart", "default", False, 0.0)
    assert stuck["verdict"] == FAIL and stuck["friction_ratio"] > 1.05


class SwappedFeet:
    """An engine whose contact report gives each foot the other's."""

    def __init__(self, engine):
        self.engine = engine

    def __getattr__(self, name):
        return getattr(self.engine, name)

    def contacts(self):
        found = self.engine.contacts()
        return {"left": found["right"], "right": found["left"]}


def test_each_foot_carries_its_statics_share_and_a_swapped_report_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    params = RestParams(0.08, 0.8, 150.0, 0.001)
    row = rest(Case("pybullet", "default", 0.001), BipedDescription(), params)
    assert row["verdict"] == PASS and row["split_error"] < 0.002
    assert 0.55 < row["left_share"] < 0.65  # the legs lean left: the weight is off centre
    monkeypatch.setattr(contact_statics, "open_backend", lambda *args: SwappedFeet(open_backend(*args)))
    assert rest(Case("pybullet", "default", 0.001), BipedDescription(), params)["verdict"] == FAIL


def test_the_rigid_impact_map_stops_the_feet_and_keeps_the_momentum_of_the_rest(model: BipedModel) -> None:
    """impulseDynamics with sticking feet, against its closed form v+ = v- - M^-1 J^T (J M^-1 J^T)^-1 J v-."""
    q = np.zeros(model.model.nq)
    q[6], q[2] = 1.0, 1.0
    q[model.q_index] = [0.0, -0.15, 0.3, 0.0, -0.15, 0.3]
    v = np.zeros(model.nv)
    v[0], v[2] = 1.0, -0.5
    J = _contact_jacobian(model, q)
    after = pin.impulseDynamics(model.model, model.model.createData(), q, v, J, 0.0, 0.0)
    M = model.mass_matrix(q)
    closed = v - np.linalg.solve(M, J.T @ np.linalg.solve(J @ np.linalg.solve(M, J.T), J @ v))
    np.testing.assert_allclose(after, closed, atol=1e-9)
    np.testing.assert_allclose(J @ after, np.zeros(6), atol=1e-9)


@pytest.mark.parametrize("engine", ["pybullet", "dart"])
def test_a_rigid_inelastic_landing_follows_the_impact_map(engine: str) -> None:
    row = touchdown(Case(engine, "default", 0.001), BipedDescription(), ImpactParams(0.3, (1.0, 0.5)))
    assert row["verdict"] == PASS and row["impact_error"] < 0.01, row["reason"]
    assert row["impact_time"] <= 0.002  # rigid: within a step or two
