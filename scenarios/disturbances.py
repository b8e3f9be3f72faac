"""What a scenario does to a run, tick by tick. The runner applies these; the controller sees
none of them except through the state (and, for noise, through what it is told the state is)."""

from __future__ import annotations

import numpy as np

from backends.base import Backend
from core_controller.controller import ControlOutput
from core_controller.gait import GaitState

from .definitions import Obstacle, Push, SensorNoise


class PushSchedule:
    """A constant force for a whole number of engine steps (engines clear forces each step), from
    push.time or, with push.swing_phase, from that point of the first swing after push.time. It
    counts engine steps; the runner consults it at control ticks and applies it at every step."""

    def __init__(self, push: Push, dt: float):
        self.push, self.dt = push, dt
        self.first: int | None = None if push.swing_phase is not None else int(round(push.time / dt))
        self.steps = max(1, int(round(push.duration / dt)))
        self.force = np.array(push.force_vector())
        self.point = np.array(push.point)
        self.impulse_applied = float(np.linalg.norm(self.force)) * self.steps * dt
        self.momentum: dict[str, np.ndarray] = {}  # the robot's linear momentum "before" and "after" the push

    @property
    def start_time(self) -> float | None:
        return None if self.first is None else self.first * self.dt

    def arm(self, step: int, t: float, gait: GaitState, nominal_swing: float) -> None:
        """Fix the start step once the gait reaches push.swing_phase of a swing begun after push.time."""
        if self.first is not None or gait.liftoff_time < self.push.time:
            return
        expected = gait.swing_durations[-1] if gait.swing_durations else nominal_swing
        if t - gait.liftoff_time >= self.push.swing_phase * expected:
            self.first = step

    def observe(self, step: int, substeps: int, mass: float, com_velocity: np.ndarray) -> None:
        """Keep the momentum at the control tick in which the push begins and at the first one after it."""
        if self.first is None:
            return
        end = self.first + self.steps
        moment = "before" if step <= self.first < step + substeps else "after" if end <= step < end + substeps else None
        if moment:
            self.momentum[moment] = mass * np.asarray(com_velocity, dtype=float).copy()

    def tick_force(self, step: int, substeps: int) -> np.ndarray | None:
        """The force averaged over a control tick's engine steps [step, step + substeps), for the
        record; None when it pushes in none of them."""
        if self.first is None:
            return None
        pushed = min(step + substeps, self.first + self.steps) - max(step, self.first)
        return self.force * (pushed / substeps) if pushed > 0 else None

    def apply(self, step: int, backend: Backend) -> None:
        """Give the backend this engine step's force, if any."""
        if self.first is not None and self.first <= step < self.first + self.steps:
            backend.apply_force(self.push.body, self.force, self.point)


class ObstaclePlacer:
    """Puts the box (the world's box 0) under the swing foot's planned landing at the first lift-off
    after obstacle.time, or leaves it where the scenario put it."""

    def __init__(self, obstacle: Obstacle):
        self.obstacle = obstacle
        self.center: tuple[float, float, float] | None = None if obstacle.at_next_landing else obstacle.box(obstacle.x, obstacle.y).center
        self.placed_at: float | None = None if obstacle.at_next_landing else 0.0

    def update(self, t: float, out: ControlOutput, backend: Backend) -> None:
        if self.placed_at is not None or t < self.obstacle.time or not out.switched:
            return
        box = self.obstacle.box(float(out.target_xy[0]), float(out.target_xy[1]))
        backend.move_box(0, np.array(box.center))
        self.center, self.placed_at = box.center, t


class JointNoise:
    """Uniform white noise on the joint positions and velocities handed to the controller."""

    def __init__(self, noise: SensorNoise, max_position: float, max_velocity: float, seed: int):
        self.position_amplitude = noise.position_fraction * max_position
        self.velocity_amplitude = noise.velocity_fraction * max_velocity
        self.rng = np.random.default_rng(seed)

    def corrupt(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(q) - 7
        q_seen, v_seen = q.copy(), v.copy()
        q_seen[7:] += self.rng.uniform(-self.position_amplitude, self.position_amplitude, n)
        v_seen[6:] += self.rng.uniform(-self.velocity_amplitude, self.velocity_amplitude, n)
        return q_seen, v_seen
