"""The per-tick record: each quantity in its own columns and each row's timing in its row, whenever
the rows are read."""

from __future__ import annotations

import numpy as np
import pandas as pd

from backends.base import FootContact
from core_controller.controller import ControlOutput
from core_controller.robot import ACTUATED_JOINTS, SIDES
from scenarios import timeseries
from scenarios.timeseries import COLUMNS, PUSH_COLUMNS, TIMING_COLUMNS, TimeSeries


def output(k: int) -> ControlOutput:
    x = float(k)
    return ControlOutput(
        tau=np.full(6, x),
        stance="left" if k % 2 else "right",
        switched=False,
        target_xy=np.full(2, x),
        swing_ref=np.full(3, x),
        swing_pos=np.full(3, x),
        feet_pos={"left": np.full(3, x), "right": np.full(3, -x)},
        com_pos=np.full(3, x),
        com_vel=np.full(3, x),
        com_acc_cmd=x,
        grf_model=np.full(3, x),
        fell=False,
    )


def test_every_rows_timing_is_in_its_row_read_during_the_run_or_after(monkeypatch) -> None:
    monkeypatch.setattr(timeseries, "TIMED_ROWS", 4)  # timings kept aside four rows at a time
    series, contacts = TimeSeries(10), {"left": FootContact(True, 1.0, np.ones(3), np.zeros(3)), "right": FootContact()}
    seen = []
    for k in range(10):
        out = output(k)
        series.record(0.001 * k, out, contacts, np.full(13, float(k)), np.full(12, float(k)), (out.com_pos, out.com_vel))
        series.timing(k, 10.0 * k, 100.0 * k)
        if k in (2, 5):  # as a live view reads them: some kept aside, some in their columns
            seen.append(series.recorded_since(0)[list(TIMING_COLUMNS)].to_numpy().copy())
    ts = series.frame()
    expected = np.array([[k, 10.0 * k, 100.0 * k] for k in range(10)])
    assert np.array_equal(ts[list(TIMING_COLUMNS)].to_numpy(), expected)
    assert np.array_equal(seen[0], expected[:3]) and np.array_equal(seen[1], expected[:6])
    assert np.array_equal(ts["q_left_knee"], np.arange(10.0)) and np.array_equal(ts["foot_right_x"], -np.arange(10.0))
    assert ts["contact_left"].all() and not ts["contact_right"].any() and list(ts["stance"][:2]) == ["right", "left"]


def named(prefix: str, names: str | tuple[str, ...], values: np.ndarray) -> dict[str, float]:
    return {f"{prefix}{name}": float(value) for name, value in zip(names, values, strict=True)}


def as_columns(t: float, out: ControlOutput, contacts: dict[str, FootContact], q: np.ndarray, v: np.ndarray, com) -> dict[str, object]:
    """A tick's row by the columns' names: what `record` must write, quantity by quantity."""
    row: dict[str, object] = {"t": t, **named("com_", "xyz", com[0]), **named("com_v", "xyz", com[1]), "com_az_cmd": out.com_acc_cmd}
    row |= {"stance": out.stance, **named("target_", "xy", out.target_xy), **named("swing_", "xyz", out.swing_pos)}
    row |= named("swing_ref_", "xyz", out.swing_ref)
    row |= {f"contact_{side}": contacts[side].in_contact for side in SIDES}
    for side in SIDES:
        row |= named(f"foot_{side}_", "xyz", out.feet_pos[side])
    row |= {**named("tau_", ACTUATED_JOINTS, out.tau), **named("grf_model_", "xyz", out.grf_model), "task_scale": out.task_scale}
    for side in SIDES:
        row |= named(f"grf_{side}_", "xyz", contacts[side].force)
    row |= named("base_", ("x", "y", "z", "qx", "qy", "qz", "qw"), q[:7])
    return row | named("q_", ACTUATED_JOINTS, q[7:]) | named("dq_", ACTUATED_JOINTS, v[6:])


def test_each_quantity_is_in_its_own_columns_as_it_was_when_recorded(monkeypatch) -> None:
    """Rows kept aside four at a time, read during the run and after; the controller's arrays are
    overwritten in place every tick (as the compiled kernel's views are), and every third tick the
    CoM recorded is the true one, not the controller's."""
    monkeypatch.setattr(timeseries, "TIMED_ROWS", 4)
    rng = np.random.default_rng(5)
    out, series, expected, seen = output(0), TimeSeries(10), [], pd.DataFrame()
    for k in range(10):
        arrays = (out.tau, out.target_xy, out.swing_ref, out.swing_pos, *out.feet_pos.values(), out.com_pos, out.com_vel, out.grf_model)
        for array in arrays:
            array[:] = rng.normal(size=len(array))
        out.stance, out.com_acc_cmd, out.task_scale = SIDES[k % 2], rng.normal(), rng.uniform()
        contacts: dict[str, FootContact] = {s: FootContact(bool(rng.integers(2)), 1.0, rng.normal(size=3), np.zeros(3)) for s in SIDES}
        q, v = rng.normal(size=13), rng.normal(size=12)
        com = (rng.normal(size=3), rng.normal(size=3)) if k % 3 == 0 else (out.com_pos, out.com_vel)
        series.record(0.001 * k, out, contacts, q, v, com)
        expected.append(as_columns(0.001 * k, out, contacts, q, v, com))
        series.timing(0.0, 0.0, 0.0)
        if k == 5:
            seen = series.recorded_since(0).copy()
    ts = series.frame()
    assert list(ts.columns) == list(COLUMNS)
    recorded = [c for c in COLUMNS if c not in PUSH_COLUMNS + TIMING_COLUMNS]
    assert sorted(recorded) == sorted(expected[0])  # every column but the push and the timings
    wanted = pd.DataFrame(expected)[recorded]
    pd.testing.assert_frame_equal(ts[recorded], wanted, check_dtype=False, check_categorical=False)
    codes = wanted.assign(stance=(wanted["stance"] == "right").astype(float))
    pd.testing.assert_frame_equal(seen[recorded].iloc[:6], codes.iloc[:6], check_dtype=False)  # stance and contacts as their codes
    assert (ts[list(PUSH_COLUMNS)] == 0.0).all().all()
