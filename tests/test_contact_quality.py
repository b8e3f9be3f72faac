"""The contact figures and the validity gates on cases whose answer is plain geometry."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from backends import Box, World
from scenarios.config import RunConfig
from scenarios.contact_quality import BoxMove, contact_scores, surface_contact
from scenarios.definitions import get_scenario
from scenarios.runner import simulate
from scenarios.validity import failed_gates

RADIUS = 0.02
BOX = Box(center=(1.0, 0.0, 0.025), size=(0.2, 0.4, 0.05), friction=0.4)
WORLD = World(boxes=(BOX,), ground_friction=0.8)


def test_gap_normal_and_friction_are_those_of_the_nearest_surface() -> None:
    centers = np.array(
        [
            [0.0, 0.0, 0.025],  # 5 mm above the ground
            [0.0, 0.0, 0.018],  # 2 mm into it
            [1.0, 0.0, 0.069],  # 1 mm below the box's top face
            [1.1 + 0.012, 0.0, 0.05 + 0.016],  # beyond the box's top far edge: 2 cm from it, along (0.6, 0, 0.8)
            [0.85, 0.0, 0.03],  # 1 cm above the ground, 3 cm before the box's near face
        ]
    )
    gap, normal, friction, following = surface_contact(centers, np.zeros(len(centers)), WORLD, [], RADIUS)
    np.testing.assert_allclose(gap, [0.005, -0.002, -0.001, 0.0, 0.01], atol=1e-12)
    np.testing.assert_allclose(normal, [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.0, 1.0]], atol=1e-12)
    np.testing.assert_allclose(friction, [0.8, 0.8, 0.4, 0.4, 0.8])
    np.testing.assert_allclose(following[2:], [0.049, 0.046, 0.03], atol=1e-12)  # the ground under the box; the box beside


def test_a_box_counts_where_it_stood_at_each_tick() -> None:
    hidden = World(boxes=(dataclasses.replace(BOX, center=(50.0, 50.0, 0.025)),))
    centers = np.tile([1.0, 0.0, 0.07], (3, 1))
    gap, _, _, _ = surface_contact(centers, np.array([0.0, 1.0, 2.0]), hidden, [BoxMove(1.0, 0, BOX.center)], RADIUS)
    np.testing.assert_allclose(gap, [0.05, 0.05, 0.0], atol=1e-12)  # above the ground until the box came, after t = 1


def scores(force: list[list[float]], gap: list[float], friction: float = 0.5, following: float = np.inf) -> dict[str, Any]:
    n = len(force)
    return contact_scores(
        np.array(gap), np.tile([0.0, 0.0, 1.0], (n, 1)), np.full(n, friction), np.full(n, following), np.array(force, float)
    )


def test_scores_penetration_residual_and_cone() -> None:
    s = scores([[30.0, 40.0, 100.0], [0.0, 60.0, 100.0]], gap=[-0.002, 0.001])
    assert s["contact_ticks"] == 2
    assert s["contact_penetration_mean"] == pytest.approx(0.001) and s["contact_penetration_max"] == pytest.approx(0.002)
    assert s["contact_gap_max"] == pytest.approx(0.001)
    assert s["complementarity_residual_mean"] == pytest.approx((0.2 + 0.1) / 2)
    assert s["friction_cone_excess_fraction"] == pytest.approx(0.5)  # 60 N > 0.5 x 100 N; 50 N is on the cone
    assert s["friction_ratio_max"] == pytest.approx(1.2)


def test_a_foot_against_two_surfaces_or_unloaded_is_not_judged_against_a_cone() -> None:
    assert np.isnan(scores([[90.0, 0.0, 100.0]], gap=[0.0], following=0.001)["friction_cone_excess_fraction"])
    assert np.isnan(scores([[0.5, 0.0, 0.5]], gap=[0.0])["friction_ratio_max"])
    assert scores([], gap=[]) == {"contact_ticks": 0}


def test_gates_name_what_failed() -> None:
    q = np.tile([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, *[0.0] * 6], (3, 1))
    rates, speeds = np.zeros((3, 6)), np.zeros(3)
    assert failed_gates(q, rates, speeds) == []
    off = q.copy()
    off[1, 6] = 1.0 + 3e-6
    assert failed_gates(off, rates, speeds) == ["base quaternion norm off by 3.0e-06 (> 1e-06)"]
    assert failed_gates(q, rates, np.array([0.0, 25.0, 0.0])) == ["speed 25 m/s (> 20)"]
    assert failed_gates(q, rates + 150.0, speeds) == ["joint rate 150 rad/s (> 100)"]
    off[2, 0] = np.nan
    assert failed_gates(off, rates, speeds) == ["non-finite state"]


@pytest.mark.parametrize("engine", ["mujoco", "pybullet", "dart", "drake"])
def test_every_run_measures_its_contact_and_passes_the_gates(engine: str) -> None:
    summary = simulate(RunConfig(engine, dataclasses.replace(get_scenario("flat"), duration=1.5), recording=False), progress=False).summary
    assert summary["valid"] is True and summary["invalid_reasons"] is None
    assert summary["contact_ticks"] > 1000  # both feet in contact most of 1.5 s
    assert 0.0 < summary["contact_penetration_max"] < 0.01
    assert summary["contact_penetration_mean"] <= summary["contact_penetration_max"]
