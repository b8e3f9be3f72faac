"""Versions and machine: the packages, each engine's version and settings and the machine, as the
runs recorded them in the results table (a run's folder may be gone); one value where every run
agrees, else each value with the runs that have it."""

from __future__ import annotations

from collections.abc import Mapping

import pandas as pd

from .. import paper
from ..document import NA, Block, Heading, Paragraph, fmt
from ..folder import ResultsFolder
from ..plots import PlotParams
from .runs import ordered_rows, runs_or_why_none


def _distinct(values: Mapping[str, object]) -> str:
    """One value if every run agrees, else each value with the runs that have it."""
    groups: dict[str, list[str]] = {}
    for run, value in values.items():
        groups.setdefault(fmt(value, "{}"), []).append(run)
    if len(groups) == 1:
        return next(iter(groups))
    return "; ".join(f"{value} ({', '.join(runs)})" for value, runs in groups.items())


def blocks(folder: ResultsFolder, params: PlotParams) -> list[Block]:
    rows = {str(r.get("run")): r for r in ordered_rows(folder)}
    packages = sorted({c for r in rows.values() for c in r if c.startswith("version_")})
    versions = pd.DataFrame(
        [{"package": c.removeprefix("version_"), "version": _distinct({n: r.get(c) for n, r in rows.items()})} for c in packages],
        columns=["package", "version"],
    )
    engines: dict[str, dict[str, object]] = {e: {} for e in folder.engines()}
    for name, r in rows.items():
        if r.get("status") == "ok":
            engines.setdefault(str(r.get("engine")), {})[name] = f"{r.get('engine_version')} {r.get('engine_settings_json')}"
    engine_table = pd.DataFrame(
        [{"engine": e, "version and settings": _distinct(v)} for e, v in engines.items() if v], columns=["engine", "version and settings"]
    )
    machines = {
        n: str(r["machine"])
        + (f", {r['cpu_cores']:.0f} cores, {r['os']}" if paper.number(r, "cpu_cores") and isinstance(r.get("os"), str) else "")
        for n, r in rows.items()
        if isinstance(r.get("machine"), str)
    }
    return [
        Heading("Versions and machine"),
        runs_or_why_none(folder, versions, "Packages, as each run recorded them"),
        runs_or_why_none(folder, engine_table, "Engines: version and solver settings"),
        Paragraph(f"Machine: {_distinct(machines) if machines else NA}."),
    ]
