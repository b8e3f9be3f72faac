"""Per-tick record of a run: preallocated columns, filled row by row, saved as Parquet."""

from __future__ import annotations

import numpy as np
import pandas as pd

from core_controller.controller import ControlOutput
from core_controller.robot import ACTUATED_JOINTS, SIDES
from backends.base import FootContact

COLUMNS: tuple[str, ...] = (
    "t",
    "com_x", "com_y", "com_z", "com_vx", "com_vy", "com_vz", "com_az_cmd",
    "stance",
    "target_x", "target_y",
    "swing_x", "swing_y", "swing_z", "swing_ref_x", "swing_ref_y", "swing_ref_z",
    "contact_left", "contact_right",
    *(f"foot_{side}_{axis}" for side in SIDES for axis in "xyz"),
    *(f"tau_{j}" for j in ACTUATED_JOINTS),
    "grf_model_x", "grf_model_y", "grf_model_z",  # eq. (13), on the stance foot
    *(f"grf_{side}_{axis}" for side in SIDES for axis in "xyz"),  # the engine's contact force
    "base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw",
    *(f"q_{j}" for j in ACTUATED_JOINTS),
    *(f"dq_{j}" for j in ACTUATED_JOINTS),
    "push_x", "push_y", "push_z",  # external force on the torso during this tick [N], world frame
    "tick_us",
)
STANCE_CODE = {"left": 0.0, "right": 1.0}
STANCE_NAME = {0: "left", 1: "right"}


class TimeSeries:
    def __init__(self, capacity: int):
        self._data = np.full((capacity, len(COLUMNS)), np.nan)
        self.rows = 0

    def record(
        self,
        t: float,
        out: ControlOutput,
        contacts: dict[str, FootContact],
        q: np.ndarray,
        v: np.ndarray,
        com: tuple[np.ndarray, np.ndarray],
        push: np.ndarray,
        tick_us: float,
    ) -> None:
        """One tick; q, v and com (position, velocity) are the true state, not what the controller saw."""
        left, right = contacts["left"], contacts["right"]
        self._data[self.rows] = (
            t, *com[0], *com[1], out.com_acc_cmd,
            STANCE_CODE[out.stance],
            *out.target_xy, *out.swing_pos, *out.swing_ref,
            left.in_contact, right.in_contact,
            *out.feet_pos["left"], *out.feet_pos["right"],
            *out.tau,
            *out.grf_model,
            *left.force, *right.force,
            *q,
            *v[6:],
            *push,
            tick_us,
        )
        self.rows += 1

    def frame(self) -> pd.DataFrame:
        df = pd.DataFrame(self._data[: self.rows], columns=list(COLUMNS))
        df["stance"] = df["stance"].astype(int).map(STANCE_NAME).astype("category")
        for side in SIDES:
            df[f"contact_{side}"] = df[f"contact_{side}"].astype(bool)
        return df
