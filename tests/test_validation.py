"""`wbos-bench validate`: the cross-engine tables are computed, written and printed."""

from __future__ import annotations

import pandas as pd

from backends import ENGINES
from commands.cli import main
from experiments.validation import REFERENCE, ValidationParams, validate


def test_validation_tables_cover_every_engine_and_pair(robot):
    params = ValidationParams(configurations=2, open_loop_duration=0.2, closed_loop_duration=1.0)
    tables = validate(sorted(ENGINES), robot, params)
    agreement = tables["model_agreement"].set_index("engine")
    assert set(agreement.index) == set(ENGINES)
    assert (agreement["mass_matrix_rel_error"] < 1e-8).all() and (agreement["gravity_rel_error"] < 1e-8).all()
    pairs = {frozenset((a, b)) for a, b in zip(tables["open_loop_divergence"]["a"], tables["open_loop_divergence"]["b"])}
    names = [REFERENCE, *sorted(ENGINES)]
    assert pairs == {frozenset((a, b)) for i, a in enumerate(names) for b in names[i + 1 :]}
    divergence = tables["open_loop_divergence"]
    assert divergence["reference_inside_joint_limits"].all()
    # 0.2 s of smooth torques in free flight: every engine stays within a few mrad of Pinocchio
    assert (divergence.loc[divergence["a"] == REFERENCE, "q_error_peak"] < 0.01).all()
    walking = tables["closed_loop"].set_index("engine")
    assert set(walking.index) == set(ENGINES) and (walking["status"] == "ok").all()


def test_validate_command_writes_and_prints_tables(tmp_path, capsys):
    assert main(["validate", "--engine", "mujoco", "--out", str(tmp_path), "--duration", "1", "--configurations", "2"]) == 0
    printed = capsys.readouterr().out
    for name in ("model_agreement", "open_loop_divergence", "closed_loop"):
        assert name in printed
        table = pd.read_parquet(tmp_path / "validation" / f"{name}.parquet")
        assert len(table) >= 1
        assert (tmp_path / "validation" / f"{name}.csv").exists()
