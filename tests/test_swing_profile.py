"""The smooth swing profile (docs/design.md §4): the curve's shape, and the paper's swing times."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core_controller.controller import ControllerParams
from core_controller.gait import SwingParams, smooth_height, swing_reference
from scenarios.config import RunConfig
from scenarios.definitions import get_scenario
from scenarios.runner import simulate

SMOOTH = SwingParams(profile="smooth")
LIFTOFF, TARGET = np.array([0.0, 0.1, 0.02]), np.array([0.05, 0.1])


def test_the_smooth_curve_leaves_at_rest_peaks_at_its_apex_and_lands_at_its_speed():
    D = SMOOTH.smooth_duration
    assert smooth_height(0.0, SMOOTH) == (0.0, 0.0, 0.0)  # no step in acceleration at lift-off
    z, _, ddz = smooth_height(D / 2, SMOOTH)
    assert z == pytest.approx(
        SMOOTH.apex_fraction * SMOOTH.height + SMOOTH.touchdown_speed * D / 16
    )  # the bump's apex, and the landing term
    assert -ddz == pytest.approx(SMOOTH.max_acceleration)  # the bound is met at the apex
    end = smooth_height(D, SMOOTH)
    assert end[0] == pytest.approx(0.0, abs=1e-12) and end[1] == pytest.approx(-SMOOTH.touchdown_speed)
    before = smooth_height(D * (1 - 1e-9), SMOOTH)
    np.testing.assert_allclose(before[:2], end[:2], atol=1e-6)  # continuous into the constant-speed descent


def test_the_smooth_curve_stays_within_its_acceleration_and_its_rates_are_its_derivatives():
    t = np.linspace(0.0, SMOOTH.smooth_duration, 3001)[:-1]
    z, dz, ddz = np.array([smooth_height(x, SMOOTH) for x in t]).T
    assert np.abs(ddz).max() <= SMOOTH.max_acceleration * 1.001  # the landing term moves the peak a little
    assert (z >= 0).all()  # above the lift-off height until its end
    inner = slice(1, -1)  # central differences
    np.testing.assert_allclose(np.gradient(z, t)[inner], dz[inner], atol=1e-4)
    np.testing.assert_allclose(np.gradient(dz, t)[inner], ddz[inner], atol=0.01)


def test_a_higher_smooth_swing_lasts_longer_and_the_descent_ends_at_the_clamp():
    high = dataclasses.replace(SMOOTH, height=0.3)
    assert high.smooth_duration == pytest.approx(SMOOTH.smooth_duration * np.sqrt(1.5))
    late = swing_reference(1.0, LIFTOFF, TARGET, SMOOTH)
    assert late.pos[2] == pytest.approx(LIFTOFF[2] - SMOOTH.touchdown_depth) and late.vel[2] == 0.0 and late.acc[2] == 0.0
    early = swing_reference(0.5 * SMOOTH.smooth_duration, LIFTOFF, TARGET, SMOOTH)
    assert early.acc[2] == pytest.approx(-SMOOTH.max_acceleration)  # the reference carries its acceleration
    assert (early.pos[:2] == swing_reference(0.5 * SMOOTH.smooth_duration, LIFTOFF, TARGET, SwingParams()).pos[:2]).all()


@pytest.mark.parametrize("bad", [{"profile": "cubic"}, {"apex_fraction": 0.0}, {"max_acceleration": 0.0}, {"touchdown_speed": -0.1}])
def test_bad_smooth_parameters_are_refused(bad):
    with pytest.raises(ValueError, match="profile|max_acceleration"):
        SwingParams(**bad)


@pytest.mark.parametrize(
    ("engine", "scenario", "paper_swing"), [("mujoco", "flat", 0.158), ("mujoco", "swing_high", 0.177), ("dart", "flat", 0.158)]
)
def test_the_smooth_swing_gives_the_papers_swing_times_and_band_without_a_pulling_stance_force(engine, scenario, paper_swing):
    """DART's rigid contact is where a step in z'' at lift-off made the robot hop and the force pull."""
    swing = dataclasses.replace(ControllerParams().swing, profile="smooth")
    config = RunConfig(
        engine, dataclasses.replace(get_scenario(scenario), duration=6.0), controller=ControllerParams(swing=swing), recording=False
    )
    s = simulate(config, progress=False).summary
    assert s["fell"] is False
    assert s["swing_time_mean"] == pytest.approx(paper_swing, rel=0.1)
    assert s["com_z_band"] <= 1.2e-3  # the paper's 300 s band
    assert s["grf_model_pulling_fraction"] == 0.0
