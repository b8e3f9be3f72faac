"""The slip distance (docs/design.md §7): a stance foot that slides counts, one that rolls does not;
and the `slippery` scenario is the flat one on ground of friction 0.3."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from core_controller.dynamics import BipedModel
from scenarios.definitions import SCENARIOS
from scenarios.metrics import Q_COLUMNS, slip_figures

TICKS = 50


def series(model: BipedModel, moved) -> pd.DataFrame:
    """The left foot in stance and contact for TICKS ticks, the robot moved rigidly by `moved(i)` (a SE3)."""
    q0 = model.standing_configuration(0.9)
    base = pin.XYZQUATToSE3(q0[:7])
    rows = [np.concatenate([pin.SE3ToXYZQUAT(moved(i) * base), q0[7:]]) for i in range(TICKS)]
    ts = pd.DataFrame(rows, columns=list(Q_COLUMNS))
    ts["stance"] = pd.Categorical(["left"] * TICKS)
    ts["contact_left"], ts["contact_right"] = True, False
    return ts


def foot_bottom(model: BipedModel, radius: float) -> np.ndarray:
    pin.framesForwardKinematics(model.model, model.data, model.to_pinocchio(model.standing_configuration(0.9), np.zeros(model.nv))[0])
    return model.data.oMf[model.foot_frame["left"]].translation - [0.0, 0.0, radius]


def test_a_sliding_foot_slips_its_travel_and_a_rolling_one_not(robot):
    model = BipedModel(robot)
    slid: dict[str, Any] = slip_figures(
        series(model, lambda i: pin.SE3(np.eye(3), np.array([1e-4 * i, 0.0, 0.0]))), model, robot.foot_radius
    )
    assert slid["slip_distance"] == pytest.approx(1e-4 * (TICKS - 1), rel=1e-9)
    assert slid["slip_per_step_mean"] == slid["slip_distance"]  # one stance phase
    bottom = foot_bottom(model, robot.foot_radius)

    def rolled(i: int) -> pin.SE3:  # about the axis through the foot's lowest point, along x, plus the rolling advance
        rotation = pin.utils.rotate("x", 2e-3 * i)
        centre = bottom + [0.0, 0.0, robot.foot_radius]
        advance = np.array([0.0, -robot.foot_radius * 2e-3 * i, 0.0])  # a sphere rolled by theta about x moves -R theta along y
        return pin.SE3(rotation, centre + advance - rotation @ centre)

    rolling: dict[str, Any] = slip_figures(series(model, rolled), model, robot.foot_radius)
    assert rolling["slip_distance"] < 1e-3 * slid["slip_distance"]
    # the rolled robot did move: without the rolling term this would count as slip
    assert np.hypot(*(rolled(TICKS - 1).translation[:2])) > 0.05 * slid["slip_distance"]


def test_slippery_is_flat_on_ground_of_friction_0_3():
    slippery, flat = SCENARIOS["slippery"], SCENARIOS["flat"]
    assert slippery.ground_friction == 0.3 and slippery.world().ground_friction == 0.3
    assert (slippery.push, slippery.obstacle, slippery.noise, slippery.swing_height) == (None, None, None, flat.swing_height)
    with_box = dataclasses.replace(slippery, obstacle=SCENARIOS["obstacle"].obstacle)
    assert [box.friction for box in with_box.world().boxes] == [0.3]  # the obstacle's box is as slippery as the ground
