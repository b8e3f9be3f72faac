"""Per-tick record of a run: preallocated columns, filled a block of rows at a time, saved as Parquet.

One row per control tick. `record` keeps each row aside as it arrives, in pieces as the loop holds
them: the controller's outputs as one vector (core_controller.controller.OUTPUT_LAYOUT), q, v and
each foot's contact force, a numpy copy apiece, then the scalars; a block of them is written into
the columns (COLUMNS' order) at once. The push is written by its own method, so a scenario without
a push writes nothing for it. The timings are kept aside in a list per column (an append costs a
tenth of a numpy call) and written into their columns a block at a time too.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from backends.base import FootContact
from core_controller.controller import OUTPUT_LAYOUT, OUTPUT_SLICES, ControlOutput, places
from core_controller.robot import ACTUATED_JOINTS, SIDES

PUSH_COLUMNS = ("push_x", "push_y", "push_z")  # external force on the torso during this tick [N], world frame
# Where the tick's wall time went [us]: the controller's step, the engine's steps (all sub-steps of
# the tick) and everything else in the loop. They differ between identical runs.
TIMING_COLUMNS = ("controller_us", "engine_step_us", "overhead_us")
COLUMNS: tuple[str, ...] = (
    "t",
    "com_x",
    "com_y",
    "com_z",
    "com_vx",
    "com_vy",
    "com_vz",
    "com_az_cmd",
    "stance",
    "target_x",
    "target_y",
    "swing_x",
    "swing_y",
    "swing_z",
    "swing_ref_x",
    "swing_ref_y",
    "swing_ref_z",
    "contact_left",
    "contact_right",
    *(f"foot_{side}_{axis}" for side in SIDES for axis in "xyz"),
    *(f"tau_{j}" for j in ACTUATED_JOINTS),
    "grf_model_x",
    "grf_model_y",
    "grf_model_z",  # eq. (13), on the stance foot
    "task_scale",  # the unilateral guard's s: the tasks ran at s u (1: untouched)
    *(f"grf_{side}_{axis}" for side in SIDES for axis in "xyz"),  # the engine's contact force
    "base_x",
    "base_y",
    "base_z",
    "base_qx",
    "base_qy",
    "base_qz",
    "base_qw",
    *(f"q_{j}" for j in ACTUATED_JOINTS),
    *(f"dq_{j}" for j in ACTUATED_JOINTS),
    *PUSH_COLUMNS,
    *TIMING_COLUMNS,
)
STANCE_CODE = {"left": 0.0, "right": 1.0}
STANCE_NAME = {0: "left", 1: "right"}


def _span(first: str, count: int) -> slice:
    start = COLUMNS.index(first)
    return slice(start, start + count)


T, COM_AZ, STANCE, TASK_SCALE = COLUMNS.index("t"), COLUMNS.index("com_az_cmd"), COLUMNS.index("stance"), COLUMNS.index("task_scale")
CONTACT = {side: COLUMNS.index(f"contact_{side}") for side in SIDES}
COM_POS, COM_VEL = _span("com_x", 3), _span("com_vx", 3)
TARGET, SWING, SWING_REF = _span("target_x", 2), _span("swing_x", 3), _span("swing_ref_x", 3)
FOOT = {side: _span(f"foot_{side}_x", 3) for side in SIDES}
GRF = {side: _span(f"grf_{side}_x", 3) for side in SIDES}
TAU, GRF_MODEL = _span(f"tau_{ACTUATED_JOINTS[0]}", len(ACTUATED_JOINTS)), _span("grf_model_x", 3)
Q = _span("base_x", 7 + len(ACTUATED_JOINTS))  # base pose and joint angles: q as it is
DQ = _span(f"dq_{ACTUATED_JOINTS[0]}", len(ACTUATED_JOINTS))
PUSH, TIMING = _span(PUSH_COLUMNS[0], 3), _span(TIMING_COLUMNS[0], 3)


OUTPUT_COLUMNS = {  # where each of the controller's outputs goes
    "tau": TAU,
    "target_xy": TARGET,
    "swing_ref": SWING_REF,
    "swing_pos": SWING,
    "foot_left": FOOT["left"],
    "foot_right": FOOT["right"],
    "com_pos": COM_POS,
    "com_vel": COM_VEL,
    "com_acc_cmd": slice(COM_AZ, COM_AZ + 1),
    "grf_model": GRF_MODEL,
    "task_scale": slice(TASK_SCALE, TASK_SCALE + 1),
}


def _indices(span: slice) -> list[int]:
    return list(range(span.start, span.stop))


# A row as it arrives, piece by piece, each value's column (None: the base velocity, not recorded).
ARRIVING: dict[str, list[int | None]] = {
    "outputs": [column for name, _ in OUTPUT_LAYOUT for column in _indices(OUTPUT_COLUMNS[name])],
    "q": [*_indices(Q)],
    "v": [*(None,) * 6, *_indices(DQ)],
    **{f"grf_{side}": [*_indices(GRF[side])] for side in SIDES},
    "t": [T],
    "stance": [STANCE],
    **{f"contact_{side}": [CONTACT[side]] for side in SIDES},
}
_at, _arrived = places((name, len(piece)) for name, piece in ARRIVING.items()), [column for piece in ARRIVING.values() for column in piece]
AT_OUTPUTS, AT_Q, AT_V, AT_T, AT_STANCE = _at["outputs"], _at["q"], _at["v"], _at["t"].start, _at["stance"].start
AT_GRF, AT_CONTACT = {side: _at[f"grf_{side}"] for side in SIDES}, {side: _at[f"contact_{side}"].start for side in SIDES}
AT_COM_POS, AT_COM_VEL = OUTPUT_SLICES["com_pos"], OUTPUT_SLICES["com_vel"]  # the outputs are the first piece
ARRIVED_FROM = np.array([i for i, column in enumerate(_arrived) if column is not None])
ARRIVED_INTO = np.array([column for column in _arrived if column is not None])

GROWTH_ROWS = 65_536  # rows added at a time: a run's memory follows its simulated time, not its requested duration
TIMED_ROWS = 1024  # the rows (or timings) kept aside at most before they go into their columns


class TimeSeries:
    def __init__(self, capacity: int):
        self.capacity = capacity  # the rows of the whole run
        self._data = np.empty((0, len(COLUMNS)))
        self.rows = 0
        self._arriving = np.empty((TIMED_ROWS, len(_arrived)))  # the rows from `_arrived_rows` on, not yet in their columns
        self._arrived_rows = 0
        # per timing column, those of the rows from `_timed_rows` on, not yet in their columns
        self._timings: tuple[list[float], list[float], list[float]] = ([], [], [])
        self._timed_rows = 0

    def _grow(self) -> None:
        """Double the rows held, up to the whole run's (which then needs no copy at the end, `frame`).
        In place: no view of the buffer outlives a `record` call, and a large block is extended by
        the allocator without a copy or a second buffer."""
        held = len(self._data)
        self._data.resize((min(self.capacity, max(GROWTH_ROWS, 2 * held)), len(COLUMNS)), refcheck=False)
        self._data[held:] = np.nan
        self._data[held:, PUSH] = 0.0  # no push unless `push` says otherwise

    def record(
        self,
        t: float,
        out: ControlOutput,
        contacts: dict[str, FootContact],
        q: np.ndarray,
        v: np.ndarray,
        com: tuple[np.ndarray, np.ndarray],
    ) -> None:
        """Start a row; q, v and com (position, velocity) are the true state, not what the controller saw
        (com is the controller's own, out.com_pos and out.com_vel, unless a hook changed what it saw)."""
        if self.rows == len(self._data):
            self._grow()
        if self.rows - self._arrived_rows == TIMED_ROWS:
            self._arrived()
        row = self._arriving[self.rows - self._arrived_rows]
        row[AT_OUTPUTS] = out.flat()
        if com[0] is not out.com_pos:
            row[AT_COM_POS], row[AT_COM_VEL] = com
        row[AT_Q], row[AT_V] = q, v
        for side in SIDES:
            contact = contacts[side]
            row[AT_GRF[side]], row[AT_CONTACT[side]] = contact.force, contact.in_contact
        row[AT_T], row[AT_STANCE] = t, STANCE_CODE[out.stance]
        self.rows += 1

    def push(self, force: np.ndarray) -> None:
        """The external force of the row just recorded."""
        self._data[self.rows - 1, PUSH] = force

    def timing(self, controller_us: float, engine_step_us: float, overhead_us: float) -> None:
        """Where the wall time of the row just recorded went (every row has its timing, in order)."""
        controller, engine, overhead = self._timings
        controller.append(controller_us)
        engine.append(engine_step_us)
        overhead.append(overhead_us)
        if len(overhead) == TIMED_ROWS:
            self._timed()

    def _arrived(self) -> None:
        """The rows kept aside, into their columns."""
        start, rows = self._arrived_rows, self.rows - self._arrived_rows
        self._data[start : start + rows, ARRIVED_INTO] = self._arriving[:rows, ARRIVED_FROM]
        self._arrived_rows += rows

    def _timed(self) -> None:
        """The timings kept aside, into their columns."""
        start, rows = self._timed_rows, len(self._timings[0])
        for column, kept in zip(range(TIMING.start, TIMING.stop), self._timings):
            self._data[start : start + rows, column] = kept
        self._timed_rows += rows
        self._timings = ([], [], [])

    def recorded_since(self, start: int) -> pd.DataFrame:
        """The rows recorded from row `start` on, while the run goes on: a view of the loop's memory,
        to read before the loop goes on (stance and contacts as their codes)."""
        self._arrived()
        self._timed()
        return pd.DataFrame(self._data[start : self.rows], columns=list(COLUMNS), copy=False)

    def frame(self) -> pd.DataFrame:
        """The rows recorded as a table, called once the run has ended: over the same memory when
        the run used all of it (a long run's copy is costly), a copy when it ended early,
        so that a run that fell at once does not keep its whole duration's rows alive."""
        self._arrived()
        self._timed()
        df = pd.DataFrame(self._data[: self.rows], columns=list(COLUMNS), copy=self.rows < len(self._data))
        df["stance"] = pd.Categorical.from_codes(df["stance"].to_numpy().astype(np.int8), categories=[STANCE_NAME[0], STANCE_NAME[1]])
        for side in SIDES:
            df[f"contact_{side}"] = df[f"contact_{side}"].astype(bool)
        return df
