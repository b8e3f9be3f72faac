"""`wbos-bench accuracy`: which engine is closer to the physics, measured on the project's own biped
(docs/design.md §9), per engine, at every time step of the dt sweep and at every setting of the
settings sweep: conservation without contact, drop and rest, contact cases of known answer, local
error against the same engine at a sixteenth of the step, the engines against each other at a
fine step, and the replay and state contracts. Writes DIR/accuracy/<table>.{parquet,csv}, each
command's rows merged with the folder's (`tables`); the report reads them."""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import pandas as pd
from tqdm import tqdm

from core_controller.robot import STANDARD_GRAVITY, RobotDescription
from core_controller.robots import DEFAULT_ROBOT, robot_class
from scenarios.limits import LIMITS, Range, check_values
from scenarios.parameters import param

from ..processes.pool import LocalPool, Task
from ..sweeps.dt import DtSweep
from ..sweeps.settings import ALTERNATIVES
from .conservation import FlightParams, free_fall, free_flight
from .divergence import divergence
from .drop import DropParams, drop_and_rest
from .known_answers import KnownAnswerParams, known_answer_rows
from .replay import determinism, state_contract
from .stepping import DEFAULT_SETTING, REFERENCE, Case
from .tables import ACCURACY, claim, ordered, write_tables
from .windows import REFEREE, WALK_DT, Walk, WindowParams, cross_engine, local_error, record_walk, refereed

TABLES = ("conservation", "drop", "known_answers", "local_error", "cross_engine", "divergence", "replay", "state_contract")
MIN_STEPS = 10  # of the coarsest time step in every stepped duration: fewer measure no drift


