"""The viewer layout for the runs' recordings: the robot in 3D with the events log, the CoM phase
portraits, and the time series. It names only `layout` subtrees, never an engine, so the same
blueprint shows one engine's recording, another's, or several merged into one.

    rerun out/runs/*/recording.rrd          # each recording carries this blueprint as its default
"""

from __future__ import annotations

from pathlib import Path

import rerun.blueprint as rrb

from . import layout

RECENT = rrb.VisibleTimeRange(
    layout.TIMELINE,
    start=rrb.TimeRangeBoundary.cursor_relative(seconds=-5.0),
    end=rrb.TimeRangeBoundary.cursor_relative(seconds=0.5),
)  # dense 1 kHz series of a 300 s run read best as a window that follows the time cursor


def _phase_view(axis: str) -> rrb.Spatial3DView:
    return rrb.Spatial3DView(
        origin=layout.phase(axis),
        name=f"CoM {axis}: velocity (up) vs position (right), normalized",
        # Straight down onto the plane z = 0, +y up on screen: a 2D plot with y pointing up.
        eye_controls=rrb.EyeControls3D(position=(0.0, 0.0, 3.2), look_target=(0.0, 0.0, 0.0), eye_up=(0.0, 1.0, 0.0)),
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.5),
    )


def _series_view(quantity: str, name: str, recent: bool = True) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(origin=f"{layout.SERIES}/{quantity}", name=name, time_ranges=[RECENT] if recent else None)


def blueprint() -> rrb.Blueprint:
    scene = rrb.Spatial3DView(
        origin=layout.WORLD,
        name="robot (boxes per link), CoM, foot target, swing foot and reference, touchdowns, push",
        eye_controls=rrb.EyeControls3D(position=(1.3, -1.6, 1.2), look_target=(0.0, 0.0, 0.5), eye_up=(0.0, 0.0, 1.0)),
    )
    series = [_series_view(quantity, name) for quantity, (_, name) in layout.SCALAR_SERIES.items()]
    series += [
        _series_view(layout.TORQUES, "joint torques [N*m]"),
        _series_view(layout.SWING_TIME, "swing time per step [s]", recent=False),
        _series_view(layout.CONTACT, "foot contact (1 = in contact)"),
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(scene, rrb.TextLogView(origin=layout.EVENTS, name="events"), row_shares=[3, 1]),
            rrb.Vertical(
                rrb.Horizontal(*(_phase_view(axis) for axis in layout.PHASE_AXES)),
                rrb.Tabs(*series),
                row_shares=[2, 3],
            ),
            column_shares=[1, 1],
        ),
        rrb.TimePanel(timeline=layout.TIMELINE),
        collapse_panels=False,
    )


def write_blueprint(path: Path, scenario: str) -> Path:
    """The blueprint as an .rbl bound to the scenario's application id (blueprints bind to one)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    blueprint().save(layout.application_id(scenario), path)
    return path


__all__ = ["blueprint", "write_blueprint"]
