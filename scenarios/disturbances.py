"""What a scenario does to a run, tick by tick (docs/design.md §6). Every disturbance is a
`Disturbance`: the runner's loop calls the same three hooks on each and knows none of them by
name; the controller sees none of them except through the state (and, for noise, through what it
is told the state is)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from backends.base import Backend
from core_controller.controller import ControlOutput
from core_controller.gait import GaitState

from .contact_quality import BoxMove
from .definitions import Obstacle, Push, SensorNoise
from .metrics import obstacle_figures, push_figures
from .timeseries import TimeSeries


@dataclass(frozen=True)
class Tick:
    """One control tick as a disturbance sees it, after the controller has run."""

    step: int  # the first engine step of the tick
    t: float  # [s]
    substeps: int  # engine steps in the tick
    out: ControlOutput
    gait: GaitState
    com_velocity: np.ndarray  # [m/s] of the true state


class Disturbance:
    """The hooks of the loop, each a no-op unless a disturbance needs it."""

    def before_control(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The state the controller is told (a copy when changed: the true one is recorded)."""
        return q, v

    def after_control(self, tick: Tick, backend: Backend, series: TimeSeries) -> None:
        """After the tick is recorded, before its engine steps: watch the gait, change the world."""

    def before_step(self, step: int, backend: Backend) -> None:
        """Before each engine step: forces (engines clear them every step)."""

    def figures(self, ts: pd.DataFrame, fall_time: float | None, swing_durations: list[float]) -> dict[str, object]:
        """The disturbance's own figures for the run's summary."""
        return {}

    def box_moves(self) -> list[BoxMove]:
        """Where it moved the world's boxes, for the contact figures' geometry."""
        return []

    def missed(self) -> str | None:
        """What of the disturbance did not happen, in a sentence (None: all of it did)."""
        return None


class PushSchedule(Disturbance):
    """A constant force for a whole number of engine steps (engines clear forces each step), from
    push.time or, with push.swing_phase, from that point of the first swing after push.time. It
    counts engine steps; the loop consults it at control ticks and applies it at every step."""

    def __init__(self, push: Push, dt: float, mass: float, nominal_swing: float):
        self.push, self.dt, self.mass, self.nominal_swing = push, dt, mass, nominal_swing
        self.first: int | None = None if push.swing_phase is not None else int(round(push.time / dt))
        self.steps = max(1, int(round(push.duration / dt)))
        self.force = np.array(push.force_vector())
        self.point = np.array(push.point)
        self.applied_steps = 0  # engine steps the engine was given the force at: a run may end or fall before the last
        self.momentum: dict[str, np.ndarray] = {}  # the robot's linear momentum "before" and "after" the push

    @property
    def start_time(self) -> float | None:
        return None if self.first is None else self.first * self.dt

    @property
    def impulse_applied(self) -> float:
        """[N*s] what the engine received."""
        return float(np.linalg.norm(self.force)) * self.applied_steps * self.dt

    @property
    def complete(self) -> bool:
        return self.applied_steps == self.steps

    def after_control(self, tick: Tick, backend: Backend, series: TimeSeries) -> None:
        self.arm(tick.step, tick.t, tick.gait)
        self.observe(tick.step, tick.substeps, tick.com_velocity)
        if not tick.out.fell and (force := self.tick_force(tick.step, tick.substeps)) is not None:  # a fallen tick steps no engine
            series.push(force)

    def arm(self, step: int, t: float, gait: GaitState) -> None:
        """Fix the start step once the gait reaches push.swing_phase of a swing begun after push.time."""
        phase = self.push.swing_phase  # None only when `first` is set from the start (__init__)
        if self.first is not None or phase is None or gait.liftoff_time < self.push.time:
            return
        expected = gait.swing_durations[-1] if gait.swing_durations else self.nominal_swing
        if t - gait.liftoff_time >= phase * expected:
            self.first = step

    def observe(self, step: int, substeps: int, com_velocity: np.ndarray) -> None:
        """Keep the momentum at the control tick in which the push begins and at the first one after it."""
        if self.first is None:
            return
        end = self.first + self.steps
        moment = "before" if step <= self.first < step + substeps else "after" if end <= step < end + substeps else None
        if moment:
            self.momentum[moment] = self.mass * np.asarray(com_velocity, dtype=float).copy()

    def tick_force(self, step: int, substeps: int) -> np.ndarray | None:
        """The force averaged over a control tick's engine steps [step, step + substeps), for the
        record; None when it pushes in none of them."""
        if self.first is None:
            return None
        pushed = min(step + substeps, self.first + self.steps) - max(step, self.first)
        return self.force * (pushed / substeps) if pushed > 0 else None

    def before_step(self, step: int, backend: Backend) -> None:
        if self.first is not None and self.first <= step < self.first + self.steps:
            backend.apply_force(self.push.body, self.force, self.point)
            self.applied_steps += 1

    def figures(self, ts: pd.DataFrame, fall_time: float | None, swing_durations: list[float]) -> dict[str, object]:
        return push_figures(ts, self, fall_time)

    def missed(self) -> str | None:
        if self.first is None:
            return "push never applied (the run ended before its swing phase came)"
        if not self.complete:
            planned = float(np.linalg.norm(self.force)) * self.steps * self.dt
            return f"push cut short by the run's end or a fall: {self.impulse_applied:.3g} of {planned:.3g} N*s applied"
        return None