@dataclass(frozen=True)
class AccuracyParams:
    robot: str = param(DEFAULT_ROBOT, "", "the robot measured, a --robot key")
    referee: bool = param(
        True, "", "the reference engine (rigid contact, the exact cone, converged) measured beside the engines, and each judged against it"
    )
    steps: tuple[float, ...] = param(DtSweep().steps, "s", "engine time steps (the dt sweep's)")
    settings: bool = param(True, "", "every alternative setting of the settings sweep, one changed at a time, besides the defaults")
    seed: int = param(0, "", "seed of the tumbling robot's initial state")
    flight_duration: float = param(5.0, "s", "zero gravity, torques zero: the tumble's length")
    fall_duration: float = param(2.0, "s", "under gravity, no contact: the free fall's length")
    base_speed: float = param(0.5, "m/s", "scale of the tumble's random base velocity")
    base_rotation: float = param(
        0.1, "rad/s", "scale of the tumble's random base angular velocity (faster, the free legs reach their limits)"
    )
    joint_rate: float = param(0.02, "rad/s", "scale of the tumble's random joint rates")
    drop_height: float = param(0.05, "m", "of the feet above the ground at the drop's start")
    drop_duration: float = param(2.5, "s", "the drop and the rest after it")
    rest_window: float = param(1.0, "s", "at the drop's end, over which rest is measured")
    known_answer_steps: tuple[float, ...] = param(
        (0.001,), "s", "engine time steps of the known-answer contact cases at the alternative settings (the defaults: accuracy.steps)"
    )
    slide_speed: float = param(1.0, "m/s", "of the held robot at the start of a slide")
    slide_frictions: tuple[float, ...] = param((0.3, 0.5), "", "ground friction coefficients of the slides")
    slide_headings: tuple[float, ...] = param((0.0, 45.0, 90.0), "deg", "directions of the slides in the world")
    incline_friction: float = param(0.3, "", "ground friction coefficient of the incline")
    incline_headings: tuple[float, ...] = param((0.0, 45.0), "deg", "downhill directions of the incline in the world")
    incline_margin: float = param(2.0, "deg", "the incline's slope below and above the friction angle atan(mu)")
    case_hold_frequency: float = param(
        150.0,
        "rad/s",
        "natural frequency of the drop's and the known-answer cases' hold of the joints and the torso (the robot in the air)",
    )
    walk_duration: float = param(6.0, "s", "the closed-loop flat walk whose states start the windows")
    walk_settle: float = param(2.0, "s", "windows start after this time of the walk")
    windows_per_kind: int = param(3, "", "windows per kind of start: at a touchdown, mid swing, just before a touchdown")
    window: float = param(0.05, "s", "of open-loop stepping per window")
    refinement: int = param(16, "", "the reference of a window steps at dt / refinement")
    cross_engine_dt: float = param(0.00025, "s", "the step at which the engines are compared with each other")
    sample_period: float = param(0.001, "s", "states sampled this often (every step, when it is longer)")
    replay_duration: float = param(2.0, "s", "of the flat scenario run thrice for the replay contract")
    round_trips: int = param(20, "", "random states set and read back for the state contract")

    # A value outside these makes a figure that measures nothing (no step taken, no momentum to drift, a drop from below the ground).
    LIMITS: ClassVar[dict[str, Range]] = {
        **dict.fromkeys(("accuracy.steps", "accuracy.known_answer_steps", "accuracy.cross_engine_dt"), LIMITS["dt"]),
        "accuracy.seed": LIMITS["seed"],
        **dict.fromkeys(("accuracy.flight_duration", "accuracy.fall_duration", "accuracy.drop_duration"), Range(0, 60, "s", open_low=True)),
        "accuracy.base_speed": Range(0, 10, "m/s", open_low=True),  # the linear momentum drift is relative to it
        "accuracy.base_rotation": Range(0, 10, "rad/s", open_low=True),  # and the angular momentum's to this
        "accuracy.joint_rate": Range(0, 10, "rad/s"),
        "accuracy.drop_height": Range(0, 1, "m", open_low=True),
        "accuracy.rest_window": Range(0, 60, "s", open_low=True),
        **dict.fromkeys(("accuracy.walk_duration", "accuracy.replay_duration"), Range(0.01, 600, "s")),
        "accuracy.walk_settle": Range(0, 600, "s"),
        "accuracy.windows_per_kind": Range(1, 100),
        "accuracy.window": Range(0, 1, "s", open_low=True),
        "accuracy.refinement": Range(2, 1024),
        "accuracy.sample_period": Range(1e-5, 1, "s"),
        "accuracy.round_trips": Range(1, 10_000),
        "accuracy.slide_speed": Range(0, 10, "m/s", open_low=True),
        **dict.fromkeys(("accuracy.slide_frictions", "accuracy.incline_friction"), Range(0, 5, open_low=True)),
        **dict.fromkeys(("accuracy.slide_headings", "accuracy.incline_headings"), Range(-360, 360, "deg")),
        "accuracy.incline_margin": Range(0, 10, "deg", open_low=True),  # atan(mu) + the margin stays below 90 deg
        "accuracy.case_hold_frequency": Range(0, 1e4, "rad/s", open_low=True),
    }

    def __post_init__(self) -> None:
        check_values({f"accuracy.{f.name}": getattr(self, f.name) for f in dataclasses.fields(self)}, self.LIMITS)
        if not self.steps or len(set(self.steps)) != len(self.steps):
            raise ValueError(f"accuracy.steps must be one or more different steps, got {','.join(f'{s:g}' for s in self.steps)}")
        coarsest = max(self.steps)
        for name in ("flight_duration", "fall_duration", "drop_duration", "window"):
            if getattr(self, name) < MIN_STEPS * coarsest:
                raise ValueError(
                    f"accuracy.{name} = {getattr(self, name):g} s is fewer than {MIN_STEPS} steps of the coarsest accuracy.steps "
                    f"({coarsest:g} s): at least {MIN_STEPS * coarsest:g} s"
                )
        landed = math.sqrt(2 * self.drop_height / STANDARD_GRAVITY)  # [s] the fall to the ground
        if self.rest_window >= self.drop_duration - landed or self.walk_settle >= self.walk_duration:
            raise ValueError(
                f"accuracy.rest_window must end the drop after the feet land (the fall takes {landed:.2f} s: accuracy.drop_duration "
                f"- accuracy.rest_window > {landed:.2f} s), accuracy.walk_settle be shorter than accuracy.walk_duration"
            )
        robot_class(self.robot)  # an unknown robot: ValueError naming the known ones
        if not self.slide_frictions:
            raise ValueError("accuracy.slide_frictions must be one or more friction coefficients")

    def flight(self, height: float) -> FlightParams:
        return FlightParams(self.seed, height, self.base_speed, self.base_rotation, self.joint_rate, self.sample_period)

    def drop(self) -> DropParams:
        return DropParams(self.drop_height, self.drop_duration, self.rest_window, self.case_hold_frequency)

    def windows(self) -> WindowParams:
        return WindowParams(self.window, self.refinement, self.sample_period)

    def known_answers(self) -> KnownAnswerParams:
        return KnownAnswerParams(
            self.slide_speed,
            self.slide_frictions,
            self.slide_headings,
            self.incline_friction,
            self.incline_headings,
            self.incline_margin,
            hold_frequency=self.case_hold_frequency,
            sample_period=self.sample_period,
        )


