"""Where things live in a run's Rerun recording; the recording writes here, the blueprint shows it.

Each engine's recording has its own recording id (the run name), so the viewer keeps the engines
apart. Inside, every entity that differs between engines carries the engine in its path:
`/world/robot/<engine>/...` for the 3D scene and `/series/<quantity>/<engine>` or
`/phase/<axis>/normalized/<engine>` for plots. Recordings of one scenario can therefore also be
merged into one recording (`rerun rrd route --recording-id ...`) and overlaid without overwriting
each other, and one blueprint, which only names `<quantity>/**` subtrees, fits every engine.
"""

from __future__ import annotations

import re

TIMELINE = "sim_time"  # simulated seconds
WORLD = "/world"
GROUND = f"{WORLD}/ground"
OBSTACLES = f"{WORLD}/obstacles"
ROBOTS = f"{WORLD}/robot"
SERIES = "/series"
PHASE = "/phase"
EVENTS = "/events"

# Time series: entity name -> (columns, what the view is called).
SCALAR_SERIES: dict[str, tuple[tuple[str, ...], str]] = {
    "com_x": (("com_x",), "CoM x [m]"),
    "com_y": (("com_y",), "CoM y [m]"),
    "com_z": (("com_z",), "z_CoM [m]"),
    "com_vx": (("com_vx",), "CoM velocity x [m/s]"),
    "com_vy": (("com_vy",), "CoM velocity y [m/s]"),
    "com_vz": (("com_vz",), "CoM velocity z [m/s]"),
    "grf_model": (("grf_model_x", "grf_model_y", "grf_model_z"), "GRF, model eq. (13), stance foot [N]"),
    "grf_left": (("grf_left_x", "grf_left_y", "grf_left_z"), "GRF, engine, left foot [N]"),
    "grf_right": (("grf_right_x", "grf_right_y", "grf_right_z"), "GRF, engine, right foot [N]"),
    "task_scale": (("task_scale",), "task scale s of the unilateral guard (1: the paper's law)"),
}
TORQUES = "tau"
SWING_TIME = "swing_time"
CONTACT = "contact"
PHASE_AXES = ("x", "y", "z")


def application_id(scenario: str) -> str:
    """One application id per scenario: the viewer gives recordings that share it one blueprint.
    Rerun 0.41 requires ids that are valid entry names and rewrites others (a '/' becomes
    'wbos-bench-flat7df1'), so the scenario's name is reduced to letters, digits, '_' and '-'."""
    return "wbos-bench-" + re.sub(r"[^A-Za-z0-9_-]", "-", scenario)


def robot(engine: str) -> str:
    return f"{ROBOTS}/{engine}"


def series(quantity: str, engine: str) -> str:
    return f"{SERIES}/{quantity}/{engine}"


def phase(axis: str) -> str:
    return f"{PHASE}/com_{axis}"


def phase_normalized(axis: str) -> str:
    """Carries the display scaling; the view's origin is its parent, so the scaling applies."""
    return f"{phase(axis)}/normalized"


def events(engine: str) -> str:
    return f"{EVENTS}/{engine}"
