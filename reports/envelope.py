"""Figures and tables of sweep tables (DIR/sweeps/<sweep id>.parquet, experiments.sweeps): the push
envelope, survival against obstacle height and noise level, speed against accuracy. Figures are
matplotlib Figures (object API, Agg, no pyplot state), engines in their report colours."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

from core_controller.controller import ControllerParams
from experiments.sweeps.push import MOMENTS, PAPER_IMPULSE
from experiments.sweeps.record import SWEEPS, read_record
from experiments.sweeps.registry import KINDS
from scenarios.definitions import SCENARIO_OWNED
from scenarios.engine_settings import PREFIX, default_settings
from scenarios.parameters import flatten
from scenarios.style import engine_color_hex

PAPER_DIRECTION = 90.0  # [deg] the paper's push: on the right side, towards +y
LEVELS = {  # level column -> axis label, factor from the table's unit to the axis's
    "obstacle_height": ("box height [cm]", 100.0),
    "noise_scale": ("sensor noise [x the paper's 7 % / 10 %]", 1.0),
    "walk_speed": ("commanded walking speed [m/s]", 1.0),
}


LADDER_COLUMNS = ("engine", "survived", "status", "fell", "fall_time")
REQUIRED: dict[str, tuple[str, ...]] = {  # kind -> the columns its figures and tables read
    "push": ("engine", "direction_deg", "moment", "largest_recovered_impulse", "censored"),
    "obstacle": (*LADDER_COLUMNS, "obstacle_height"),
    "walk-obstacle": (*LADDER_COLUMNS, "obstacle_height"),
    "speed": (*LADDER_COLUMNS, "walk_speed"),
    "noise": (*LADDER_COLUMNS, "noise_scale"),
    "dt": ("engine", "dt", "dt_ms", "status", "fell", "real_time_factor", "com_rms_divergence", "reference_dt"),
    "settings": ("engine", "setting", "flat_duration", "swing_time_mean", "com_z_band", "landing_force_peak", "recovered_impulse", "real_time_factor"),
}


def sweep_tables(out: Path, notes: list[str] | None = None) -> dict[str, list[tuple[str, pd.DataFrame]]]:
    """Every sweep table in DIR/sweeps by kind (push, obstacle, noise, dt), oldest first: kind ->
    [(sweep id, table)]. A kind is told by its sweep id's prefix; an empty table is left out, and
    one that is unreadable or lacks a column its figures read is left out with a note in `notes`."""
    notes = [] if notes is None else notes
    found: dict[str, list[tuple[float, str]]] = {}
    for path in (out / SWEEPS).glob("*.parquet"):
        for kind, sweep in KINDS.items():
            if path.stem.startswith(f"{sweep.prefix}-"):
                found.setdefault(kind, []).append((path.stat().st_mtime, path.stem))
    tables: dict[str, list[tuple[str, pd.DataFrame]]] = {}
    for kind, stems in found.items():
        for _, sweep_id in sorted(stems):
            try:
                table = pd.read_parquet(out / SWEEPS / f"{sweep_id}.parquet")
            except Exception as error:  # truncated or not Parquet: pyarrow raises several kinds
                notes.append(f"{SWEEPS}/{sweep_id}.parquet is unreadable ({type(error).__name__}): not shown.")
                continue
            missing = [c for c in REQUIRED[kind] if c not in table.columns]
            if missing:
                notes.append(f"{SWEEPS}/{sweep_id}.parquet lacks the column(s) {', '.join(missing)} of a {kind} sweep table: not shown.")
            elif not table.empty:
                tables.setdefault(kind, []).append((sweep_id, table))
    return tables


def controller_variant(out: Path, sweep_id: str) -> str:
    """The controller options and engine settings a sweep ran with, as `--set` keys that differ from
    the defaults (the paper's configuration, each engine's own): read from the sweep's record
    (experiments.sweeps.record), or for a sweep without one from its rows in DIR/results.parquet.
    Keys this version does not know (results of an older one) are listed too."""
    try:
        sweep = read_record(out, sweep_id)
    except ValueError:
        sweep = None
    if sweep is not None:
        return _variant(dict(sweep.parameters.get("run", {})).get("controller") or {}, sweep.engines)
    try:
        rows = pd.read_parquet(out / "results.parquet", columns=["sweep_id", "params_json"])
    except (OSError, ValueError, KeyError):
        return "unknown"
    rows = rows[rows["sweep_id"] == sweep_id]
    if rows.empty:
        return "unknown"
    runs = list(map(json.loads, dict.fromkeys(rows["params_json"])))
    return _variant(runs[0].get("controller") or {}, {p.get("engine"): p.get("engine_settings") or {} for p in runs})


def _variant(controller: dict, engines: dict) -> str:
    used = _leaves(controller)
    defaults = _leaves(dataclasses.asdict(ControllerParams()))
    changed = [f"controller.{k}={v}" for k, v in used.items() if defaults.get(k) != v and f"controller.{k}" not in SCENARIO_OWNED]
    for engine, settings in engines.items():
        own = default_settings(engine)
        own = _leaves(dataclasses.asdict(own)) if own is not None else {}
        changed += [f"{PREFIX}{k}={v} ({engine})" for k, v in _leaves(settings).items() if own.get(k) != v]
    return ", ".join(dict.fromkeys(changed)) or "reference (the paper's configuration)"


def _leaves(tree: dict) -> dict[str, str]:
    """Dotted keys to values as `--set` writes them (a JSON list and a dataclass tuple alike)."""
    return {key: ",".join(map(str, value)) if isinstance(value, (list, tuple)) else str(value) for key, value in flatten(tree).items()}


def envelope_comparison(sweeps: list[tuple[str, pd.DataFrame]]) -> pd.DataFrame:
    """Largest recovered impulse per direction (rows) and engine x sweep (columns), each the
    smallest over the moments of the gait the sweep pushed at."""
    columns = []
    for sweep_id, table in sweeps:
        wide = table.pivot_table(index="direction_deg", columns="engine", values="largest_recovered_impulse", aggfunc="min")
        wide.columns = [f"{engine} ({sweep_id})" for engine in wide.columns]
        columns.append(wide)
    out = pd.concat(columns, axis=1).sort_index(axis=1)
    out["paper"] = [PAPER_IMPULSE if np.isclose(d, PAPER_DIRECTION) else np.nan for d in out.index]
    return out.reset_index()


def _moments(table: pd.DataFrame) -> list[str]:
    order = list(MOMENTS.values())
    return sorted(table["moment"].unique(), key=lambda m: order.index(m) if m in order else len(order))


def push_envelope(table: pd.DataFrame, moments: Sequence[str] | None = None) -> Figure:
    """One polar plot per moment of the gait, the engines overlaid: the largest recovered impulse
    against the push direction, seen from above with the robot facing up (0 deg = pushed forward,
    +x; 90 deg = pushed to its left, +y, the paper's push). A hollow ring marks a censored
    direction (recovered at the sweep's cap: at least that much). Dashed: the paper's 4.2 N*s."""
    moments = list(moments) if moments is not None else _moments(table)
    fig = Figure(layout="constrained", figsize=(max(5.5, 4.3 * len(moments)), 5.2))
    limit = max(float(table["largest_recovered_impulse"].max()), PAPER_IMPULSE) * 1.1
    for i, moment in enumerate(moments):
        ax = fig.add_subplot(1, len(moments), i + 1, projection="polar")
        ax.set_theta_zero_location("N")
        for engine, group in table[table["moment"] == moment].groupby("engine", sort=True):
            group = group.sort_values("direction_deg")
            theta = np.radians(group["direction_deg"].to_numpy(float))
            impulse = group["largest_recovered_impulse"].to_numpy(float)
            if len(theta) > 2:  # a closed outline
                theta, impulse = np.append(theta, theta[0]), np.append(impulse, impulse[0])
            color = engine_color_hex(str(engine))
            ax.plot(theta, impulse, color=color, marker="o", ms=4, label=str(engine))
            censored = group[group["censored"].astype(bool)]
            ax.scatter(np.radians(censored["direction_deg"].to_numpy(float)), censored["largest_recovered_impulse"],
                       s=110, facecolors="none", edgecolors=color, linewidths=1.5)
        ring = np.linspace(0, 2 * np.pi, 181)
        ax.plot(ring, np.full_like(ring, PAPER_IMPULSE), "k--", lw=0.9, label=f"paper: {PAPER_IMPULSE:.1f} N*s at {PAPER_DIRECTION:.0f} deg")
        ax.set_ylim(0, limit)
        ax.set_rlabel_position(157.5)  # between the pushed directions
        ax.yaxis.set_major_locator(MaxNLocator(4))
        ax.set_title(f"{moment} swing", fontsize="medium", pad=14)
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels) if len(moments) > 1 else 2, fontsize="small")
    fig.suptitle("largest recovered impulse [N*s]; 0 deg = pushed forward, 90 deg = to the left", fontsize="medium")
    return fig


def envelope_table(table: pd.DataFrame, moment: str | None = None) -> pd.DataFrame:
    """Largest recovered impulse [N*s] per direction (rows) and engine (columns): at `moment`, or
    the smallest over the moments (what the robot survives wherever in the gait it is pushed).
    A censored value is a lower bound (the sweep's cap). `paper` is the paper's 4.2 N*s, at the
    one direction it pushed."""
    rows = table if moment is None else table[table["moment"] == moment]
    out = rows.pivot_table(index="direction_deg", columns="engine", values="largest_recovered_impulse", aggfunc="min")
    out.columns.name = None
    out["paper"] = [PAPER_IMPULSE if np.isclose(d, PAPER_DIRECTION) else np.nan for d in out.index]
    return out.reset_index()


def survival_curve(table: pd.DataFrame, level: str) -> Figure:
    """Obstacle height, noise level or walking speed (`level`: a key of LEVELS) against survival, one
    row per engine (and box place): a filled dot survived, a cross fell (at the time written beside
    it), a ring did not survive without a fall (a speed not kept), a dashed ring and "?" a level whose
    disturbance did not happen (a box never placed or reached: neither survived nor fallen), grey a
    run that failed; levels above the first not survived were not run."""
    label, scale = LEVELS[level]
    ladders = _ladders(table)
    fig = Figure(layout="constrained", figsize=(7.5, 1.0 + 0.7 * len(ladders)))
    ax = fig.subplots()
    for row, ((engine, _), runs) in enumerate(ladders):
        runs = runs.sort_values(level)
        x = runs[level].to_numpy(float) * scale
        color = engine_color_hex(engine)
        ok = (runs["survived"] == True).to_numpy()  # noqa: E712 (None where the disturbance did not happen)
        crashed = (runs["status"] != "ok").to_numpy()
        absent = ~crashed & runs["survived"].isna().to_numpy()
        fell = ~ok & ~crashed & ~absent & (runs["fell"] == True).to_numpy()  # noqa: E712 (None for a crashed run)
        missed = ~ok & ~crashed & ~absent & ~fell
        if ok.any():
            ax.plot([x[0], x[ok].max()], [row, row], color=color, lw=2, alpha=0.5)
        ax.scatter(x[ok], np.full(ok.sum(), row), color=color, s=40, zorder=3)
        ax.scatter(x[fell], np.full(fell.sum(), row), color=color, marker="x", s=70, zorder=3)
        ax.scatter(x[missed], np.full(missed.sum(), row), facecolors="none", edgecolors=color, s=60, zorder=3)
        ax.scatter(x[crashed], np.full(crashed.sum(), row), color="0.6", marker="s", s=40, zorder=3)
        ax.scatter(x[absent], np.full(absent.sum(), row), facecolors="none", edgecolors=color, linestyles="dashed", s=60, zorder=3)
        for xi in x[absent]:
            ax.annotate("? did not happen", (xi, row), textcoords="offset points", xytext=(6, -10), fontsize="small")
        for xi, t in zip(x[fell], runs["fall_time"].to_numpy()[fell]):
            ax.annotate(f"fell at {float(t):.1f} s", (xi, row), textcoords="offset points", xytext=(6, 6), fontsize="small")
    names = [engine if offset is None else f"{engine}, box {100 * offset:+g} cm" for engine, offset in (name for name, _ in ladders)]
    ax.set(yticks=range(len(ladders)), yticklabels=names, xlabel=label, ylim=(-0.6, len(ladders) - 0.4))
    ax.set_title(f"survival until the first fall: {label}", fontsize="medium")
    ax.grid(alpha=0.3, axis="x")
    return fig


def box_places(table: pd.DataFrame) -> int:
    """How many box places a ladder table tried (1: one, or a ladder of no box)."""
    return int(table["obstacle_offset"].nunique()) if "obstacle_offset" in table else 1


def _ladders(table: pd.DataFrame) -> list[tuple[tuple[str, float | None], pd.DataFrame]]:
    """The table's ladders, by engine and, when it tried several, box position (offset None: one place)."""
    if box_places(table) < 2:
        return [((str(engine), None), runs) for engine, runs in table.groupby("engine", sort=True)]
    return [((str(engine), float(offset)), runs) for (engine, offset), runs in table.groupby(["engine", "obstacle_offset"], sort=True)]


def survival_limits(table: pd.DataFrame, level: str) -> pd.DataFrame:
    """Per engine: the highest level survived and the first level not survived (None: none failed),
    and the first whose disturbance did not happen (neither: a box never placed or reached). With
    several box positions, a level counts as survived where it was at every position, and the
    highest survived at any one of them and the positions tried are given beside it."""
    rows = []
    for engine, runs in table.groupby("engine", sort=True):
        survived = runs["survived"] == True  # noqa: E712 (None where the disturbance did not happen)
        failed = runs["survived"] == False  # noqa: E712
        absent = runs["survived"].isna()
        positions = box_places(runs)
        # a level survived at every position; level 0 (no box) is one run, whatever the box's place
        everywhere = [h for h, at in runs.groupby(level) if (at["survived"] == True).all() and (len(at) == positions or h == 0)]  # noqa: E712
        row = {"engine": engine, f"highest_{level}_survived": max(everywhere) if everywhere else None,
               f"first_{level}_failed": runs[failed][level].min() if failed.any() else None}
        if absent.any():
            row[f"first_{level}_not_happened"] = runs[absent][level].min()
        if positions > 1:
            row[f"highest_{level}_survived_somewhere"] = runs[survived][level].max() if survived.any() else None
            row["box_positions"] = positions
        rows.append(row)
    return pd.DataFrame(rows)


def speed_accuracy(table: pd.DataFrame) -> Figure:
    """Left: real-time factor against the time step. Right: CoM divergence from the finest step
    (RMS over the run) against real-time factor, each point labelled with its step; a cross is a
    run that fell, a ring a step longer than the control period, where the controller ran at the
    step's rate. The reference run itself (divergence 0) is left off the log axis."""
    fig = Figure(layout="constrained", figsize=(11, 4.2))
    speed, accuracy = fig.subplots(1, 2)
    for engine, runs in table[table["status"] == "ok"].groupby("engine", sort=True):
        runs = runs.sort_values("dt")
        color = engine_color_hex(str(engine))
        fell = runs["fell"].astype(bool).to_numpy()
        speed.plot(runs["dt_ms"], runs["real_time_factor"], color=color, marker="o", label=str(engine))
        compared = runs[runs["dt"] > runs["reference_dt"]]
        accuracy.plot(compared["real_time_factor"], compared["com_rms_divergence"], color=color, marker="o", label=str(engine))
        falls = compared[compared["fell"].astype(bool)]
        accuracy.scatter(falls["real_time_factor"], falls["com_rms_divergence"], color=color, marker="x", s=90, zorder=3)
        speed.scatter(runs["dt_ms"][fell], runs["real_time_factor"][fell], color=color, marker="x", s=90, zorder=3)
        slow = runs[runs["controller_at_step_rate"].astype(bool)] if "controller_at_step_rate" in runs else runs.iloc[:0]
        ring = dict(facecolors="none", edgecolors=color, marker="o", s=160, zorder=3)
        speed.scatter(slow["dt_ms"], slow["real_time_factor"], **ring)
        slow = slow[slow["dt"] > slow["reference_dt"]]
        accuracy.scatter(slow["real_time_factor"], slow["com_rms_divergence"], **ring)
        for _, r in compared.iterrows():
            accuracy.annotate(f"{r['dt_ms']:g} ms", (r["real_time_factor"], r["com_rms_divergence"]),
                              textcoords="offset points", xytext=(4, 4), fontsize="x-small", color=color)
    speed.set(xscale="log", yscale="log", xlabel="time step [ms]", ylabel="real-time factor", title="speed")
    speed.set_xticks(sorted(table["dt_ms"].unique()))
    reference = table["reference_dt"].dropna()
    note = f" from the {1e3 * reference.min():g} ms run" if len(reference) else ""
    accuracy.set(xscale="log", yscale="log", xlabel="real-time factor", ylabel=f"CoM RMS divergence{note} [m]", title="speed against accuracy")
    for ax in (speed, accuracy):
        for axis in (ax.xaxis, ax.yaxis):  # plain numbers at 1, 2, 5 x 10^n
            if axis is not speed.xaxis:
                axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
            axis.set_minor_formatter(NullFormatter())
        ax.grid(alpha=0.3, which="both")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="small")
    return fig


__all__ = [
    "REQUIRED", "sweep_tables", "controller_variant", "envelope_comparison", "push_envelope", "envelope_table",
    "survival_curve", "survival_limits", "speed_accuracy",
]
