"""`wbos-bench sweep`: families of ordinary runs that map where the controller stops coping.

Every point of a sweep is a normal run (`execute()`: its own folder, a row in DIR/results, keyed by
its name, which its parameters make), its RunConfig.tag saying what the point is and its
RunConfig.sweep_id the sweep that made it. A sweep is a list of searches, each deciding its next
run from the results of its previous ones; the figures derived from them land in
DIR/sweeps/<sweep_id>.{parquet,csv}, beside the sweep's record (experiments.sweep_record,
docs/design.md §11). A point whose disturbance did not happen is neither survived nor fallen.

- push: per engine, horizontal direction and moment of the gait, the largest impulse recovered,
  by bisection. The force acts where the line through the torso's CoM along the push direction
  enters the torso box (the surface facing away from the push, at CoM height), so every push is a
  pure linear impulse on the torso with no moment about its CoM; at 90 degrees this is the paper
  scenario's point (0, -0.15, 0.25). Pushes come at push.time = 6 s, so that the 5 s pre-push
  band `recovered` compares against starts after the 1 s settling, and the recovery window is
  5 s instead of the paper scenario's 20 s: a shorter run per probe, and a push that is not
  absorbed within 5 s is not a recovery in a few steps either.
- obstacle, walk-obstacle, noise: box height (under a landing stepping in place; in the path of
  the robot walking at 0.3 m/s, at each of five places a centimetre apart) / noise scale raised
  until the first fall, per engine.
- speed: the commanded walking speed raised in 0.1 m/s steps until the first that a 30 s walk does
  not sustain (a fall, or a mean more than 10 % off the command).
- dt: the flat scenario at several engine time steps under the same 1 kHz controller (a step
  longer than 1 ms runs it at the step's rate): real-time factor against CoM divergence from the
  finest step, so that the curve measures the engines, not the controller's sampling.
- settings: per engine, its defaults and each alternative setting of ALTERNATIVES (one changed at
  a time): the flat scenario (shortened to sweep.flat_duration, 20 s: Drake runs at about 3x real
  time), the push scenario as the push sweep runs it (the paper's 4.2 N*s at 6 s, 5 s recovery
  window) and the lateral push envelope at mid swing (the push sweep's bisection, 90 and 270
  degrees): one row per engine and setting, so that the spread across engines can be set beside
  the spread across one engine's settings.
"""

from __future__ import annotations

import dataclasses
import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pandas as pd
from tqdm import tqdm

from core_controller.controller import ControllerParams
from core_controller.kernels import require_controller
from core_controller.robot import BipedDescription

from scenarios import control_rate
from scenarios.config import RunConfig
from scenarios.definitions import SCENARIOS, Push, Scenario
from scenarios.engine_settings import PREFIX, engine_settings
from scenarios.limits import Range, check_run, check_values, run_parameters
from scenarios.parameters import override, param
from scenarios.files import json_text, writing
from scenarios.results import ResultsAppender, complete_summary
from scenarios.runner import machine
from scenarios.timeseries import TIMING_COLUMNS

from .executors import Executor, Summary, rows_of_stopped_runs
from .sweep_record import SWEEPS, SweepRecord, record, table_stem, unique_id, write_sweep_table

PAPER_IMPULSE = Push().impulse  # [N*s] 2100 N for 2 ms, on the right side of the torso
MOMENTS = {0.2: "early", 0.5: "mid", 0.8: "late"}  # swing phase -> name in tags and tables
COM = ("com_x", "com_y", "com_z")


def halvings(width: float, tolerance: float) -> int:
    """Bisection steps that narrow `width` to at most `tolerance`."""
    return math.ceil(math.log2(width / tolerance)) if width > tolerance else 0


@dataclass
class Bisection:
    """The largest x an oracle accepts, for an oracle that accepts below some threshold and
    rejects above it: x = 0 is taken as accepted, the ladder is climbed until a rung is rejected
    (none rejected: the answer is at least the top rung, `censored`), then [lo, hi] is halved
    until no wider than the tolerance."""

    ladder: tuple[float, ...]
    tolerance: float
    lo: float = 0.0
    hi: float | None = None
    climbed: int = 0

    def next_probe(self) -> float | None:
        if self.hi is None:
            return self.ladder[self.climbed] if self.climbed < len(self.ladder) else None
        # on a 0.01 grid, so that a run's name states its impulse exactly
        return round((self.lo + self.hi) / 2, 2) if self.hi - self.lo > self.tolerance else None

    def record(self, x: float, accepted: bool) -> None:
        if self.hi is None:
            self.climbed += 1
        if accepted:
            self.lo = x
        else:
            self.hi = x

    @property
    def censored(self) -> bool:
        return self.hi is None

    def runs_left(self) -> int:
        """Probes still to come, the next one included (the progress bar's estimate)."""
        if self.hi is not None:
            return halvings(self.hi - self.lo, self.tolerance)
        rest = self.ladder[self.climbed :]
        if not rest:
            return 0
        gaps = [b - a for a, b in zip((self.lo, *rest), rest)]
        return len(rest) + halvings(max(gaps), self.tolerance)


