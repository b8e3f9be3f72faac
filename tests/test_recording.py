"""A short real run's Rerun recording, read back through Rerun's own reader and CLI."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from core_controller.robot import BipedDescription
from scenarios import layout
from scenarios.blueprint import write_blueprint
from scenarios.config import RunConfig
from scenarios.definitions import Obstacle, Push, get_scenario
from scenarios.recording import RecordingParams, write_recording
from scenarios.runner import RunResult, simulate

pytestmark = pytest.mark.xdist_group("recording")

PARAMS = RecordingParams()


@pytest.fixture(scope="module")
def run() -> RunResult:
    # A push and an obstacle in one short run: both are drawn.
    scenario = dataclasses.replace(get_scenario("push"), duration=2.0, push=Push(time=1.0), obstacle=Obstacle(time=0.5))
    return simulate(RunConfig("mujoco", scenario), progress=False)


@pytest.fixture(scope="module")
def recording(run: RunResult, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, float]:
    path = tmp_path_factory.mktemp("rec") / "recording.rrd"
    seconds = write_recording(path, run.summary, run.timeseries, BipedDescription(), PARAMS)
    return path, seconds


@pytest.fixture(scope="module")
def temporal(recording: tuple[Path, float]) -> dict[str, list[pa.RecordBatch]]:
    """Every entity's record batches on the sim_time timeline, the only timeline."""
    batches: dict[str, list[pa.RecordBatch]] = defaultdict(list)
    for chunk in RrdReader(recording[0]).store().stream().to_chunks():
        if not chunk.is_static:
            assert chunk.timeline_names == [layout.TIMELINE], chunk.entity_path
            batches[chunk.entity_path].append(chunk.to_record_batch())
    return batches


def _column(batches: list[pa.RecordBatch], name: str) -> list:
    return [value for batch in batches for value in batch.column(name).to_pylist()]


def _sampled(rows: int, period: float, dt: float) -> np.ndarray:
    """What a sampling period should keep, counted here independently: every k-th row and the last."""
    k = int(round(period / dt))
    return np.array(sorted({*range(0, rows, k), rows - 1}))


def test_recording_has_ids_blueprint_and_returns_its_cost(run: RunResult, recording: tuple[Path, float]) -> None:
    path, seconds = recording
    reader = RrdReader(path)
    [store] = reader.recordings()
    assert (store.application_id, store.recording_id) == ("wbos-bench-push", run.summary["run"])
    assert [b.application_id for b in reader.blueprints()] == ["wbos-bench-push"]
    assert 0 < seconds < 30
    verify = subprocess.run([sys.executable, "-m", "rerun", "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stderr


def test_every_link_is_posed_at_the_pose_rate(run: RunResult, temporal: dict) -> None:
    ts = run.timeseries
    rows = _sampled(len(ts), PARAMS.pose_period, 0.001)
    for link in BipedDescription().links():
        batches = temporal[f"{layout.robot('mujoco')}/{link}"]
        assert sum(b.num_rows for b in batches) == len(rows), link
    torso = temporal[f"{layout.robot('mujoco')}/torso"]
    times = np.array([t.total_seconds() for t in _column(torso, layout.TIMELINE)])
    np.testing.assert_allclose(times, ts["t"].to_numpy()[rows], atol=1e-9)
    # The torso is the floating base: its pose is the recorded base pose.
    translation = np.array([v[0] for v in _column(torso, "Transform3D:translation")])
    np.testing.assert_allclose(translation, ts[["base_x", "base_y", "base_z"]].to_numpy()[rows], atol=1e-5)


def test_feet_forward_kinematics_match_the_controllers_swing_foot(run: RunResult, temporal: dict) -> None:
    """The recording poses the feet from base pose and joint angles; the controller reported its
    swing foot from its own model: they must agree where that foot swings."""
    ts = run.timeseries
    rows = _sampled(len(ts), PARAMS.pose_period, 0.001)
    swing_right = ts["stance"].astype(str).to_numpy()[rows] == "left"
    assert swing_right.sum() > 10
    foot = np.array([v[0] for v in _column(temporal[f"{layout.robot('mujoco')}/right_foot"], "Transform3D:translation")])
    np.testing.assert_allclose(foot[swing_right], ts[["swing_x", "swing_y", "swing_z"]].to_numpy()[rows][swing_right], atol=1e-5)


def test_series_steps_contacts_and_push(run: RunResult, temporal: dict) -> None:
    ts = run.timeseries
    series_rows = len(_sampled(len(ts), PARAMS.series_period, 0.001))
    for quantity, (columns, _) in layout.SCALAR_SERIES.items():
        scalars = _column(temporal[layout.series(quantity, "mujoco")], "Scalars:scalars")
        assert len(scalars) == series_rows and all(len(s) == len(columns) for s in scalars), quantity
    assert all(len(s) == 6 for s in _column(temporal[layout.series(layout.TORQUES, "mujoco")], "Scalars:scalars"))
    stance = ts["stance"].astype(str)
    switches = int((stance != stance.shift()).sum()) - 1  # the first row is no switch
    assert switches >= 3
    assert len(_column(temporal[layout.series(layout.SWING_TIME, "mujoco")], "Scalars:scalars")) == switches - 1
    assert len(_column(temporal[f"{layout.robot('mujoco')}/touchdown"], "Points3D:positions")) == switches
    # Two ticks of 2100 N, then a row that clears the arrow.
    arrows = _column(temporal[f"{layout.robot('mujoco')}/push"], "Arrows3D:vectors")
    assert [len(a) for a in arrows] == [1, 1, 0]
    np.testing.assert_allclose(arrows[0][0], np.array(Push().force_vector()) * PARAMS.push_arrow_scale, rtol=1e-6)
    events = [text for row in _column(temporal[layout.events("mujoco")], "TextLog:text") for text in row]
    assert sum(e.startswith("push") for e in events) == 1 and sum(e.startswith("touchdown") for e in events) == switches


def test_the_obstacle_appears_when_it_is_placed(run: RunResult, temporal: dict) -> None:
    placed_at = run.summary["obstacle_placed_at"]
    assert placed_at is not None and placed_at >= 0.5
    [box] = temporal[f"{layout.OBSTACLES}/placed"]
    assert [t.total_seconds() for t in box.column(layout.TIMELINE).to_pylist()] == [pytest.approx(placed_at)]
    np.testing.assert_allclose(box.column("Boxes3D:centers").to_pylist()[0][0], run.summary["obstacle_center"], atol=1e-6)


def test_blueprint_file_binds_to_the_scenario(tmp_path: Path) -> None:
    path = write_blueprint(tmp_path / "flat.rbl", "flat")
    [store] = RrdReader(path).blueprints()
    assert store.application_id == layout.application_id("flat") == "wbos-bench-flat"
