"""The report's "Which engine is right" section, from a small real `wbos-bench accuracy` run."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from experiments.accuracy import ACCURACY, AccuracyParams, run_accuracy
from experiments.accuracy.verdicts import without_premise
from reports.report import build_report
from reports.sections.attribution import envelope_attribution, landing_attribution, model_attribution
from scenarios.files import write_table

SMALL = AccuracyParams(
    steps=(0.002,),
    settings=False,
    flight_duration=0.5,
    fall_duration=0.5,
    drop_duration=0.6,
    rest_window=0.2,
    walk_duration=2.6,
    walk_settle=2.0,
    windows_per_kind=1,
    replay_duration=0.2,
    round_trips=2,
    slide_frictions=(0.3,),
    slide_headings=(45.0,),
    incline_headings=(45.0,),
    known_answer_steps=(0.002,),  # the reference's
)
TABLES = {"conservation", "drop", "known_answers", "local_error", "cross_engine", "divergence", "replay", "state_contract"}


@pytest.fixture(scope="module")
def measured(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("accuracy")
    outcome = run_accuracy(["mujoco", "pybullet"], out, SMALL, workers=1, progress=False)
    assert set(outcome.tables) == TABLES
    return out


@pytest.mark.slow
@pytest.mark.xdist_group("accuracy_measured")
def test_every_table_is_written_and_reported(measured: Path) -> None:
    for name in TABLES:
        assert (measured / ACCURACY / f"{name}.csv").exists()
    conservation = pd.read_parquet(measured / ACCURACY / "conservation.parquet")
    assert set(conservation["engine"]) == {"pinocchio", "mujoco", "pybullet"}
    assert conservation["valid"].all()
    markdown = build_report(measured)["markdown"].read_text()
    assert "## Which engine is right: physical accuracy" in markdown
    for caption in (
        "linear momentum drift",
        "Drop from 5 cm",
        "Local error of 50 ms windows",
        "The engines against each other",
        "Replay (L0)",
        "State contract (L1)",
        "Known-answer verdicts at 2 ms",
        "The known-answer pass bands and why",
        "Every engine and setting against the reference",
        "Model error against integration error",
        "Closed loop: each engine's flat walk",
    ):
        assert caption in markdown
    assert "Speed against accuracy" in markdown


def caption_rows(markdown: str, caption: str) -> list[str]:
    """The first cells (engines) of the rows of the table under `caption`."""
    table = markdown.split(f"**{caption}", 1)[1].split("\n\n**", 1)[0]
    return [line.strip("|").split(" | ")[0].strip() for line in table.splitlines()[4:] if line.startswith("|")]


@pytest.mark.slow
@pytest.mark.xdist_group("accuracy_measured")
def test_the_tables_at_each_engines_defaults_show_every_engine_measured(measured: Path) -> None:
    """A folder of accuracy measurements and no runs (`accuracy --set accuracy.settings=false`, then `report`)."""
    assert not (measured / "results.parquet").exists()
    markdown = build_report(measured)["markdown"].read_text()
    assert caption_rows(markdown, "Free flight, zero gravity") == ["pinocchio", "mujoco", "pybullet"]
    assert caption_rows(markdown, "Free fall under gravity") == ["pinocchio", "mujoco", "pybullet"]
    assert caption_rows(markdown, "Drop from 5 cm") == ["mujoco", "pybullet", "reference"]
    assert caption_rows(markdown, "Drop: resting penetration") == ["mujoco", "pybullet", "reference"]
    assert caption_rows(markdown, "Local error of 50 ms windows") == ["mujoco", "pybullet", "reference"]
    # the referee leads its own table; each engine's walk is set against its walk
    assert caption_rows(markdown, "Every engine and setting against the reference") == ["reference", "mujoco", "pybullet"]
    assert caption_rows(markdown, "Closed loop: each engine's flat walk") == ["mujoco", "pybullet"]


@pytest.mark.slow
@pytest.mark.xdist_group("accuracy_measured")
def test_every_engine_is_judged_against_the_reference(measured: Path) -> None:
    """The rows name the robot; the reference passes the known answers; each engine's windows
    have a model error beside their integration error, the reference's its own at the fine step;
    each walk's divergence from the reference's walk is there."""
    local = pd.read_parquet(measured / ACCURACY / "local_error.parquet")
    assert set(local["robot"]) == {"paper"}
    assert (local["model_error_mean"] > 0).all() and local["valid"].all()
    known = pd.read_parquet(measured / ACCURACY / "known_answers.parquet")
    reference = known[known["engine"] == "reference"]
    assert len(reference) == 7 and (reference["verdict"] == "pass").all(), reference["reason"].tolist()
    cross = pd.read_parquet(measured / ACCURACY / "cross_engine.parquet")
    assert {("mujoco", "reference"), ("pybullet", "reference")} <= set(zip(cross["a"], cross["b"]))
    divergence = pd.read_parquet(measured / ACCURACY / "divergence.parquet")
    assert sorted(divergence["engine"]) == ["mujoco", "pybullet"] and divergence["valid"].all()
    assert (divergence["com_divergence_max"] > 0).all() and (divergence["steps_compared"] > 0).all()


@pytest.mark.slow
@pytest.mark.xdist_group("accuracy_measured")
def test_the_known_answers_give_a_verdict_per_case_and_a_sentence_per_defect(measured: Path) -> None:
    """MuJoCo's sliding contact hops (the normal force swings); PyBullet passes every case of the
    small run but the diagonal slide, where its friction is off the motion."""
    table = pd.read_parquet(measured / ACCURACY / "known_answers.parquet")
    assert set(table["case"]) == {"slide", "incline_stick", "incline_slip", "rest", "touchdown"}
    assert set(table["verdict"]) <= {"pass", "fail", "invalid"}
    pybullet = table[table["engine"] == "pybullet"]
    [failed] = pybullet[pybullet["verdict"] != "pass"].to_dict("records")
    assert failed["motion"] == "diagonal" and "friction direction off the motion" in failed["reason"]
    markdown = build_report(measured)["markdown"].read_text()
    section = markdown.split("### Known answers", 1)[1].split("\n## ", 1)[0]
    [mujoco] = [line for line in section.splitlines() if line.startswith("| mujoco | default")][:1]
    assert "fail" in mujoco
    assert "- mujoco: normal force RMS change / weight" in section and "at its defaults; furthest: slide, mu 0.3" in section
    assert [line for line in section.splitlines() if line.startswith("- pybullet") and "friction direction" in line]


@pytest.mark.slow
@pytest.mark.xdist_group("accuracy_measured")
def test_an_invalid_known_answer_shows_its_reason_and_no_figure(measured: Path) -> None:
    table = pd.read_parquet(measured / ACCURACY / "known_answers.parquet")
    chosen = (table["engine"] == "pybullet") & (table["case"] == "slide")
    table.loc[chosen, ["valid", "verdict", "reason", "invalid_reasons"]] = [False, "invalid", "non-finite state", "non-finite state"]
    write_table(table, measured / ACCURACY / "known_answers")
    markdown = build_report(measured)["markdown"].read_text()
    figures = markdown.split("**Known answers, slide, at 2 ms**", 1)[1].split("\n\n**", 1)[0]
    [row] = [line for line in figures.splitlines() if line.startswith("| pybullet") and "forward" in line]
    cells = [cell.strip() for cell in row.strip("|").split(" | ")]
    assert cells[3:10] == ["invalid"] * 7 and cells[10] == "invalid" and cells[11] == "non-finite state"
    assert "pybullet at its defaults: slide, mu 0.3, forward, 45 deg is invalid: non-finite state." in markdown


@pytest.mark.slow
@pytest.mark.xdist_group("accuracy_measured")
def test_an_invalid_measurement_is_shown_as_invalid_never_as_a_number(measured: Path) -> None:
    drop = pd.read_parquet(measured / ACCURACY / "drop.parquet")
    drop.loc[drop["engine"] == "pybullet", ["valid", "invalid_reasons"]] = [False, "the robot tipped"]
    write_table(drop, measured / ACCURACY / "drop")
    markdown = build_report(measured)["markdown"].read_text()
    every = markdown.split("**Drop and rest, every engine", 1)[1].split("\n\n**", 1)[0]
    [row] = [line for line in every.splitlines() if line.startswith("| pybullet")]
    cells = [cell.strip() for cell in row.strip("|").split(" | ")]
    assert cells[3:] == ["invalid"] * 8 + ["the robot tipped"]


@pytest.mark.slow
@pytest.mark.xdist_group("accuracy_measured")
def test_one_engine_has_no_pair_to_set_against_another(measured: Path, tmp_path: Path) -> None:
    """`wbos-bench accuracy --engine mujoco` writes an empty cross_engine table: said, not raised."""
    out = tmp_path / "one"
    shutil.copytree(measured, out)
    write_table(pd.DataFrame(), out / ACCURACY / "cross_engine")
    markdown = build_report(out)["markdown"].read_text()
    assert "The engines against each other: no pair of engines measured (one engine, or engines measured one" in markdown
    assert "Local error of 50 ms windows" in markdown  # the other tables are shown as before


@pytest.mark.slow
@pytest.mark.xdist_group("accuracy_measured")
def test_an_unreadable_accuracy_table_is_named_in_the_status(measured: Path, tmp_path: Path) -> None:
    out = tmp_path / "damaged"
    shutil.copytree(measured, out)
    (out / ACCURACY / "drop.parquet").write_bytes(b"not parquet")
    markdown = build_report(out)["markdown"].read_text()
    status = markdown.split("## Status", 1)[1].split("\n## ", 1)[0]
    assert f"{ACCURACY}/drop.parquet is unreadable" in status
    assert "Drop from 5 cm" not in markdown and "Local error of 50 ms windows" in markdown


@pytest.mark.slow
@pytest.mark.xdist_group("accuracy_measured")
def test_a_case_without_its_premise_is_said_once_and_left_out_of_every_count(measured: Path, tmp_path: Path) -> None:
    out = tmp_path / "unpremised"
    shutil.copytree(measured, out)
    table = pd.read_parquet(out / ACCURACY / "known_answers.parquet")
    forward = (table["case"] == "slide") & (table["motion"] == "forward")
    no_premise = without_premise("the slide lifts a foot")
    table.loc[forward, list(no_premise)] = list(no_premise.values())
    write_table(table, out / ACCURACY / "known_answers")
    section = build_report(out)["markdown"].read_text().split("### Known answers", 1)[1].split("\n## ", 1)[0]
    said = [line for line in section.splitlines() if line.startswith("Not run on this robot")]
    assert said == [
        "Not run on this robot, on any engine, and left out of the counts, for want of the case's premise: slide, mu 0.3, "
        "forward, 45 deg (no premise: the slide lifts a foot)."
    ]
    kept = table[~forward]
    for engine, rows in kept.groupby("engine"):
        [line] = [line for line in section.splitlines() if line.startswith(f"| {engine} | default")][:1]
        assert line.rstrip(" |").endswith(f"{int((rows['verdict'] == 'pass').sum())} of {len(rows)}")
    assert "forward" not in section.split("**Known answers, slide", 1)[1].split("\n\n**", 1)[0]
    assert "is invalid: no premise" not in section


def flat_row(engine: str, peak: float, depth: float) -> dict[str, object]:
    return {
        "run": f"{engine}__flat",
        "engine": engine,
        "scenario": "flat",
        "status": "ok",
        "valid": True,
        "grf_left_z_peak": peak,
        "grf_right_z_peak": peak / 2,
        "contact_penetration_mean": depth,
    }


def test_landing_attribution_says_whether_the_lowest_peak_comes_with_the_softest_contact() -> None:
    soft = landing_attribution([flat_row("mujoco", 650.0, 0.0023), flat_row("dart", 3000.0, 0.00014)], None)
    assert soft is not None and soft.startswith("Landing-force peak, flat ground: mujoco lands with the lowest peak (650 N")
    assert "the softest contact" in soft
    hard = landing_attribution([flat_row("mujoco", 650.0, 0.0001), flat_row("dart", 3000.0, 0.002)], None)
    assert hard is not None and "not the deepest (dart sinks deepest)" in hard
    assert landing_attribution([flat_row("mujoco", 650.0, 0.0023)], None) is None  # one engine: nothing to attribute


def test_envelope_attribution_compares_local_error_of_the_default_and_the_best_setting() -> None:
    settings = pd.DataFrame(
        [
            {"engine": "drake", "setting": "default", "recovered_impulse": 7.5},
            {"engine": "drake", "setting": "discrete_solver=sap", "recovered_impulse": 16.0},
            {"engine": "mujoco", "setting": "default", "recovered_impulse": 16.5},
        ]
    )
    local = pd.DataFrame(
        [
            {"engine": "drake", "setting": "default", "dt": 0.001, "local_error_mean": 2.4e-3, "valid": True},
            {"engine": "drake", "setting": "discrete_solver=sap", "dt": 0.001, "local_error_mean": 2.3e-3, "valid": True},
        ]
    )
    same = envelope_attribution(settings, local)
    assert same is not None and "drake at its defaults recovers 7.5 N*s" in same and "the contact law, not the integration error" in same
    worse = envelope_attribution(settings, local.assign(local_error_mean=[6e-3, 2e-3]))
    assert worse is not None and "a larger local error at its defaults" in worse


def test_model_attribution_sets_the_engines_apart_only_beyond_their_integration_error() -> None:
    local = pd.DataFrame(
        [{"engine": e, "setting": "default", "dt": 0.00025, "local_error_mean": 6e-4, "valid": True} for e in ("dart", "drake", "mujoco")]
    )
    cross = pd.DataFrame(
        [
            {"a": "dart", "b": "drake", "dt": 0.00025, "error_mean": 2.4e-3},
            {"a": "dart", "b": "mujoco", "dt": 0.00025, "error_mean": 1.1e-2},
        ]
    )
    apart = model_attribution(local, cross)
    assert apart is not None and "2.40e-03 (dart-drake) to 1.10e-02 (dart-mujoco)" in apart and "disagree in their models" in apart
    close = model_attribution(local, cross.assign(error_mean=[1e-3, 1.1e-2]))
    assert close is not None and "pairs within twice the integration error (dart-drake)" in close
