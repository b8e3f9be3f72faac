"""Where each run's control ticks spent their time: the engine's steps, the controller, the rest of
the loop (docs/design.md §8), and the real-time factor."""

from __future__ import annotations

from ..document import Block, Heading
from ..folder import ResultsFolder
from ..plots import PlotParams
from .runs import Column, run_table, runs_or_why_none

COLUMNS: tuple[Column, ...] = (
    ("control rate [Hz]", lambda r: r.get("control_rate"), "{:g}"),
    *(
        (f"{part} {stat} [us]", lambda r, key=f"{column}_{stat}": r.get(key), "{:.1f}")
        for part, column in (("engine step", "engine_step_us"), ("controller", "controller_us"), ("overhead", "overhead_us"))
        for stat in ("median", "p99")
    ),
    ("real-time factor", lambda r: r.get("real_time_factor"), "{:.2f}"),
    ("wall time [s]", lambda r: r.get("wall_time"), "{:.1f}"),
)


def blocks(folder: ResultsFolder, params: PlotParams) -> list[Block]:
    return [
        Heading("Speed"),
        runs_or_why_none(
            folder,
            run_table(folder, COLUMNS),
            "Where each control tick's time goes (the engine's steps, the controller, the rest of the loop) and the real-time factor",
        ),
    ]