class Search(ABC):
    """Runs that depend on each other's outcome."""

    @abstractmethod
    def proposals(self) -> list[RunConfig]:
        """The runs to start now; none while waiting for a result, or when done."""

    @abstractmethod
    def record(self, summary: Summary) -> None:
        """The summary of one of the proposed runs."""

    @abstractmethod
    def runs_left(self) -> int:
        """Runs not yet recorded, running ones included (an estimate where the search adapts)."""

    @abstractmethod
    def extremes(self) -> list[RunConfig]:
        """The runs that bound what it may propose, checked before the sweep starts."""

    @abstractmethod
    def rows(self, out: Path) -> list[dict[str, object]]:
        """This search's rows of the sweep table."""


@dataclass(frozen=True)
class PushSweep:
    directions: tuple[float, ...] = param(tuple(float(a) for a in range(0, 360, 45)), "deg", "horizontal push directions, (cos, sin, 0) in the world")
    phases: tuple[float, ...] = param(tuple(MOMENTS), "", "moments of the gait, as push.swing_phase (early, mid, late swing)")
    tolerance: float = param(0.5, "N*s", "the bisection stops when the bracket is this narrow")
    verify: float = param(PAPER_IMPULSE, "N*s", "the first probe (0 is assumed recovered): the paper's impulse")
    first_high: float = param(8.0, "N*s", "the next probe, doubled while recovered")
    cap: float = param(64.0, "N*s", "the largest impulse tried; recovered there is reported as censored")
    swing_allowance: float = param(1.0, "s", "run time after push.time for the gait to reach the swing phase")

    LIMITS: ClassVar[dict[str, Range]] = {
        "sweep.directions": Range(-360, 360, "deg"),
        "sweep.phases": Range(0, 1),
        "sweep.tolerance": Range(0.05, 64, "N*s"),
        **dict.fromkeys(("sweep.verify", "sweep.first_high", "sweep.cap"), Range(0, 200, "N*s", open_low=True)),
        "sweep.swing_allowance": Range(0, 10, "s", open_low=True),
    }

    def __post_init__(self) -> None:
        if not self.directions or not self.phases or not all(0.0 <= p <= 1.0 for p in self.phases):
            raise ValueError("sweep.directions and sweep.phases must not be empty; phases are in [0, 1]")
        if not 0 < self.verify < self.first_high <= self.cap:
            raise ValueError("need 0 < sweep.verify < sweep.first_high <= sweep.cap")
        if self.tolerance < 0.05 or self.swing_allowance <= 0:
            raise ValueError("sweep.tolerance must be >= 0.05 N*s (probes sit on a 0.01 N*s grid), sweep.swing_allowance > 0 s")

    def ladder(self) -> tuple[float, ...]:
        rungs, x = [self.verify], self.first_high
        while x < self.cap:
            rungs.append(x)
            x *= 2
        return (*rungs, self.cap)


def far_side_point(direction: tuple[float, float, float], robot: BipedDescription) -> tuple[float, float, float]:
    """Where the line through the torso CoM along `direction` enters the torso box (torso frame)."""
    half = (robot.torso_size[0] / 2, robot.torso_size[1] / 2)
    reach = min(h / abs(d) for h, d in zip(half, direction[:2]) if abs(d) > 1e-12)
    return (round(-reach * direction[0], 12) + 0.0, round(-reach * direction[1], 12) + 0.0, robot.torso_com_height)


def moment_name(phase: float) -> str:
    return MOMENTS.get(phase, f"phase{phase:g}")


@dataclass(frozen=True)
class Probe:
    impulse: float  # [N*s]
    recovered: bool
    valid: bool  # ran, and the push came: a crashed run, or a push never applied, proves nothing
    fell: bool