class ObstaclePlacer(Disturbance):
    """Puts the box (the world's box 0) under the swing foot's planned landing at the first tick after
    obstacle.time at which that foot is clear above the box's top, or leaves it where the scenario
    put it. Placed at lift-off instead, stepping in place, the box would appear around the foot that
    is leaving the ground and trap it inside (docs/design.md §6)."""

    def __init__(self, obstacle: Obstacle, foot_radius: float):
        self.obstacle, self.foot_radius = obstacle, foot_radius
        self.center: tuple[float, float, float] | None = None if obstacle.at_next_landing else obstacle.box(obstacle.x, obstacle.y).center
        self.placed_at: float | None = None if obstacle.at_next_landing else 0.0
        self.reached_at: float | None = None  # when a foot first came over the box's footprint

    def after_control(self, tick: Tick, backend: Backend, series: TimeSeries) -> None:
        if self.placed_at is not None:
            if self.reached_at is None and any(self.over_box(foot) for foot in tick.out.feet_pos.values()):
                self.reached_at = tick.t
            return
        if tick.t < self.obstacle.time:
            return
        if tick.out.swing_pos[2] - self.foot_radius <= self.obstacle.height:  # the foot's lowest point
            return
        box = self.obstacle.box(float(tick.out.target_xy[0]), float(tick.out.target_xy[1]))
        backend.move_box(0, np.array(box.center))
        self.center, self.placed_at = box.center, tick.t

    def over_box(self, foot: np.ndarray) -> bool:
        """The foot's sphere over the box's footprint (on it, above it or against a side)."""
        assert self.center is not None, "asked only once the box is placed"
        cx, cy, _ = self.center
        return (
            abs(foot[0] - cx) <= self.obstacle.length / 2 + self.foot_radius
            and abs(foot[1] - cy) <= self.obstacle.width / 2 + self.foot_radius
        )

    def figures(self, ts: pd.DataFrame, fall_time: float | None, swing_durations: list[float]) -> dict[str, object]:
        return obstacle_figures(ts, self, swing_durations, self.foot_radius)

    def box_moves(self) -> list[BoxMove]:
        if self.obstacle.at_next_landing and self.placed_at is not None and self.center is not None:
            return [BoxMove(self.placed_at, 0, self.center)]
        return []

    def missed(self) -> str | None:
        if self.placed_at is None:
            return "obstacle never placed (the swing foot never rose clear above the box before the run ended)"
        if self.reached_at is None:
            return "box never reached (no foot came over it)"
        return None


class JointNoise(Disturbance):
    """Uniform white noise on the joint positions and velocities handed to the controller."""

    def __init__(self, noise: SensorNoise, max_position: float, max_velocity: float, seed: int):
        self.position_amplitude = noise.position_fraction * max_position
        self.velocity_amplitude = noise.velocity_fraction * max_velocity
        self.rng = np.random.default_rng(seed)

    def before_control(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(q) - 7
        q_seen, v_seen = q.copy(), v.copy()
        q_seen[7:] += self.rng.uniform(-self.position_amplitude, self.position_amplitude, n)
        v_seen[6:] += self.rng.uniform(-self.velocity_amplitude, self.velocity_amplitude, n)
        return q_seen, v_seen

    def figures(self, ts: pd.DataFrame, fall_time: float | None, swing_durations: list[float]) -> dict[str, object]:
        return {"noise_position_amplitude": self.position_amplitude, "noise_velocity_amplitude": self.velocity_amplitude}
