"""Rows for the results table's tests, in a module of their own: the writer processes that
tests/test_results.py spawns import this module, and with it only scenarios.results."""

from __future__ import annotations

from pathlib import Path

from scenarios.results import append_results


def row(name: str, status: str = "ok") -> dict[str, object]:
    return {
        "run": name,
        "status": status,
        "error": None if status == "ok" else "boom",
        "engine": "mujoco",
        "scenario": "flat",
        "params": {},
    }


def append_many(out: Path, start: int) -> None:
    """Ten rows, one write each."""
    for i in range(start, start + 10):
        append_results(out, [row(f"run{i:03d}")])
