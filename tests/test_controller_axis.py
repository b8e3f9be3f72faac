"""The control law as an axis of a matrix: `--controller`, run names and summaries that carry the law,
a default run unchanged, and the report's comparison of the laws."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import pandas as pd
import pytest

from core_controller.controller import ControllerParams
from reports import controllers
from reports.report import build_report
from scenarios.config import RunConfig
from scenarios.definitions import get_scenario

from .flat_runs import run_flat
from .test_report import RUNS, table_rows

FLAT = dataclasses.replace(get_scenario("flat"), duration=0.5)


@pytest.fixture(scope="module")
def out(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("laws") / "out"
    assert run_flat(out, "--duration", "1.2", "--controller", "all", "--workers", "1") == 0
    assert run_flat(out, "--duration", "1.2", "--set", "controller.kernel=python") == 0
    return out


@pytest.mark.xdist_group("laws")
def test_each_law_has_its_run_named_after_it(out):
    runs = sorted(p.name for p in (out / "runs").iterdir())
    assert runs == ["mujoco__flat__controller.kernel=python,duration=1.2", "mujoco__flat__duration=1.2", "mujoco__flat__tsid__duration=1.2"]
    table = pd.read_parquet(out / "results.parquet").set_index("run")
    assert table.loc["mujoco__flat__tsid__duration=1.2", ["controller_law", "controller_kernel"]].tolist() == ["tsid", "python"]
    assert table.loc["mujoco__flat__duration=1.2", ["controller_law", "controller_kernel"]].tolist() == ["wbos", "compiled"]
    params = json.loads((out / "runs" / "mujoco__flat__tsid__duration=1.2" / "summary.json").read_text())["params"]["controller"]
    assert params["law"] == "tsid" and params["kernel"] == "python"  # the kernel that ran it, said in its params


def test_the_default_run_keeps_its_name_and_the_compiled_kernel():
    config = RunConfig("mujoco", get_scenario("flat"))
    assert config.name == "mujoco__flat"
    assert config.resolved_controller().kernel == "compiled"
    assert RunConfig("mujoco", get_scenario("flat"), controller=ControllerParams(law="tsid")).name == "mujoco__flat__tsid"


@pytest.mark.parametrize(
    "args, message",
    [
        (["--controller", "lqr"], "unknown control law lqr"),
        (["--controller", "tsid", "--set", "controller.law=wbos"], "both choose the control law"),
        (["--set", "controller.law=mpc"], "law must be one of"),
    ],
)
def test_a_bad_law_is_refused_before_anything_runs(tmp_path, capsys, args, message):
    target = tmp_path / "out"
    code: int | str | None
    try:
        code = run_flat(target, *args)
    except SystemExit as exit_info:
        code = exit_info.code
    assert code == 2 and message in capsys.readouterr().err
    assert not target.exists()


def test_without_tsid_its_law_is_refused_before_anything_runs_and_wbos_still_runs(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "tsid", None)  # `import tsid` now raises ImportError
    target = tmp_path / "out"
    code = run_flat(target, "--controller", "all")
    assert code == 2 and "the TSID law needs the tsid package" in capsys.readouterr().err
    assert not target.exists()
    assert run_flat(target, "--duration", "1.2") == 0


@pytest.mark.xdist_group("laws")
def test_the_report_compares_the_laws_run_by_run(out):
    markdown = build_report(out)["markdown"].read_text()
    assert "## Controllers: WBOS against TSID's QP inverse-dynamics law" in markdown
    caption = next(line.strip("*") for line in markdown.splitlines() if line.startswith("**Runs that differ only in the controller"))
    rows = {(row[2], row[3]): row for row in table_rows(markdown, caption)}
    assert set(rows) == {("wbos", "compiled"), ("wbos", "python"), ("tsid", "python")}
    ticks = pd.read_parquet(out / "results.parquet").set_index("run")["controller_us_median"]
    ratio = ticks["mujoco__flat__tsid__duration=1.2"] / ticks["mujoco__flat__duration=1.2"]
    assert rows[("tsid", "python")][-2] == f"{ratio:.2f}" and rows[("wbos", "compiled")][-2] == "1.00"
    assert controllers.CLAIM in markdown and "x the Python WBOS tick" in markdown
    assert sorted(row[2] for row in table_rows(markdown, RUNS)) == ["tsid (python)", "wbos (compiled)", "wbos (python)"]  # runs told apart
    assert "wbos-bench run --engine mujoco --scenario flat --controller tsid --duration 1.2 --out DIR" in markdown  # reproduced as run


def test_runs_of_other_parameters_are_not_compared():
    base = {"status": "ok", "engine": "mujoco", "scenario": "flat", "controller_us_median": 10.0}
    wbos = RunConfig("mujoco", FLAT).params()
    baseline = RunConfig("mujoco", dataclasses.replace(FLAT, duration=0.7), controller=ControllerParams(law="tsid")).params()
    rows = [
        {**base, "controller_law": "wbos", "params_json": json.dumps(wbos)},
        {**base, "controller_law": "tsid", "params_json": json.dumps(baseline)},
    ]
    assert controllers.groups(rows) == [[rows[1]]]
    assert controllers.comparison(rows)["tick / compiled WBOS"].isna().all()


def test_the_answer_says_what_the_qp_bought_and_where_it_had_no_solution():
    def row(law: str, kernel: str, tick: float, pulling: float, **more) -> dict:
        params = json.dumps({"engine": "mujoco", "controller": {"law": law, "kernel": kernel}})
        return {
            "status": "ok",
            "engine": "mujoco",
            "scenario": "flat",
            "controller_law": law,
            "controller_kernel": kernel,
            "params_json": params,
            "controller_us_median": tick,
            "grf_model_pulling_fraction": pulling,
            "grf_model_outside_cone_fraction": 0.0,
            "fell": True,
            **more,
        }

    table = controllers.comparison(
        [row("wbos", "compiled", 10.0, 0.11), row("wbos", "python", 100.0, 0.11), row("tsid", "python", 150.0, 0.01, law_unsolved_ticks=30)]
    )
    text = controllers.answer(table)
    assert "1.50 x the Python WBOS tick" in text and "WBOS is the cheaper law" in text and "15.0 x the compiled WBOS tick" in text
    assert "pulled in 11.00% of ticks" in text and "TSID's in 1.00%" in text
    assert "no solution on 30 tick(s) of 1 run(s), 1 of which fell" in text
