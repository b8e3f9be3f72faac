"""The settings sweep's section (`wbos-bench sweep settings`): per figure, how far apart the engines
are at their defaults beside how far one engine's own settings move it, so that a reader sees
which differences the engines own and which their knobs."""

from __future__ import annotations

import math
from pathlib import Path
from typing import SupportsFloat, cast

import pandas as pd

from experiments.sweeps.settings import DEFAULT_SETTING

from .. import plots
from ..document import Block, Table, fmt
from .section import Section, Sweeps, named

# figure column -> (label, unit, scale to the unit)
FIGURES = {
    "swing_time_mean": ("swing time, flat", "s", 1.0),
    "com_z_band": ("z_CoM band, flat", "mm", 1000.0),
    "landing_force_peak": ("landing-force peak, flat", "N", 1.0),
    "recovered_impulse": ("recovered impulse, mid swing, the smaller of left and right", "N*s", 1.0),
    "real_time_factor": ("real-time factor, flat", "", 1.0),
}


def _number(value: object) -> float | None:
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else float(cast(SupportsFloat, value))


def _range(values: dict[str, float], scale: float) -> str:
    if not values:
        return "n/a"
    low, high = min(values, key=values.__getitem__), max(values, key=values.__getitem__)
    return f"{scale * values[low]:.4g} ({low}) .. {scale * values[high]:.4g} ({high}): {scale * (values[high] - values[low]):.3g}"


def spread_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per figure: the range across engines at their defaults, and per engine the range across its
    settings (its defaults included), each with who is at either end and the spread."""
    engines = list(dict.fromkeys(table["engine"]))
    records = []
    for column, (label, unit, scale) in FIGURES.items():
        record = {"figure": f"{label} [{unit}]" if unit else label}
        defaults = {r["engine"]: _number(r[column]) for _, r in table[table["setting"] == DEFAULT_SETTING].iterrows()}
        record["across engines, at defaults"] = _range({k: v for k, v in defaults.items() if v is not None}, scale)
        for engine in engines:
            rows = table[table["engine"] == engine]
            values = {r["setting"]: _number(r[column]) for _, r in rows.iterrows()}
            record[f"{engine}, across its settings"] = _range({k: v for k, v in values.items() if v is not None}, scale)
        records.append(record)
    return pd.DataFrame(records)


PHYSICAL = tuple(f for f in FIGURES if f != "real_time_factor")  # a real-time factor moves with the machine's load too


def largest_moves(table: pd.DataFrame, count: int = 3) -> pd.DataFrame:
    """The settings that move a figure of the physics (PHYSICAL) most from their engine's default, by relative change."""
    moves = []
    for engine, rows in table.groupby("engine", sort=False):
        base = rows[rows["setting"] == DEFAULT_SETTING]
        if base.empty:
            continue
        for column in PHYSICAL:
            label, unit, scale = FIGURES[column]
            default = _number(base[column].iloc[0])
            for _, row in rows[rows["setting"] != DEFAULT_SETTING].iterrows():
                value = _number(row[column])
                if default and value is not None:
                    moves.append(
                        {
                            "engine": engine,
                            "setting": row["setting"],
                            "figure": label,
                            "default": f"{scale * default:.4g} {unit}".strip(),
                            "changed": f"{scale * value:.4g} {unit}".strip(),
                            "change": (value - default) / abs(default),
                        }
                    )
    frame = pd.DataFrame(moves, columns=["engine", "setting", "figure", "default", "changed", "change"])
    frame = frame.reindex(frame["change"].abs().sort_values(ascending=False).index).head(count)
    return frame.assign(change=frame["change"].map("{:+.0%}".format))


def rows_table(table: pd.DataFrame) -> pd.DataFrame:
    """One row per engine and setting, the figures in their units and the outcomes."""
    columns = {
        "engine": "engine",
        "setting": "setting",
        "flat_fell": "flat fell",
        "swing_time_mean": "swing [s]",
        "com_z_band": "z band [mm]",
        "landing_force_peak": "landing peak [N]",
        "real_time_factor": "real-time factor",
        "push_fell": "push fell",
        "push_recovered": "push recovered",
        "recovered_impulse_dir90": "envelope 90 deg [N*s]",
        "recovered_impulse_dir270": "envelope 270 deg [N*s]",
        "envelope_censored": "censored",
        "flat_duration": "flat run [s]",
    }
    shown = table[[c for c in columns if c in table]].rename(columns=columns)
    if "z band [mm]" in shown:
        shown["z band [mm]"] = 1000 * shown["z band [mm]"]
    shown = shown.astype(object)
    for status, outcome in (("flat_status", "flat fell"), ("push_status", "push fell")):
        if status in table:
            shown.loc[table[status] != "ok", outcome] = "failed: the run ended on an error"
    return shown


def settings_blocks(out: Path, sweeps: Sweeps, params: plots.PlotParams) -> list[Block]:
    blocks: list[Block] = []
    for sweep_id, table in sweeps:
        flat = ", ".join(f"{d:g}" for d in sorted(set(table["flat_duration"])))
        blocks += [
            Table(
                spread_table(table),
                f"{named(sweep_id, table)}: per figure, the engines' spread at their defaults beside each engine's spread "
                "over its own settings "
                f"(one changed at a time; flat runs of {flat} s, push as the push sweep's, envelope at mid swing, 90 and 270 deg): "
                "low (who) .. high (who): spread",
            ),
            Table(
                largest_moves(table).map(fmt),
                f"{named(sweep_id, table)}: the settings that move a figure most from their engine's default "
                "(the real-time factor left out: it moves with the machine's load)",
            ),
            Table(rows_table(table).map(fmt), f"{named(sweep_id, table)}: every engine and setting"),
        ]
    return blocks


SECTION = Section(
    "settings",
    (
        "engine",
        "setting",
        "flat_duration",
        "swing_time_mean",
        "com_z_band",
        "landing_force_peak",
        "recovered_impulse",
        "real_time_factor",
    ),
    settings_blocks,
)