FLIGHT_HEIGHT = 10.0  # [m]: the tumble never reaches the ground


def fall_height(p: AccuracyParams) -> float:
    """[m] from which the robot falls for the whole fall without reaching the ground."""
    return FLIGHT_HEIGHT + 0.5 * STANDARD_GRAVITY * p.fall_duration**2 + 3 * p.base_speed * p.fall_duration


def settings_of(engines: list[str], p: AccuracyParams) -> dict[str, list[str]]:
    """Per engine, its defaults and (unless accuracy.settings=false) each alternative setting."""
    return {e: [DEFAULT_SETTING, *(f"{k}={v}" for k, v in ALTERNATIVES.get(e, ()) if p.settings)] for e in engines}


def cases(engines: list[str], p: AccuracyParams) -> list[Case]:
    """Every engine at its defaults and at each alternative setting, at every step."""
    return [Case(e, s, dt) for e, settings in settings_of(engines, p).items() for s in settings for dt in p.steps]


# Per engine, the settings that can change a step without contact; every other alternative setting
# changes contact alone, so its conservation rows would be its defaults' bit for bit, and are not
# measured again (tests/test_accuracy.py holds one of each engine to that).
CONTACT_FREE_SETTINGS = {"mujoco": ("integrator",), "drake": ("discrete_solver",)}


def conservation_cases(engines: list[str], p: AccuracyParams) -> list[Case]:
    """The cases whose conservation rows measure something: Pinocchio's own integration, and each
    engine (the reference's is Pinocchio's) at its defaults and its contact-free settings."""
    return [
        *(Case(REFERENCE, DEFAULT_SETTING, dt) for dt in p.steps),
        *(
            c
            for c in cases(engines, p)
            if c.engine != REFEREE
            and (c.setting == DEFAULT_SETTING or c.setting.partition("=")[0] in CONTACT_FREE_SETTINGS.get(c.engine, ()))
        ),
    ]


def known_answer_cases(engines: list[str], p: AccuracyParams) -> list[Case]:
    """Every engine at its defaults at every step, at each alternative setting at the known-answer
    steps, the reference at those steps (the slowest engine; its own convergence in dt is
    `reference_convergence`'s); the finest steps, the longest tasks, first."""
    chosen = [
        Case(e, s, dt)
        for e, settings in settings_of(engines, p).items()
        for s in settings
        for dt in (p.steps if s == DEFAULT_SETTING and e != REFEREE else p.known_answer_steps)
    ]
    return sorted(chosen, key=lambda c: c.dt)


