"""The one definition of a fall: a result, not an error."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FallCriterion:
    min_com_height: float = 0.6  # [m]
    max_tilt: float = 0.8  # [rad] between torso z axis and world z

    def has_fallen(self, com_z: float, torso_rotation: np.ndarray) -> bool:
        up = float(torso_rotation[2, 2])  # cos(tilt); min/max would turn a NaN into upright
        tilt = math.acos(max(-1.0, min(1.0, up))) if math.isfinite(up) else math.inf
        return not (com_z >= self.min_com_height and tilt <= self.max_tilt)  # NaN counts as a fall
