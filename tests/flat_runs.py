"""The tests' short quiet `wbos-bench run` of MuJoCo's flat scenario, through the command line."""

from __future__ import annotations

from pathlib import Path

from commands.cli import main


def run_flat(out: Path, *args: str) -> int:
    """`wbos-bench run` of MuJoCo's flat scenario into `out`, `args` after; its exit code."""
    return main(["run", "--no-progress", "--engine", "mujoco", "--scenario", "flat", "--out", str(out), *args])
