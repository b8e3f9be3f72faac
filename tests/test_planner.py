"""Foot placement planner: capture point plus step width, clamped to the reachable set; the swing's step-down."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from core_controller.gait import SwingParams, swing_reference
from core_controller.planner import PlannerParams, StrideVelocity, capture_point, clamp_to_reach, foot_target

G = 9.81
PAPER = PlannerParams(position_gain=0.0)  # eq. (11) plus the step-width term only


def target(com_xy, com_vel, side_sign, params=PAPER, z=0.9, zdd=0.0, heading=0.0, torso=(0.0, 0.0, 0.85), stance=(0.0, 0.0, 0.0)):
    return foot_target(
        np.asarray(com_xy, float),
        np.asarray(com_vel, float),
        np.zeros(2),
        np.zeros(2),
        z,
        zdd,
        side_sign,
        heading,
        np.asarray(torso, float),
        np.asarray(stance, float),
        params,
    )


def test_target_is_capture_point_plus_step_width():
    com, vel = np.array([0.03, -0.02]), np.array([0.2, 0.1])
    omega = math.sqrt(G / 0.9)
    expected_cp = com + vel / omega
    np.testing.assert_allclose(capture_point(com, vel, 0.9, 0.0, PAPER), expected_cp)
    np.testing.assert_allclose(target(com, vel, +1.0), expected_cp + [0.0, PAPER.step_width])
    np.testing.assert_allclose(target(com, vel, -1.0), expected_cp - [0.0, PAPER.step_width])


def test_omega_uses_vertical_acceleration():
    com, vel = np.zeros(2), np.array([0.3, 0.0])
    np.testing.assert_allclose(capture_point(com, vel, 0.9, 2.0, PAPER), vel / math.sqrt((G + 2.0) / 0.9))


def test_pure_capture_point_sends_both_feet_to_one_spot_and_step_width_separates_them():
    """Why the step-width term exists: stepping in place, eq. (11) alone gives the left and the
    right foot the same target; the term keeps them 2 * step_width apart, across the heading."""
    com, vel = np.array([0.01, 0.0]), np.zeros(2)
    no_width = PlannerParams(step_width=0.0, position_gain=0.0)
    np.testing.assert_allclose(target(com, vel, +1.0, no_width), target(com, vel, -1.0, no_width))
    heading = 0.7
    gap = target(com, vel, +1.0, heading=heading) - target(com, vel, -1.0, heading=heading)
    np.testing.assert_allclose(gap, 2 * PAPER.step_width * np.array([-math.sin(heading), math.cos(heading)]))


def test_target_is_clamped_to_reachable_set():
    torso = np.array([0.0, 0.0, 0.85])
    far = target([0.0, 0.0], [3.0, 2.0], +1.0, torso=torso)
    horizontal = math.sqrt(PAPER.max_reach**2 - torso[2] ** 2)
    assert math.hypot(*(far - torso[:2])) <= horizontal + 1e-12
    # direction kept
    unclamped = capture_point(np.zeros(2), np.array([3.0, 2.0]), 0.9, 0.0, PAPER) + [0.0, PAPER.step_width]
    np.testing.assert_allclose(far / np.linalg.norm(far), unclamped / np.linalg.norm(unclamped))
    near = np.array([0.05, 0.02])
    np.testing.assert_array_equal(clamp_to_reach(near, torso, 0.0, PAPER.max_reach), near)


def test_station_keeping_and_stride_velocity_terms():
    com, vel = np.array([0.1, 0.0]), np.zeros(2)
    keep = PlannerParams(position_gain=0.2, step_width=0.0)
    np.testing.assert_allclose(target(com, vel, 1.0, keep), com + 0.2 * com)
    stride = StrideVelocity()
    for t, x in [(0.0, 0.0), (0.2, 0.05), (0.4, 0.08)]:
        stride.touchdown(t, np.array([x, 0.0]))
    np.testing.assert_allclose(stride.value, [0.2, 0.0])


def test_hip_centred_reach_steps_further_than_the_paper_planner():
    # the reachable disc around a hip 0.1 m to the left reaches further left than the torso's
    torso, hip = np.array([0.0, 0.0, 0.87]), np.array([0.0, 0.1, 0.87])
    far_left = np.array([0.0, 1.0])
    assert clamp_to_reach(far_left, hip, 0.0, 0.88)[1] > clamp_to_reach(far_left, torso, 0.0, 0.88)[1] + 0.09
    with pytest.raises(ValueError, match="reach_origin"):
        PlannerParams(reach_origin="knee")  # type: ignore[arg-type]  # the wrong value under test


def test_step_down_keeps_reaching_down_after_its_time_and_is_off_by_default():
    liftoff, target = np.array([0.0, 0.1, 0.05]), np.array([0.02, 0.1])
    paper = SwingParams(profile="paper", step_delay=0.0)
    stepping = dataclasses.replace(paper, step_down_speed=0.3, step_down_after=0.25)
    for t in (0.05, 0.15, 0.25):  # before its time, the same swing
        assert swing_reference(t, liftoff, target, stepping).pos[2] == swing_reference(t, liftoff, target, paper).pos[2]
    held = swing_reference(0.35, liftoff, target, paper).pos[2]
    assert held == pytest.approx(0.05 - paper.touchdown_depth)  # the paper's swing holds its clamp
    assert swing_reference(0.35, liftoff, target, stepping).pos[2] == pytest.approx(held - 0.3 * 0.1)
    with pytest.raises(ValueError, match="step_down"):
        SwingParams(step_down_speed=-1.0)


def test_a_step_delay_lifts_the_foot_before_it_moves_towards_the_target():
    liftoff, target = np.array([0.0, 0.1, 0.02]), np.array([0.1, 0.1])
    paper = SwingParams(profile="paper", step_delay=0.0)
    delayed = dataclasses.replace(paper, step_delay=0.03)
    early = swing_reference(0.03, liftoff, target, delayed)
    assert early.pos[0] == 0.0 and early.vel[0] == 0.0  # risen, not moved
    assert early.pos[2] == swing_reference(0.03, liftoff, target, paper).pos[2]
    assert swing_reference(0.03 + 0.5 * paper.nominal_duration, liftoff, target, delayed).pos[0] == pytest.approx(0.05)  # halfway, late
    assert swing_reference(0.2, liftoff, target, delayed).pos[0] == pytest.approx(0.1)
