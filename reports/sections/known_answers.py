"""The known-answer cases in the report's "Which engine is right" (docs/design.md §9): per engine and
setting the verdicts, a sentence for each measure an engine gets wrong with its figure, the cases'
figures, their bands and why, and the verdicts over the time steps. A row that failed a validity
gate is "invalid", its figures never numbers."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from experiments.accuracy.contact_statics import IMPACT, SPLIT
from experiments.accuracy.sliding import (
    CREEP,
    DECELERATION,
    DIRECTION,
    DRIFT,
    HEADING,
    INCLINE_NORMAL,
    NORMAL,
    NORMAL_SPREAD,
    SLIP_FRICTION,
    STOPPING,
)
from experiments.accuracy.stepping import DEFAULT_SETTING
from experiments.accuracy.verdicts import FAIL, INVALID, PASS, Band, lacks_premise

from ..document import Block, Bullets, Heading, Paragraph, Table, fmt
from ..folder import invalid

SHOWN_DT = 0.001  # [s] the step whose verdicts the section leads with, when measured
BANDS: dict[str, tuple[Band, ...]] = {
    "slide": (DECELERATION, STOPPING, DIRECTION, DRIFT, HEADING, NORMAL, NORMAL_SPREAD),
    "incline_stick": (CREEP, INCLINE_NORMAL),
    "incline_slip": (SLIP_FRICTION, INCLINE_NORMAL),
    "rest": (SPLIT,),
    "touchdown": (IMPACT,),
}
SETTING_ORDER = ("engine", "setting")


def variant(row: pd.Series) -> str:
    """A row's case in words: "slide, mu 0.3, forward, 45 deg"."""
    parts = [str(row["case"]).replace("_", " ")]
    if row["case"] == "slide":
        parts += [f"mu {row['friction']:g}", str(row["motion"]), f"{row['heading']:g} deg"]
    elif str(row["case"]).startswith("incline"):
        parts += [f"mu {row['friction']:g}", f"slope {row['tilt']:.1f} deg", f"downhill {row['heading']:g} deg"]
    return ", ".join(parts)


CASE_ORDER = ("slide", "incline_stick", "incline_slip", "rest", "touchdown")


def _group(row: pd.Series) -> str:
    return f"slide mu {row['friction']:g}" if row["case"] == "slide" else str(row["case"]).replace("_", " ")


def in_case_order(table: pd.DataFrame) -> pd.DataFrame:
    rank = {case: i for i, case in enumerate(CASE_ORDER)}
    return table.iloc[np.argsort(table["case"].map(lambda c: rank.get(c, len(rank))).to_numpy(), kind="stable")]


def _summary(rows: pd.DataFrame) -> str:
    """One cell: "pass", or how many of the group's rows failed or were invalid."""
    verdicts = rows["verdict"].tolist()
    if all(v == PASS for v in verdicts):
        return PASS
    counts = [f"{word} {verdicts.count(word)} of {len(verdicts)}" for word in (FAIL, INVALID) if verdicts.count(word)]
    return ", ".join(counts)


