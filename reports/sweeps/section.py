"""The sweep tables of a results folder (DIR/sweeps/<sweep id>.parquet, experiments.sweeps) and the
report's section of them: one section per sweep kind, registered by the module that draws it,
which names the table columns its blocks read and the figures `compare` sets side by side."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from experiments.sweeps.record import SWEEPS
from experiments.sweeps.registry import KINDS, Registry
from scenarios.files import read_table

from ..document import Block, Heading
from ..plots import PlotParams
from .throughput import throughput_blocks

Sweeps = list[tuple[str, pd.DataFrame]]  # (sweep id, table) of one kind, oldest first
Figures = dict[tuple[str, str], object]  # (engine, figure) -> value


@dataclass(frozen=True)
class Section:
    name: str  # the sweep kind it shows (experiments.sweeps.registry.KINDS)
    order: int  # its place among the report's sweep sections
    columns: tuple[str, ...]  # of the kind's table, that its blocks read: a table lacking one is not shown
    blocks: Callable[[Path, Sweeps, PlotParams], list[Block]]  # figures and tables of every sweep of the kind
    figures: Callable[[pd.DataFrame], Figures] | None = None  # of one table, for `compare`; None: it compares none


SECTIONS: Registry[Section] = Registry(__name__.rpartition(".")[0])


def sweep_tables(out: Path, notes: list[str] | None = None) -> dict[str, Sweeps]:
    """Every sweep table in DIR/sweeps by kind, oldest first: kind -> [(sweep id, table)]. A kind is
    told by its sweep id's prefix; an empty table is left out, and one that is unreadable or lacks a
    column its section reads is left out with a note in `notes`."""
    notes = [] if notes is None else notes
    found: dict[str, list[tuple[float, str]]] = {}
    for path in (out / SWEEPS).glob("*.parquet"):
        for kind, sweep in KINDS.items():
            if path.stem.startswith(f"{sweep.prefix}-"):
                found.setdefault(kind, []).append((path.stat().st_mtime, path.stem))
    tables: dict[str, Sweeps] = {}
    for kind, stems in found.items():
        for _, sweep_id in sorted(stems):
            try:
                table = read_table(out / SWEEPS / f"{sweep_id}.parquet")
            except Exception as error:  # truncated or not Parquet: pyarrow raises several kinds
                notes.append(f"{SWEEPS}/{sweep_id}.parquet is unreadable ({type(error).__name__}): not shown.")
                continue
            section = SECTIONS.get(kind)
            missing = [c for c in (section.columns if section else ()) if c not in table.columns]
            if missing:
                notes.append(f"{SWEEPS}/{sweep_id}.parquet lacks the column(s) {', '.join(missing)} of a {kind} sweep table: not shown.")
            elif not table.empty:
                tables.setdefault(kind, []).append((sweep_id, table))
    return tables


def sweep_blocks(out: Path, params: PlotParams, notes: list[str] | None = None) -> list[Block]:
    """The sweeps in DIR/sweeps (`wbos-bench sweep`): each kind's figures and tables, in the
    sections' order, then how fast each sweep ran; a sweep table the report cannot show is a
    sentence in `notes`."""
    sweeps = sweep_tables(out, notes)
    if not sweeps:
        return []
    blocks: list[Block] = [Heading("Sweeps: where the controller stops coping")]
    for kind, section in SECTIONS.items():
        if kind in sweeps:
            blocks += section.blocks(out, sweeps[kind], params)
    return blocks + throughput_blocks(out, notes if notes is not None else [])


def sweep_figures(out: Path) -> dict[tuple[str, str, str], object]:
    """(sweep id, engine, figure) -> value: the figures each kind's section gives `compare`."""
    figures: dict[tuple[str, str, str], object] = {}
    for kind, sweeps in sweep_tables(out).items():
        section = SECTIONS.get(kind)
        if section is None or section.figures is None:
            continue
        for sweep_id, table in sweeps:
            for (engine, figure), value in section.figures(table).items():
                figures[(sweep_id, engine, figure)] = value
    return figures


__all__ = ["SECTIONS", "Section", "sweep_blocks", "sweep_figures", "sweep_tables"]