@dataclass
class PushSearch(Search):
    base: RunConfig  # its scenario's push holds time, duration and recovery window
    direction: float  # [deg]
    phase: float
    bisection: Bisection
    probes: list[Probe] = field(default_factory=list)
    waiting: float | None = None

    def config(self, impulse: float) -> RunConfig:
        angle = math.radians(self.direction)
        direction = (round(math.cos(angle), 12) + 0.0, round(math.sin(angle), 12) + 0.0, 0.0)
        push = dataclasses.replace(
            self.base.scenario.push,
            force=impulse / self.base.scenario.push.duration,
            direction=direction,
            point=far_side_point(direction, self.base.robot),
            swing_phase=self.phase,
        )
        tag = "_".join(t for t in (self.base.tag, f"push_dir{self.direction:03g}_{moment_name(self.phase)}_imp{impulse:.2f}") if t)
        return dataclasses.replace(self.base, scenario=dataclasses.replace(self.base.scenario, push=push), tag=tag)

    def proposals(self) -> list[RunConfig]:
        impulse = None if self.waiting is not None else self.bisection.next_probe()
        if impulse is None:
            return []
        self.waiting = impulse
        return [self.config(impulse)]

    def record(self, summary: Summary) -> None:
        # applied in full, and judged: a push cut short or never applied proves nothing
        valid = summary["status"] == "ok" and summary.get("push_complete") is True and summary.get("recovered") is not None
        probe = Probe(self.waiting, valid and summary["recovered"] is True, valid, bool(summary["fell"]))
        self.probes.append(probe)
        self.bisection.record(probe.impulse, probe.recovered)  # an invalid probe counts as not recovered
        self.waiting = None

    def runs_left(self) -> int:
        return self.bisection.runs_left()

    def extremes(self) -> list[RunConfig]:
        return [self.config(self.bisection.ladder[-1])]

    def rows(self, out: Path) -> list[dict[str, object]]:
        b = self.bisection
        verify = self.probes[0] if self.probes else None
        standing = [p.impulse for p in self.probes if p.valid and not p.fell]
        return [{
            "engine": self.base.engine,
            "direction_deg": self.direction,
            "moment": moment_name(self.phase),
            "swing_phase": self.phase,
            "largest_recovered_impulse": b.lo,
            "smallest_failed_impulse": b.hi,
            "censored": b.censored,
            # not recovered is not fallen: still stepping at the end of the window, off the band
            "largest_probe_not_fallen": max(standing, default=None),
            "tolerance": b.tolerance,
            "verify_impulse": verify.impulse if verify else None,
            "verify_recovered": verify.recovered if verify else None,
            "paper_impulse": PAPER_IMPULSE,
            "runs": len(self.probes),
            "invalid_runs": sum(not p.valid for p in self.probes),
        }]


def survived(summary: Summary) -> bool:
    return summary["status"] == "ok" and summary["fell"] is False


def happened(summary: Summary) -> bool:
    """Whether the run's disturbance happened in full (a box placed and reached, a push applied):
    where it did not, the run says nothing of the level, survived or fallen."""
    return summary["status"] != "ok" or summary.get("disturbance_missed") is None


@dataclass
class Ladder(Search):
    """Ascending levels of one engine, one run at a time, up to the first that does not survive (a
    level whose disturbance did not happen stops it too, neither survived nor fallen: `survived` None)."""

    level_name: str
    levels: list[tuple[float, RunConfig]]
    extras: tuple[str, ...]  # summary figures copied into the rows
    took_place: Callable[[float, Summary], bool] = lambda level, summary: True  # else the level is not survived
    labels: dict[str, object] = field(default_factory=dict)  # columns the same in every row (what else the search holds fixed)
    results: list[dict[str, object]] = field(default_factory=list)
    waiting: bool = False

    @property
    def stopped(self) -> bool:
        return bool(self.results) and not self.results[-1]["survived"]

    def proposals(self) -> list[RunConfig]:
        if self.waiting or self.stopped or len(self.results) == len(self.levels):
            return []
        self.waiting = True
        return [self.levels[len(self.results)][1]]

    def record(self, summary: Summary) -> None:
        level, config = self.levels[len(self.results)]
        self.results.append({
            "engine": config.engine,
            **self.labels,
            self.level_name: level,
            "survived": (survived(summary) and self.took_place(level, summary)) if happened(summary) else None,
            "status": summary["status"],
            "fell": summary["fell"],
            "disturbance_missed": summary.get("disturbance_missed"),
            "fall_time": summary.get("fall_time"),
            "steps": summary.get("steps"),
            **{key: summary.get(key) for key in self.extras},
            "run": summary["run"],
        })
        self.waiting = False

    def runs_left(self) -> int:
        return 0 if self.stopped else len(self.levels) - len(self.results)

    def extremes(self) -> list[RunConfig]:
        return [config for _, config in self.levels]

    def rows(self, out: Path) -> list[dict[str, object]]:
        return list(self.results)


