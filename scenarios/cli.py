"""`wbos-bench` command line."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from backends import ENGINES, EngineUnavailable, backend_class
from core_controller.robot import BipedDescription

from .definitions import SCENARIOS, get_scenario
from .matrix import execute, run_matrix
from .results import OutputNotWritable, append_results, check_writable
from .runner import RunConfig


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def _positive_int(text: str) -> int:
    value = _non_negative_int(text)
    if value == 0:
        raise argparse.ArgumentTypeError("must be > 0")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="wbos-bench", description="WBOS passive-foot biped across physics engines.")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run a scenario on an engine")
    run.add_argument("--engine", required=True, choices=[*sorted(ENGINES), "all"], help="an engine, or all of them")
    run.add_argument("--scenario", required=True, choices=sorted(SCENARIOS))
    run.add_argument("--duration", type=_positive_float, help="simulated seconds (default: the scenario's)")
    run.add_argument("--seed", type=_non_negative_int, default=0)
    run.add_argument("--dt", type=_positive_float, default=0.001, help="engine time step [s]")
    run.add_argument("--out", type=Path, default=Path("out"), help="results folder")
    run.add_argument("--workers", type=_positive_int, help="parallel runs (default: one per core)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    validate = commands.add_parser("validate", help="cross-engine validation: model agreement, open-loop divergence, closed loop")
    validate.add_argument("--engine", default="all", choices=[*sorted(ENGINES), "all"])
    validate.add_argument("--out", type=Path, default=Path("out"), help="results folder (writes DIR/validation/)")
    validate.add_argument("--duration", type=_positive_float, default=20.0, help="closed-loop flat run per engine [s]")
    validate.add_argument("--configurations", type=_positive_int, default=10, help="random configurations for model agreement")
    validate.add_argument("--seed", type=_non_negative_int, default=0)
    return parser


FIGURES = (
    ("fell", "{}"), ("fall_time", "{}"), ("steps", "{}"), ("step_frequency", "{:.3f} Hz"),
    ("swing_time_mean", "{:.4f} s"), ("swing_time_std", "{:.4f} s"),
    ("com_z_min", "{:.5f} m"), ("com_z_max", "{:.5f} m"), ("com_z_band", "{:.5f} m"),
    ("com_xy_max_excursion", "{:.3f} m"), ("grf_model_pulling_fraction", "{:.4f}"),
    ("tick_us_median", "{:.1f} us"), ("tick_us_p99", "{:.1f} us"), ("real_time_factor", "{:.2f}"),
    ("wall_time", "{:.1f} s"),
)


def print_summary(summary: dict[str, object]) -> None:
    print(f"{summary['run']}: {summary['status']}" + (f" ({summary['error']})" if summary.get("error") else ""))
    for key, fmt in FIGURES:
        if key in summary and summary[key] is not None:
            print(f"  {key:28s} {fmt.format(summary[key])}")


def command_run(args: argparse.Namespace) -> int:
    scenario = get_scenario(args.scenario)
    if args.duration is not None:
        scenario = dataclasses.replace(scenario, duration=args.duration)
    engines = sorted(ENGINES) if args.engine == "all" else [args.engine]
    configs = [RunConfig(engine=e, scenario=scenario, seed=args.seed, dt=args.dt) for e in engines]
    if args.engine != "all":
        backend_class(args.engine)  # a missing engine package fails here, before anything is written
    check_writable(args.out)
    if len(configs) == 1:
        summaries = [execute(configs[0], args.out, progress=not args.no_progress)]
        append_results(args.out, summaries)
    else:
        summaries = run_matrix(configs, args.out, args.workers)
    for summary in summaries:
        print_summary(summary)
    print(f"results in {args.out / 'results.csv'}")
    return 0 if all(s["status"] == "ok" for s in summaries) else 1


def command_validate(args: argparse.Namespace) -> int:
    from reports.validation import ValidationParams, validate
    from reports.tables import write_table

    engines = sorted(ENGINES) if args.engine == "all" else [args.engine]
    if args.engine != "all":
        backend_class(args.engine)
    target = args.out / "validation"
    check_writable(target)
    params = ValidationParams(configurations=args.configurations, seed=args.seed, closed_loop_duration=args.duration)
    tables = validate(engines, BipedDescription(), params)
    for name, table in tables.items():
        write_table(table, target / name)
        print(f"\n{name}\n{table.to_string(index=False)}")
    print(f"\nwritten to {target}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return {"run": command_run, "validate": command_validate}[args.command](args)
    except (ValueError, EngineUnavailable, OutputNotWritable) as error:
        print(f"wbos-bench: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
