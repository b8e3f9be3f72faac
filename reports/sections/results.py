"""The results table: one row per run, robot x engine x scenario, with what the paper's step count is
against ours."""

from __future__ import annotations

import numpy as np

from .. import paper
from ..document import Block, Heading, Paragraph, fmt
from ..folder import ResultsFolder
from ..plots import PlotParams
from .runs import Column, Row, outcome, run_table, runs_or_why_none


def _scaled(row: Row, key: str, scale: float) -> float | None:
    value = paper.number(row, key)
    return None if value is None else scale * value


def _walking(row: Row) -> str | None:
    """The speed reached along the command, beside the command, for a run that walks."""
    command = row.get("walk_velocity_commanded")
    speed = float(np.hypot(*command)) if isinstance(command, (list, tuple, np.ndarray)) and len(command) == 2 else 0.0
    return None if not speed else f"{fmt(row.get('walk_speed_mean'), '{:.3f}')} of {speed:.3f}"


def _torque(row: Row) -> str | None:
    """The largest joint torque used against the robot's effort limit."""
    peak, limit = paper.number(row, "torque_peak"), paper.number(row, "torque_limit")
    return None if peak is None or not limit else f"{peak:.3g} of {limit:g} ({peak / limit:.0%})"


COLUMNS: tuple[Column, ...] = (
    ("outcome", outcome, "{}"),
    ("sim time [s]", lambda r: r.get("sim_time"), "{:.1f}"),
    ("swings (our steps)", paper.swings, "{:.0f}"),
    ("strides", paper.strides, "{:.1f}"),
    ("swing mean [s]", lambda r: r.get("swing_time_mean"), "{:.4f}"),
    ("swing std [s]", lambda r: r.get("swing_time_std"), "{:.4f}"),
    ("z_CoM min [m]", lambda r: r.get("com_z_min"), "{:.4f}"),
    ("z_CoM max [m]", lambda r: r.get("com_z_max"), "{:.4f}"),
    ("z_CoM band [mm]", lambda r: _scaled(r, "com_z_band", 1000), "{:.2f}"),
    ("CoM xy excursion [m]", lambda r: r.get("com_xy_max_excursion"), "{:.3f}"),
    ("walking speed [m/s], commanded", _walking, "{}"),
    ("peak torque [N*m] of the limit", _torque, "{}"),
    ("torque at the limit", lambda r: r.get("torque_saturated_fraction"), "{:.2%}"),
    ("GRF eq. (13) pulling", lambda r: r.get("grf_model_pulling_fraction"), "{:.2%}"),
    ("GRF eq. (13) outside friction cone", lambda r: r.get("grf_model_outside_cone_fraction"), "{:.2%}"),
    ("tasks slowed by the unilateral guard", lambda r: r.get("guarded_fraction"), "{:.3%}"),
    ("push applied in full", lambda r: r.get("push_complete"), "{}"),
    ("push recovered", lambda r: r.get("recovered"), "{}"),
    ("steps to recover", lambda r: r.get("steps_to_recover"), "{:.0f}"),
    (
        "obstacle placed, reached",
        lambda r: (
            None
            if paper.flag(r, "obstacle_placed") is None
            else f"{fmt(paper.flag(r, 'obstacle_placed'))}, {fmt(paper.flag(r, 'obstacle_reached'))}"
        ),
        "{}",
    ),
    ("obstacle touchdowns", lambda r: r.get("obstacle_touchdowns"), "{:.0f}"),
    ("slip per step [mm]", lambda r: _scaled(r, "slip_per_step_mean", 1000), "{:.2f}"),
    ("slip total [m]", lambda r: r.get("slip_distance"), "{:.3f}"),
)


def blocks(folder: ResultsFolder, params: PlotParams) -> list[Block]:
    return [
        Heading("Results: robot x engine x scenario"),
        Paragraph(
            "Our `steps` count swings: touchdowns that switch stance. A stride is two swings (left and right). "
            "The paper's 717 steps in 300 s equal its nominal 2.38 Hz x 300 s, while its 0.158 s swings with "
            "instantaneous double support mean about 6 swings a second: its 'step' is our stride, and it is compared "
            "with our strides below (scaled to 300 s when a run is shorter). The two figures do not agree with each "
            "other: 0.158 s swings make 949 strides in 300 s, 717 strides make 0.209 s swings. A run that meets the "
            "paper's swing time therefore misses its step count by about a third, and one that meets the count misses the swing time."
        ),
        runs_or_why_none(folder, run_table(folder, COLUMNS), "One row per run (results.parquet)"),
    ]