@dataclass
class DtGrid(Search):
    """One engine at every time step at once; each compared with the finest that ran."""

    configs: list[RunConfig]
    summaries: dict[str, Summary] = field(default_factory=dict)
    started: bool = False

    def proposals(self) -> list[RunConfig]:
        if self.started:
            return []
        self.started = True
        return list(self.configs)

    def record(self, summary: Summary) -> None:
        self.summaries[str(summary["run"])] = summary

    def runs_left(self) -> int:
        return len(self.configs) - len(self.summaries)

    def extremes(self) -> list[RunConfig]:
        return list(self.configs)

    def rows(self, out: Path) -> list[dict[str, object]]:
        ran = [c for c in sorted(self.configs, key=lambda c: c.dt) if self.summaries[c.name]["status"] == "ok"]
        reference = pd.read_parquet(out / "runs" / ran[0].name / "timeseries.parquet", columns=["t", *COM]) if ran else None
        rows = []
        for config in self.configs:
            s = self.summaries[config.name]
            rms = peak = None
            if s["status"] == "ok" and reference is not None:
                rms, peak = com_divergence(pd.read_parquet(out / "runs" / config.name / "timeseries.parquet", columns=["t", *COM]), reference)
            rows.append({
                "engine": config.engine,
                "dt": config.dt,
                "dt_ms": config.dt * 1e3,
                "status": s["status"],
                "fell": s["fell"],
                "fall_time": s.get("fall_time"),
                "real_time_factor": s.get("real_time_factor"),
                **{f"{column}_median": s.get(f"{column}_median") for column in TIMING_COLUMNS},
                "control_rate": 1.0 / config.control_period,
                "controller_at_step_rate": control_rate.at_step_rate(config.controller.rate, config.dt),
                "com_rms_divergence": rms,
                "com_max_divergence": peak,
                "reference_dt": ran[0].dt if ran else None,
                "steps": s.get("steps"),
                "swing_time_mean": s.get("swing_time_mean"),
                "com_z_band": s.get("com_z_band"),
                "run": config.name,
            })
        return rows


def com_divergence(run: pd.DataFrame, reference: pd.DataFrame) -> tuple[float, float]:
    """RMS and peak distance [m] between two CoM trajectories over the time both cover, the
    reference interpolated at the run's ticks."""
    t = run["t"].to_numpy()
    keep = t <= reference["t"].iloc[-1]
    gap = np.stack([run[c].to_numpy()[keep] - np.interp(t[keep], reference["t"], reference[c]) for c in COM], axis=1)
    distance = np.linalg.norm(gap, axis=1)
    return float(np.sqrt(np.mean(distance**2))), float(distance.max())


@dataclass(frozen=True)
class ObstacleSweep:
    heights: tuple[float, ...] = param(tuple(h / 100 for h in range(9)), "m", "box heights, ascending; 0 = no box")
    offsets: tuple[float, ...] = param(
        (0.0,), "m", "box positions along x from the scenario's, one ladder of heights each (walk-obstacle; a box under the next landing has none)"
    )

    LIMITS: ClassVar[dict[str, Range]] = {
        "sweep.heights": Range(0, 0.25, "m"),  # 0: no box
        "sweep.offsets": Range(-1, 1, "m"),
    }


# Walking at 0.3 m/s the feet land about 4.5 cm apart along x, and with the paper's law a landing
# within a few millimetres of a box edge fell on every engine, so that one box position decided
# survival by where the steps happened to fall (docs/design.md §4): the walk-obstacle sweep tries the
# box at five places a centimetre apart, over about a step.
WALK_OBSTACLE_OFFSETS = (0.0, 0.01, 0.02, 0.03, 0.04)


@dataclass(frozen=True)
class SpeedSweep:
    speeds: tuple[float, ...] = param(tuple(v / 10 for v in range(21)), "m/s", "commanded forward speeds, ascending")
    speed_tolerance: float = param(0.1, "", "a speed is sustained when the run does not fall and its mean is within this fraction of the command")

    LIMITS: ClassVar[dict[str, Range]] = {
        "sweep.speeds": Range(0, 2, "m/s"),
        "sweep.speed_tolerance": Range(0, 1, open_low=True),
    }


@dataclass(frozen=True)
class NoiseSweep:
    scales: tuple[float, ...] = param((0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0), "", "multiples of the scenario's noise fractions (paper: 7 %, 10 %); 0 = no noise")

    LIMITS: ClassVar[dict[str, Range]] = {"sweep.scales": Range(0, 10)}


@dataclass(frozen=True)
class DtSweep:
    steps: tuple[float, ...] = param(
        (0.00025, 0.0005, 0.001, 0.002, 0.004), "s",
        "engine time steps under the controller at controller.rate (those longer than its period run it at the step's rate); the finest is the reference",
    )

    LIMITS: ClassVar[dict[str, Range]] = {"sweep.steps": Range(1e-5, 0.01, "s")}