Row = dict[str, Any]  # a table row


def _case_columns(case: Case) -> Row:
    return {"engine": case.engine, "setting": case.setting, "dt": case.dt}


def robot_of(p: AccuracyParams) -> RobotDescription:
    return robot_class(p.robot)()


def conservation_rows(case: Case, p: AccuracyParams) -> list[Row]:
    robot = robot_of(p)
    return [
        {**_case_columns(case), "measure": "free_flight", **free_flight(case, robot, p.flight(FLIGHT_HEIGHT), p.flight_duration)},
        {**_case_columns(case), "measure": "free_fall", **free_fall(case, robot, p.flight(fall_height(p)), p.fall_duration)},
    ]


def drop_rows(case: Case, p: AccuracyParams) -> list[Row]:
    return [{**_case_columns(case), **drop_and_rest(case, robot_of(p), p.drop())}]


def known_answers_rows(case: Case, p: AccuracyParams) -> list[Row]:
    return known_answer_rows(case, robot_of(p), p.known_answers())


def walk_task(engine: str, p: AccuracyParams) -> Walk:
    """The engine's walk, and with the referee its windows stepped on the reference at the fine step."""
    walk = record_walk(engine, p.walk_duration, p.walk_settle, p.windows_per_kind, p.robot)
    return refereed(walk, robot_of(p), p.cross_engine_dt, p.windows()) if p.referee else walk


def local_error_rows(case: Case, p: AccuracyParams, walk: Walk) -> list[Row]:
    return [{**_case_columns(case), "refinement": p.refinement, **local_error(case, robot_of(p), walk, p.windows())}]


def replay_rows(engines: list[str], p: AccuracyParams) -> list[Row]:
    return determinism(engines, p.replay_duration, p.robot)


def state_rows(engine: str, p: AccuracyParams) -> list[Row]:
    return [state_contract(engine, robot_of(p), p.round_trips, p.replay_duration, p.seed)]


def cross_engine_rows(engines: list[str], p: AccuracyParams, walks: list[Walk]) -> list[Row]:
    return cross_engine(engines, robot_of(p), walks, p.cross_engine_dt, p.windows())


def failed_row(columns: Row, error: BaseException) -> Row:
    return {**columns, "valid": False, "invalid_reasons": f"failed: {type(error).__name__}: {error}"}


def guarded(columns: Row, measure: Callable[..., list[Row]], *args: object) -> list[Row]:
    """The measure's rows, or one row of `columns` that says why it has none (an engine that
    diverged, a walk that fell): a failure is a result of the table, never a lost table."""
    try:
        return measure(*args)
    except Exception as error:
        return [failed_row(columns, error)]


@dataclass
class AccuracyOutcome:
    tables: dict[str, pd.DataFrame]  # this command's rows
    wall_time: float  # [s]
    kept: int = 0  # rows of other cases kept in DIR/accuracy from earlier commands (experiments.accuracy.tables)


def measured_engines(engines: list[str], p: AccuracyParams) -> list[str]:
    """The engines named, and the reference after them when it referees and was not named."""
    return [*engines, *([REFEREE] if p.referee and REFEREE not in engines else [])]


