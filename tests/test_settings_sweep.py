"""The settings sweep: per engine its defaults and each alternative setting, one changed at a time,
each with a flat run, a push run and the lateral envelope's bisections; its rows, and the report's
spread across engines beside the spread across one engine's settings."""

from __future__ import annotations

import pandas as pd
import pytest

from experiments.sweeps.driver import plan
from experiments.sweeps.dt import DtGrid
from experiments.sweeps.record import SWEEPS
from experiments.sweeps.settings import ALTERNATIVES, DEFAULT_SETTING, SettingSearch
from reports.document import Table
from reports.plots import PlotParams
from reports.sweeps import sweep_blocks
from reports.sweeps.settings import largest_moves, rows_table, spread_table
from scenarios.assignments import parse_assignments
from scenarios.engine_settings import SETTINGS
from scenarios.files import write_table

from .conftest import searches_of


def test_one_search_per_engine_and_setting_each_changing_one_setting():
    _, planned = plan("settings", ["mujoco", "drake"], parse_assignments([]), sweep_id="t")
    searches = searches_of(SettingSearch, planned)
    assert [(s.flat.engine, s.setting) for s in searches] == [
        (engine, setting) for engine in ("mujoco", "drake") for setting in (DEFAULT_SETTING, *(f"{k}={v}" for k, v in ALTERNATIVES[engine]))
    ]
    for search in searches:
        default = SETTINGS[search.flat.engine]()
        changed = {k for k in vars(default) if getattr(search.flat.settings, k) != getattr(default, k)}
        assert len(changed) == (0 if search.setting == DEFAULT_SETTING else 1)
        assert search.flat.settings == search.push.settings and all(e.base.settings == search.flat.settings for e in search.envelope)
        assert search.flat.scenario.duration == 20.0 and search.flat.scenario.push is None
        push = search.push.scenario.push
        assert push is not None and push.time == 6.0 and search.push.scenario.duration == 11.0
        assert sorted(e.direction for e in search.envelope) == [90.0, 270.0] and {e.phase for e in search.envelope} == {0.5}
    names = [c.name for s in searches for c in (s.flat, s.push)]
    assert len(set(names)) == len(names)


def test_the_settings_sweep_refuses_engine_settings_of_its_own():
    with pytest.raises(ValueError, match="sets the engines' settings itself"):
        plan("settings", ["mujoco"], parse_assignments(["engine.cone=pyramidal"]), sweep_id="t")


def summaries_of(search: SettingSearch, figures: dict[str, float], threshold: float) -> None:
    """Drive a search with made-up outcomes: the envelope recovers up to `threshold` N*s."""
    while proposals := search.proposals():
        for config in proposals:
            impulse = config.scenario.push.impulse if config.scenario.push else 0.0
            search.record(
                {
                    "run": config.name,
                    "status": "ok",
                    "fell": False,
                    "recovered": impulse <= threshold,
                    "push_impulse_applied": impulse,
                    "push_complete": True,
                    "grf_left_z_peak": figures["peak"],
                    "grf_right_z_peak": figures["peak"] / 2,
                    **figures,
                }
            )


def test_rows_and_spreads_from_the_runs_and_in_the_report(tmp_path):
    _, planned = plan("settings", ["mujoco", "pybullet"], parse_assignments(["sweep.tolerance=1"]), sweep_id="t")
    searches = searches_of(SettingSearch, planned)
    for i, search in enumerate(searches):
        moved = search.setting == "contact_timeconst=0.002"  # the one that moves the landing peak
        figures = {"swing_time_mean": 0.22, "com_z_band": 0.002, "real_time_factor": 5.0, "peak": 2700.0 if moved else 650.0 + i}
        summaries_of(search, figures, threshold=10.0 if search.flat.engine == "mujoco" else 6.0)
    table = pd.DataFrame([row for s in searches for row in s.rows(tmp_path)])
    assert len(table) == 2 + len(ALTERNATIVES["mujoco"]) + len(ALTERNATIVES["pybullet"])
    assert set(table["landing_force_peak"][table["setting"] == "contact_timeconst=0.002"]) == {2700.0}
    assert all(9.0 <= x <= 10.0 for x in table["recovered_impulse"][table["engine"] == "mujoco"])
    spread = spread_table(table).set_index("figure")
    assert spread.loc["landing-force peak, flat [N]", "mujoco, across its settings"].endswith(": 2.05e+03")
    assert "(mujoco)" in spread.loc["recovered impulse, mid swing, the smaller of left and right [N*s]", "across engines, at defaults"]
    top = largest_moves(table, 1).iloc[0]
    assert (top["engine"], top["setting"], top["figure"]) == ("mujoco", "contact_timeconst=0.002", "landing-force peak, flat")
    table.insert(0, "sweep_id", "engine-settings-t")
    write_table(table, tmp_path / SWEEPS / "engine-settings-t")
    captions = [b.caption for b in sweep_blocks(tmp_path, PlotParams()) if isinstance(b, Table)]
    assert any(
        "spread at their defaults beside each engine's spread over its own settings (one changed at a time; flat runs of 20 s" in c
        for c in captions
    )
    assert any("move a figure most" in c for c in captions) and any("every engine and setting" in c for c in captions)


def test_a_setting_whose_run_ended_on_an_error_says_so_in_its_row():
    table = pd.DataFrame(
        [
            {"engine": "drake", "setting": s, "flat_status": "ok", "flat_fell": False, "push_status": p, "push_fell": f}
            for s, p, f in (("default", "ok", False), ("discrete_solver=tamsi", "failed", None))
        ]
    )
    shown = rows_table(table).set_index("setting")
    assert shown.loc["default", "push fell"] is False and shown.loc["default", "flat fell"] is False
    assert shown.loc["discrete_solver=tamsi", "push fell"] == "failed: the run ended on an error"
    assert shown.loc["discrete_solver=tamsi", "flat fell"] is False


def test_other_sweeps_take_engine_settings_as_runs_do():
    _, planned = plan("dt", ["mujoco"], parse_assignments(["engine.cone=pyramidal", "sweep.steps=0.001"]), sweep_id="t")
    assert searches_of(DtGrid, planned)[0].configs[0].settings.cone == "pyramidal"
    _, planned = plan("dt", ["mujoco", "dart"], parse_assignments(["engine.cone=pyramidal", "sweep.steps=0.001"]), sweep_id="t")
    searches = searches_of(DtGrid, planned)
    assert [s.configs[0].settings == SETTINGS[e]() for s, e in zip(searches, ("mujoco", "dart"))] == [False, True]
    with pytest.raises(ValueError, match="engine.cone is a setting of mujoco, not of dart"):
        plan("dt", ["dart"], parse_assignments(["engine.cone=pyramidal"]), sweep_id="t")