# Per engine, the settings the settings sweep changes, one at a time from the defaults
# (scenarios.engine_settings), chosen to span what a user of that engine might pick.
ALTERNATIVES: dict[str, tuple[tuple[str, str], ...]] = {
    "mujoco": (("integrator", "euler"), ("integrator", "implicit"), ("integrator", "rk4"), ("cone", "pyramidal"), ("impratio", "1"), ("contact_timeconst", "0.002"), ("contact_timeconst", "0.02")),
    "pybullet": (("solver_iterations", "10"), ("solver_iterations", "200"), ("contact_erp", "0.02"), ("contact_erp", "0.8")),
    "dart": (("lcp_solver", "pgs"), ("collision_detector", "fcl"), ("collision_detector", "dart")),
    "drake": (("discrete_solver", "sap"), ("discrete_solver", "tamsi"), ("contact_model", "hydroelastic")),
}
DEFAULT_SETTING = "default"
LANDING_PEAKS = ("grf_left_z_peak", "grf_right_z_peak")


@dataclass(frozen=True)
class SettingsSweep(PushSweep):
    directions: tuple[float, ...] = param((90.0, 270.0), "deg", "push directions of the envelope: the robot's left and right")
    phases: tuple[float, ...] = param((0.5,), "", "moments of the gait of the envelope, as push.swing_phase: mid swing")
    flat_duration: float = param(20.0, "s", "the flat run's simulated time (the paper's 300 s would take Drake 100 s per setting)")

    LIMITS: ClassVar[dict[str, Range]] = {**PushSweep.LIMITS, "sweep.flat_duration": Range(0, 3600, "s", open_low=True)}


@dataclass
class SettingSearch(Search):
    """One engine at one setting: a flat run and a push run at once, and the push envelope's bisections."""

    setting: str  # "default" or KEY=VALUE
    flat: RunConfig
    push: RunConfig
    envelope: list[PushSearch]
    summaries: dict[str, Summary] = field(default_factory=dict)
    started: bool = False
    owners: dict[str, PushSearch] = field(default_factory=dict)

    def proposals(self) -> list[RunConfig]:
        configs = [] if self.started else [self.flat, self.push]
        self.started = True
        for search in self.envelope:
            for config in search.proposals():
                self.owners[config.name] = search
                configs.append(config)
        return configs

    def record(self, summary: Summary) -> None:
        search = self.owners.pop(str(summary["run"]), None)
        if search is None:
            self.summaries[str(summary["run"])] = summary
        else:
            search.record(summary)

    def runs_left(self) -> int:
        return 2 - len(self.summaries) + sum(s.runs_left() for s in self.envelope)

    def extremes(self) -> list[RunConfig]:
        return [self.flat, self.push, *(c for s in self.envelope for c in s.extremes())]

    def rows(self, out: Path) -> list[dict[str, object]]:
        flat, push = self.summaries[self.flat.name], self.summaries[self.push.name]
        ok = flat["status"] == "ok"
        envelope = {f"recovered_impulse_dir{s.direction:g}": s.rows(out)[0]["largest_recovered_impulse"] for s in self.envelope}
        return [{
            "engine": self.flat.engine,
            "setting": self.setting,
            "flat_status": flat["status"],
            "flat_fell": flat.get("fell"),
            "swing_time_mean": flat.get("swing_time_mean"),
            "com_z_band": flat.get("com_z_band"),
            "landing_force_peak": max(flat[k] for k in LANDING_PEAKS) if ok else None,
            "real_time_factor": flat.get("real_time_factor"),
            "push_status": push["status"],
            "push_fell": push.get("fell"),
            "push_recovered": push.get("recovered"),
            **envelope,
            "recovered_impulse": min(envelope.values()),
            "envelope_censored": any(s.bisection.censored for s in self.envelope),
            "flat_duration": self.flat.scenario.duration,
            "runs": 2 + sum(len(s.probes) for s in self.envelope),
            "flat_run": self.flat.name,
        }]


def settings_searches(base: RunConfig, params: SettingsSweep) -> list[Search]:
    """Per setting of the engine (its defaults first): flat, push and the envelope (push_searches)."""
    flat_scenario = dataclasses.replace(SCENARIOS["flat"], duration=params.flat_duration)
    push_scenario = dataclasses.replace(base.scenario, duration=base.scenario.push.time + base.scenario.push.recovery_window)
    searches: list[Search] = []
    for key, value in ((None, None), *ALTERNATIVES[base.engine]):
        setting = DEFAULT_SETTING if key is None else f"{key}={value}"
        at = dataclasses.replace(base, settings=engine_settings(base.engine, {} if key is None else {key: value}), tag=setting)
        envelope = [s for s in push_searches(at, params) if isinstance(s, PushSearch)]
        searches.append(SettingSearch(
            setting,
            dataclasses.replace(at, scenario=flat_scenario, tag=f"{setting}_flat"),
            dataclasses.replace(at, tag=f"{setting}_push", scenario=push_scenario),
            envelope,
        ))
    return searches


