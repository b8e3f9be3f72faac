"""Scenarios as data: what the world holds and what happens to the robot, the same on every engine."""

from __future__ import annotations

from dataclasses import dataclass

from backends.base import Box, World


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration: float = 300.0  # [s] the paper's flat run
    swing_height: float = 0.2  # alpha [m]
    boxes: tuple[Box, ...] = ()
    ground_friction: float = 1.0
    initial_base_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m/s] world frame, at t = 0

    def __post_init__(self) -> None:
        if self.duration <= 0:
            raise ValueError(f"duration must be > 0 s, got {self.duration}")

    def world(self) -> World:
        return World(boxes=self.boxes, ground_friction=self.ground_friction)


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario("flat", "stepping in place on flat ground, no disturbance (paper: 717 steps in 300 s)"),
    )
}


def get_scenario(name: str) -> Scenario:
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; choose from {', '.join(SCENARIOS)}")
    return SCENARIOS[name]


__all__ = ["Scenario", "SCENARIOS", "get_scenario"]
