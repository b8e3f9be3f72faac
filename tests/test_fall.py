"""The one definition of a fall: CoM too low or torso tilted too far; a NaN is a fall."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from core_controller.fall import FallCriterion

FALL = FallCriterion()


def tilted(angle: float) -> np.ndarray:
    return pin.exp3(np.array([angle, 0.0, 0.0]))


def test_upright_at_height_has_not_fallen():
    assert not FALL.has_fallen(0.9, np.eye(3))
    assert not FALL.has_fallen(0.9, tilted(FALL.max_tilt - 0.01))


def test_low_or_tilted_has_fallen():
    assert FALL.has_fallen(FALL.min_com_height - 0.01, np.eye(3))
    assert FALL.has_fallen(0.9, tilted(FALL.max_tilt + 0.01))
    assert FALL.has_fallen(0.9, tilted(math.pi))


def test_nan_counts_as_a_fall():
    assert FALL.has_fallen(float("nan"), np.eye(3))
    assert FALL.has_fallen(0.9, np.full((3, 3), np.nan))  # a NaN rotation is not upright