def push_searches(base: RunConfig, params: PushSweep) -> list[Search]:
    push = base.scenario.push
    scenario = dataclasses.replace(base.scenario, duration=push.time + params.swing_allowance + push.recovery_window)
    base = dataclasses.replace(base, scenario=scenario)
    return [
        PushSearch(base, direction, phase, Bisection(params.ladder(), params.tolerance))
        for direction in params.directions
        for phase in params.phases
    ]


def obstacle_searches(base: RunConfig, params: ObstacleSweep) -> list[Search]:
    obstacle = base.scenario.obstacle
    if obstacle.at_next_landing and any(params.offsets):
        raise ValueError("sweep.offsets move a box that stands at a fixed place (walk-obstacle); this sweep's box is placed under the next landing")

    def at(height: float, offset: float) -> RunConfig:
        moved = dataclasses.replace(obstacle, height=height, x=round(obstacle.x + offset, 12)) if height > 0 else None
        place = f"_x{100 * offset:+g}cm" if offset and height > 0 else ""
        return dataclasses.replace(base, scenario=dataclasses.replace(base.scenario, obstacle=moved), tag=f"obstacle_h{100 * height:g}cm{place}")

    searches: list[Search] = []
    for i, offset in enumerate(params.offsets):
        heights = sorted(h for h in params.heights if h > 0 or i == 0)  # no box is one run, whatever the box's place
        levels = [(h, at(h, offset)) for h in heights]
        searches.append(Ladder("obstacle_height", levels, ("obstacle_touchdowns", "obstacle_placed_at"), labels={"obstacle_offset": offset}))
    return searches


def speed_searches(base: RunConfig, params: SpeedSweep) -> list[Search]:
    def at(speed: float) -> RunConfig:
        return dataclasses.replace(base, scenario=dataclasses.replace(base.scenario, walk_velocity=(speed, 0.0)), tag=f"speed_{speed:g}mps")

    def tracked(speed: float, summary: Summary) -> bool:  # walking, but not at the command, is not sustaining it
        error = summary.get("walk_speed_error")
        return speed <= 0 or (error is not None and abs(error) <= params.speed_tolerance)

    levels = [(v, at(v)) for v in sorted(params.speeds)]
    return [Ladder("walk_speed", levels, ("walk_speed_mean", "walk_speed_std", "walk_speed_error", "yaw_drift"), tracked)]


def noise_searches(base: RunConfig, params: NoiseSweep) -> list[Search]:
    noise = base.scenario.noise

    def at(scale: float) -> RunConfig:
        scaled = None
        if scale > 0:
            scaled = dataclasses.replace(
                noise, position_fraction=round(scale * noise.position_fraction, 12), velocity_fraction=round(scale * noise.velocity_fraction, 12)
            )
        return dataclasses.replace(base, scenario=dataclasses.replace(base.scenario, noise=scaled), tag=f"noise_x{scale:g}")

    return [Ladder("noise_scale", [(k, at(k)) for k in sorted(params.scales)], ("noise_position_amplitude", "noise_velocity_amplitude"))]


def dt_searches(base: RunConfig, params: DtSweep) -> list[Search]:
    return [DtGrid([dataclasses.replace(base, dt=dt, tag=f"dt_{1000 * dt:g}ms") for dt in sorted(params.steps)])]


@dataclass(frozen=True)
class SweepKind:
    prefix: str  # of the sweep id
    scenario: Scenario  # before --set
    params: Any  # the sweep's own parameters, --set sweep.KEY=VALUE
    swept: tuple[str, ...]  # scenario keys the sweep sets itself, not to be --set
    searches: Callable[[RunConfig, Any], list[Search]]  # of one engine


# The push as the push and settings sweeps make it: at 6 s, a 5 s recovery window; they set these keys.
PUSH_PROBE = dataclasses.replace(SCENARIOS["push"], push=Push(time=6.0, recovery_window=5.0))
PUSH_SWEPT = ("duration", "push", "push.force", "push.direction", "push.point", "push.swing_phase")