def verdict_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per engine and setting (rows), per case group (columns), at one step."""
    groups = list(dict.fromkeys(_group(r) for _, r in in_case_order(table).iterrows()))
    records = []
    for (engine, setting), rows in table.groupby(list(SETTING_ORDER), sort=False):
        by_group = rows.assign(group=[_group(r) for _, r in rows.iterrows()])
        record = {"engine": engine, "setting": setting}
        for group in groups:
            chosen = by_group[by_group["group"] == group]
            record[group] = _summary(chosen) if len(chosen) else "n/a"
        record["passed"] = f"{int((rows['verdict'] == PASS).sum())} of {len(rows)}"
        records.append(record)
    return pd.DataFrame(records)


def _settings_phrase(failing: list[str], settings: list[str]) -> str:
    if len(settings) > 1 and set(failing) == set(settings):
        return f"at every setting ({len(settings)})"
    named = ["its defaults" if s == DEFAULT_SETTING else s for s in failing]
    return "at " + ", ".join(named)


def defects(table: pd.DataFrame) -> list[str]:
    """A sentence for each engine and measure outside its band: its figure over the cases it
    fails, at which of the engine's settings, the band, and the case furthest out; then each
    invalid row with its reason."""
    sentences = []
    for engine, rows in table.groupby("engine", sort=False):
        settings = list(dict.fromkeys(rows["setting"]))
        for case, case_rows in in_case_order(rows).groupby("case", sort=False):
            valid = case_rows[case_rows["verdict"] != INVALID]
            for band in BANDS.get(str(case), ()):
                outside = valid[~valid[band.column].astype(float).map(band.holds)]
                if outside.empty:
                    continue
                figures = outside[band.column].astype(float)
                off = (figures - (band.low + band.high) / 2).abs()
                furthest = outside[off >= off.max() * (1 - 1e-6)]  # ties (settings that change nothing here): the defaults first
                worst = furthest.iloc[int(np.argmax((furthest["setting"] == DEFAULT_SETTING).to_numpy()))]
                low, high = figures.min(), figures.max()
                span = fmt(low, "{:.3g}") if np.isclose(low, high, rtol=1e-3) else f"{low:.3g} to {high:.3g}"
                failing = list(dict.fromkeys(outside["setting"]))
                sentences.append(
                    f"{engine}: {band.label} {span} (band {band.range()}) in {len(outside)} of {len(case_rows)} "
                    f"{str(case).replace('_', ' ')} cases, {_settings_phrase(failing, settings)}; furthest: {variant(worst)}, "
                    f"{'at its defaults' if worst['setting'] == DEFAULT_SETTING else 'with ' + str(worst['setting'])}."
                )
        for _, row in rows[rows["verdict"] == INVALID].iterrows():
            at = "at its defaults" if row["setting"] == DEFAULT_SETTING else f"with {row['setting']}"
            sentences.append(f"{engine} {at}: {variant(row)} is invalid: {row['reason']}.")
    return sentences


FIGURES: dict[str, tuple[tuple[str, str, str], ...]] = {
    "slide": (
        ("deceleration / (mu g)", "deceleration_ratio", "{:.3f}"),
        ("stopping / (v^2 / (2 mu g))", "stopping_ratio", "{:.3f}"),
        ("direction off [deg]", "direction_error", "{:.2f}"),
        ("feet's lateral drift [mm]", "lateral_drift", "{:.1f}"),
        ("turn [deg]", "yaw_change", "{:.2f}"),
        ("normal / weight", "normal_ratio", "{:.3f}"),
        ("normal RMS change / weight", "normal_spread", "{:.3f}"),
    ),
    "incline": (
        ("creep [mm/s]", "creep_speed", "{:.3f}"),
        ("acceleration / g (sin - mu cos)", "acceleration_ratio", "{:.3f}"),
        ("implied friction / mu", "friction_ratio", "{:.3f}"),
        ("normal / (weight cos)", "normal_ratio", "{:.3f}"),
    ),
    "rest and touchdown": (
        ("foot normal force off statics / weight", "split_error", "{:.4f}"),
        ("post-impact velocity off the rigid map", "impact_error", "{:.3f}"),
    ),
}
SCALE = {"lateral_drift": 1e3, "creep_speed": 1e3}


def figure_table(rows: pd.DataFrame, columns: tuple[tuple[str, str, str], ...]) -> pd.DataFrame:
    records = []
    for _, row in rows.iterrows():
        record = {"engine": row["engine"], "setting": row["setting"], "case": variant(row)}
        for label, column, spec in columns:
            value = row.get(column)
            record[label] = "invalid" if invalid(row) else fmt(None if value is None else SCALE.get(column, 1.0) * float(value), spec)
        record["verdict"] = row["verdict"]
        record["why"] = row["reason"] if isinstance(row.get("reason"), str) else ""
        records.append(record)
    return pd.DataFrame(records)


def over_steps(table: pd.DataFrame) -> pd.DataFrame:
    """Per engine and setting, the cases passed at each time step."""
    steps = sorted(table["dt"].unique())
    records = []
    for (engine, setting), rows in table.groupby(list(SETTING_ORDER), sort=False):
        record = {"engine": engine, "setting": setting}
        for dt in steps:
            at = rows[np.isclose(rows["dt"], dt)]
            record[f"{1e3 * dt:g} ms"] = f"{int((at['verdict'] == PASS).sum())} of {len(at)}" if len(at) else "n/a"
        records.append(record)
    return pd.DataFrame(records)


def band_table() -> pd.DataFrame:
    seen: dict[str, Band] = {}
    for bands in BANDS.values():
        for band in bands:
            seen.setdefault(band.label, band)
    return pd.DataFrame([{"measure": b.label, "pass band": b.range(), "why": b.why} for b in seen.values()])


def known_answer_blocks(table: pd.DataFrame, engines: Sequence[str]) -> list[Block]:
    order = {engine: i for i, engine in enumerate(engines)}
    table = table.assign(_order=table["engine"].map(lambda e: order.get(e, len(order))), _default=table["setting"] != DEFAULT_SETTING)
    table = (
        in_case_order(table).sort_values(["_order", "engine", "_default", "setting"], kind="stable").drop(columns=["_order", "_default"])
    )
    unpremised = table["reason"].map(lacks_premise)
    without, table = table[unpremised], table[~unpremised]
    steps = sorted(table["dt"].unique())
    shown = SHOWN_DT if any(np.isclose(steps, SHOWN_DT)) else steps[0]
    at = table[np.isclose(table["dt"], shown)]
    step = f"{1e3 * shown:g} ms"
    blocks: list[Block] = [
        Heading("Known answers: contact cases of exact outcome", 3),
        Paragraph(
            "The robot held as one block (its joints by a stiff PD, its torso level by an external pure couple, so that only "
            "gravity and the contact act on its centre of mass), in cases whose outcome rigid Coulomb contact gives exactly: "
            "sliding forward, along a diagonal of its feet and sideways, at three headings and two friction coefficients "
            "(deceleration mu g opposite the motion, "
            "stopping after v^2 / (2 mu g), no drift, its weight on the ground), on an incline just below and just above atan(mu) "
            "(gravity tilted; stick, or slide at g (sin theta - mu cos theta)), resting with its weight off centre (each foot's "
            "load by statics) and landing with a known velocity (the rigid inelastic impact map of the model). Figures come from "
            "the robot's motion, the normal forces from the engine's report. Each measure has a pass band, a soft contact's "
            "allowance stated with it (below); a case passes when every measure is inside its band (docs/design.md §9). What the "
            "cases find wrong in an engine is reproduced with that engine's own API alone in `experiments/accuracy/findings/`."
        ),
        Table(verdict_table(at), f"Known-answer verdicts at {step}, every engine and setting"),
    ]
    if not without.empty:
        cases = without.drop_duplicates(["case", "friction", "motion", "heading"])
        blocks.append(
            Paragraph(
                "Not run on this robot, on any engine, and left out of the counts, for want of the case's premise: "
                + "; ".join(f"{variant(row)} ({row['reason']})" for _, row in cases.iterrows())
                + "."
            )
        )
    sentences = defects(at)
    if sentences:
        blocks.append(Paragraph(f"What the cases find at {step}, one sentence per measure an engine gets wrong:"))
        blocks.append(Bullets(tuple(sentences)))
    else:
        blocks.append(Paragraph(f"At {step} every engine and setting passes every case."))
    kinds = {
        "slide": at["case"] == "slide",
        "incline": at["case"].str.startswith("incline"),
        "rest and touchdown": at["case"].isin(["rest", "touchdown"]),
    }
    for kind, chosen in kinds.items():
        if chosen.any():
            blocks.append(Table(figure_table(at[chosen], FIGURES[kind]), f"Known answers, {kind}, at {step}"))
    blocks.append(Table(band_table(), "The known-answer pass bands and why"))
    if len(steps) > 1:
        blocks.append(Table(over_steps(table), "Known-answer cases passed, per time step"))
    return blocks