def run_accuracy(
    engines: list[str], out: Path, p: AccuracyParams = AccuracyParams(), workers: int | None = None, progress: bool = True
) -> AccuracyOutcome:
    """Every measure for every case of the engines (and the referee, `measured_engines`), on a pool
    of `workers` processes (one per core, experiments.processes.pool); a measure whose worker died
    twice is a failed row. Every row names the robot. The rows merged into DIR/accuracy's tables
    (experiments.accuracy.tables)."""
    claim(out, dataclasses.asdict(p))  # other parameters than the folder's: refused before anything runs
    start = time.perf_counter()
    engines = measured_engines(engines, p)
    rows: dict[str, list[Row]] = {table: [] for table in TABLES}
    measures: dict[Task, tuple[str, Row]] = {}  # a measure's task -> its table and the columns that say what failed
    walking: dict[Task, str] = {}  # the task of an engine's walk, whose states start its windows -> the engine
    walks, walk_failures = {}, {}

    def measure(table: str, columns: Row, task: Callable[..., list[Row]], *args: object) -> None:
        measures[submitted := Task(guarded, (columns, task, *args))] = (table, columns)
        pool.submit(submitted)

    with LocalPool(max(1, workers or os.cpu_count() or 1)) as pool, tqdm(desc="accuracy", unit="task", disable=not progress) as bar:
        for e in engines:
            walking[walk := Task(walk_task, (e, p))] = e
            pool.submit(walk)
        for case in conservation_cases(engines, p):
            measure("conservation", _case_columns(case), conservation_rows, case, p)
        for case in cases(engines, p):
            measure("drop", _case_columns(case), drop_rows, case, p)
        for case in known_answer_cases(engines, p):
            measure("known_answers", _case_columns(case), known_answers_rows, case, p)
        measure("replay", {"engine": ",".join(engines)}, replay_rows, engines, p)
        for e in engines:
            measure("state_contract", {"engine": e}, state_rows, e, p)
        bar.total = len(measures) + len(cases(engines, p)) + (len(engines) > 1)
        for ended in pool.completed():
            if ended.task in walking:
                engine = walking.pop(ended.task)
                if ended.error is None:
                    walks[engine] = ended.value
                else:
                    walk_failures[engine] = f"failed: the walk that starts the windows: {type(ended.error).__name__}: {ended.error}"
                if walking:
                    continue
                for case in sorted(cases(engines, p), key=lambda c: c.dt):  # every walk has ended: the windows, the finest steps first
                    if case.engine in walks:
                        measure("local_error", _case_columns(case), local_error_rows, case, p, walks[case.engine])
                    else:
                        rows["local_error"].append({**_case_columns(case), "valid": False, "invalid_reasons": walk_failures[case.engine]})
                        bar.update()
                if len(walks) > 1:
                    walked = [e for e in engines if e in walks]
                    measure("cross_engine", {"a": ",".join(walked)}, cross_engine_rows, walked, p, [walks[e] for e in walked])
                rows["divergence"] = divergence_rows(engines, walks, walk_failures, p)
                continue
            table, columns = measures.pop(ended.task)
            rows[table] += ended.value if ended.error is None else [failed_row(columns, ended.error)]
            bar.update()
    tables = {name: ordered(pd.DataFrame([{"robot": p.robot, **row} for row in found])) for name, found in rows.items()}
    whole = write_tables(out, tables)
    kept = sum(len(whole[name]) - len(tables[name]) for name in tables)
    return AccuracyOutcome(tables, time.perf_counter() - start, kept)


def divergence_rows(engines: list[str], walks: dict[str, Walk], failures: dict[str, str], p: AccuracyParams) -> list[Row]:
    """Each engine's walk against the reference's (`divergence`), when the referee walked."""
    if not p.referee:
        return []
    reference = walks.get(REFEREE)
    rows = []
    for engine in (e for e in engines if e != REFEREE):
        columns = {"engine": engine, "setting": DEFAULT_SETTING, "dt": WALK_DT}
        if reference is None or engine not in walks:
            reason = failures.get(engine) or failures.get(REFEREE, "failed: the reference walk")
            rows.append({**columns, "valid": False, "invalid_reasons": reason})
        else:
            rows.append({**columns, **divergence(walks[engine], reference)})
    return rows


__all__ = [
    "ACCURACY",
    "CONTACT_FREE_SETTINGS",
    "REFEREE",
    "AccuracyOutcome",
    "AccuracyParams",
    "TABLES",
    "cases",
    "conservation_cases",
    "known_answer_cases",
    "measured_engines",
    "run_accuracy",
]