KINDS: dict[str, SweepKind] = {
    "push": SweepKind(
        "push-envelope",
        PUSH_PROBE,
        PushSweep(),
        PUSH_SWEPT,
        push_searches,
    ),
    "obstacle": SweepKind("obstacle-height", dataclasses.replace(SCENARIOS["obstacle"], duration=10.0), ObstacleSweep(), ("obstacle", "obstacle.height"), obstacle_searches),
    "walk-obstacle": SweepKind(
        "walk-obstacle-height", SCENARIOS["walk_obstacle"], ObstacleSweep(offsets=WALK_OBSTACLE_OFFSETS), ("obstacle", "obstacle.height"), obstacle_searches
    ),
    "speed": SweepKind("walk-speed", dataclasses.replace(SCENARIOS["walk"], duration=30.0), SpeedSweep(), ("walk_velocity",), speed_searches),
    "noise": SweepKind("noise-level", dataclasses.replace(SCENARIOS["noise"], duration=10.0), NoiseSweep(), ("noise",), noise_searches),
    "dt": SweepKind("dt-accuracy", dataclasses.replace(SCENARIOS["flat"], duration=10.0), DtSweep(), (), dt_searches),
    "settings": SweepKind(
        "engine-settings",
        PUSH_PROBE,
        SettingsSweep(),
        PUSH_SWEPT,
        settings_searches,
    ),
}


def starts(kind: str, engines: list[str], groups: dict[str, dict[str, str]], seed: int = 0, dt: float | None = None) -> tuple[Any, list[RunConfig]]:
    """The sweep's own parameters and, per engine, the run its searches start from (no sweep id
    yet), every value checked. `groups` are --set assignments as commands.arguments.parse_assignments
    groups them; scenario keys `sweep.KEY` set the sweep's own parameters."""
    if kind not in KINDS:
        raise ValueError(f"unknown sweep {kind!r}; choose from {', '.join(KINDS)}")
    sweep = KINDS[kind]
    if kind == "dt" and dt is not None:
        raise ValueError("the dt sweep sets the time step itself: --set sweep.steps=...")
    scenario_keys = {k: v for k, v in groups["scenario"].items() if not k.startswith("sweep.")}
    clashes = [k for k in scenario_keys if k in sweep.swept]
    if clashes:
        raise ValueError(f"the {kind} sweep sets {', '.join(clashes)} itself (it sets: {', '.join(sweep.swept)})")
    params = override(sweep.params, {k.removeprefix("sweep."): v for k, v in groups["scenario"].items() if k.startswith("sweep.")})
    scenario = override(sweep.scenario, scenario_keys)
    controller = override(ControllerParams(), groups["controller"])
    require_controller(controller)
    robot = override(BipedDescription(), groups["robot"])
    setting_keys = groups.get("engine", {})
    if kind == "settings" and setting_keys:
        raise ValueError(f"the settings sweep sets the engines' settings itself ({', '.join(PREFIX + k for k in setting_keys)})")
    check_sweep_values(params)
    bases = []
    for engine in engines:
        # sweeps make hundreds of runs: their recordings (5-50 MB each) are left out
        base = RunConfig(
            engine, scenario, seed=seed, dt=dt or 0.001, controller=controller, robot=robot,
            settings=engine_settings(engine, setting_keys, every_engine=len(engines) > 1), recording=False,
        )
        check_values(run_parameters(base))  # before the searches compute from them
        bases.append(base)
    return params, bases


def check_sweep_values(params: Any) -> None:
    """Every value of the sweep's own inside its range (its class's LIMITS), and no level, place or
    direction given twice (two of them would be one run twice: 90 and 450 degrees are one direction)."""
    values = {f"sweep.{key}": value for key, value in dataclasses.asdict(params).items()}
    check_values(values, params.LIMITS)
    for key, value in values.items():
        same = [round(v % 360.0, 9) for v in value] if key == "sweep.directions" else value
        if isinstance(value, tuple) and len(set(same)) != len(same):
            raise ValueError(f"{key} must differ from each other, got {','.join(f'{v:g}' for v in value)}")


def identity(kind: str, params: Any, bases: list[RunConfig], sweep_id: str) -> SweepRecord:
    """What the sweep is, for its record: its parameters but the engine's, and each engine's settings."""
    common = {k: v for k, v in bases[0].params().items() if k not in ("engine", "engine_settings", "sweep_id", "tag")} if bases else {}
    return record(sweep_id, kind, {"sweep": dataclasses.asdict(params), "run": common}, {b.engine: dataclasses.asdict(b.settings) for b in bases})


def plan(
    kind: str,
    engines: list[str],
    groups: dict[str, dict[str, str]],
    seed: int = 0,
    dt: float | None = None,
    sweep_id: str | None = None,
) -> tuple[str, list[Search]]:
    """The sweep id (<kind prefix>-ID, a new unique one without `sweep_id`) and the searches of a
    sweep, every run they may propose checked (`starts`)."""
    params, bases = starts(kind, engines, groups, seed, dt)
    prefix = KINDS[kind].prefix
    sweep_id = f"{prefix}-{sweep_id}" if sweep_id else unique_id(prefix)
    searches = [search for base in bases for search in KINDS[kind].searches(dataclasses.replace(base, sweep_id=sweep_id), params)]
    for search in searches:
        for config in search.extremes():
            check_run(config)
    return sweep_id, searches


