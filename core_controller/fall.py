"""The one definition of a fall: a result, not an error."""

from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np


@dataclass(frozen=True)
class FallCriterion:
    min_com_height: float = 0.6  # [m]
    max_tilt: float = 0.8  # [rad] between torso z axis and world z

    def has_fallen(self, com_z: float, torso_rotation: np.ndarray) -> bool:
        tilt = math.acos(max(-1.0, min(1.0, float(torso_rotation[2, 2]))))
        return not (com_z >= self.min_com_height and tilt <= self.max_tilt)  # NaN counts as a fall
