"""`python -m commands.record [RUN_FOLDER ...] [--compare DIR]`: (re)write run folders' recordings,
then overlay the engines of each scenario in DIR/compare/ (reports.recordings)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from reports.recordings import record_run_folder, write_comparisons
from scenarios.results import read_summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m commands.record", description="Write the Rerun recordings of run folders.")
    parser.add_argument("folders", nargs="*", type=Path, help="run folders to (re)record, e.g. out/runs/mujoco__flat")
    parser.add_argument("--compare", type=Path, metavar="DIR", help="then merge DIR/runs/*/recording.rrd per scenario into DIR/compare/")
    args = parser.parse_args(argv)
    for folder in args.folders:
        if not (folder / "timeseries.parquet").exists() or read_summary(folder) is None:
            print(f"{folder}: no timeseries.parquet or no readable summary.json (a failed run?), skipped")
            continue
        seconds = record_run_folder(folder)
        print(f"{folder / 'recording.rrd'}: {seconds:.2f} s, {(folder / 'recording.rrd').stat().st_size / 1e6:.1f} MB")
    if args.compare:
        for path in write_comparisons(args.compare):
            print(f"{path}: {path.stat().st_size / 1e6:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