@dataclass
class SweepOutcome:
    sweep_id: str
    table: pd.DataFrame
    summaries: list[Summary]  # of the runs made, not of those kept from before (`kept`)
    wall_time: float  # [s]
    kept: int = 0
    branched_runs: int = 0  # of the runs made, those that continued a past shared with others
    saved_sim_time: float = 0.0  # [s] of pasts simulated once for them instead of once each

    @property
    def runs_per_minute(self) -> float:
        return 60.0 * len(self.summaries) / self.wall_time if self.wall_time > 0 else float("nan")

    @property
    def sim_time(self) -> float:
        """[s] simulated by the runs made, each counted whole, from t = 0."""
        return float(sum(float(s.get("sim_time") or 0.0) for s in self.summaries))

    def throughput(self, branching: bool, executor: str) -> dict[str, object]:
        """The figures of how fast the sweep went, and where: recorded beside its table."""
        return {
            "runs": len(self.summaries), "wall_time": self.wall_time, "runs_per_minute": self.runs_per_minute,
            "sim_time": self.sim_time, "sim_seconds_per_wall_second": self.sim_time / self.wall_time if self.wall_time > 0 else None,
            "branching": branching, "branched_runs": self.branched_runs, "saved_sim_time": self.saved_sim_time,
            "saved_share": self.saved_sim_time / self.sim_time if self.sim_time > 0 else 0.0,
            "engines": sorted({str(s.get("engine")) for s in self.summaries}), "executor": executor, **machine(),
        }


def sweep_table_stem(out: Path, sweep_id: str) -> Path:
    return table_stem(out, sweep_id)


def run_sweep(
    sweep_id: str, searches: list[Search], executor: Executor, out: Path, progress: bool = True, resume: bool = False
) -> SweepOutcome:
    """Drive the searches on the executor: each run's row joins DIR/results as it ends (within
    seconds: scenarios.results.ResultsAppender), the sweep table is written once all searches are
    done. With `resume`, a run whose folder is complete with the same parameters is not made
    again: its summary is what the search is told, so the sweep proposes what it proposed before
    and ends with the same table."""
    owners: dict[str, Search] = {}
    summaries: list[Summary] = []
    kept = 0

    def launch(search: Search) -> None:
        nonlocal kept
        pending = search.proposals()
        while pending:
            config = pending.pop(0)
            stored = complete_summary(out, config) if resume else None
            if stored is None:
                owners[config.name] = search
                executor.submit(config)
            else:
                search.record(stored)
                kept += 1
                pending += search.proposals()

    started = time.perf_counter()
    with ResultsAppender(out) as results, tqdm(total=sum(s.runs_left() for s in searches), desc=sweep_id, unit="run", disable=not progress) as bar:
        with rows_of_stopped_runs(executor, results, out):
            for search in searches:
                launch(search)
            for config, summary in executor.completed():
                search = owners.pop(config.name)
                search.record(summary)
                launch(search)  # before the row: the worker that is free takes the next probe at once
                results.add(summary)
                summaries.append(summary)
                bar.total = bar.n + 1 + sum(s.runs_left() for s in searches)
                bar.set_postfix_str(f"{60 * len(summaries) / (time.perf_counter() - started):.1f} runs/min", refresh=False)
                bar.update()
    wall_time = time.perf_counter() - started
    table = pd.DataFrame([row for s in searches for row in s.rows(out)])
    table.insert(0, "sweep_id", sweep_id)
    whole = write_sweep_table(out, sweep_id, table)
    return SweepOutcome(sweep_id, whole, summaries, wall_time, kept, executor.branched_runs, executor.saved_sim_time)


THROUGHPUT = ".throughput.jsonl"  # DIR/sweeps/<id>.throughput.jsonl: a line per time the sweep ran


def record_throughput(out: Path, sweep_id: str, figures: dict[str, object]) -> Path:
    """DIR/sweeps/<id>.throughput.jsonl gains a line: this time the sweep ran (an engine added, say)."""
    path = table_stem(out, sweep_id).with_name(f"{sweep_id}{THROUGHPUT}")
    with writing(path), open(path, "a") as lines:  # one short line, appended whole
        lines.write(json_text(figures, indent=None) + "\n")
    return path


__all__ = [
    "Bisection", "KINDS", "PAPER_IMPULSE", "SWEEPS", "SweepOutcome", "THROUGHPUT", "far_side_point", "identity", "plan", "record_throughput", "run_sweep",
    "starts", "sweep_table_stem",
]
