"""`wbos-bench run`: a matrix of runs, robots x engines x scenarios x control laws x seeds (experiments.matrix),
each printed as it ends."""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path

import rerun as rr

from backends import resolve_engines
from core_controller.robots import robot_class
from experiments.matrix import run_matrix
from scenarios import live
from scenarios.assignments import check_robot_keys, parse_assignments, run_configs
from scenarios.config import RunConfig
from scenarios.definitions import get_scenario
from scenarios.limits import check_run
from scenarios.results import complete_summary, failed_at
from scenarios.timeseries import TIMING_COLUMNS

from . import arguments
from .command import Command
from .live_target import check_target, live_target, stop


def add_arguments(run: argparse.ArgumentParser) -> None:
    run.add_argument("--engine", required=True, type=arguments.engines, metavar="ENGINES", help="an engine, a list (mujoco,dart) or all")
    run.add_argument(
        "--scenario", required=True, type=arguments.scenarios, metavar="SCENARIOS", help="a scenario, a list (flat,push) or all"
    )
    run.add_argument(
        "--controller",
        type=arguments.laws,
        metavar="LAWS",
        help="control laws, one run per law: wbos, tsid, a list (wbos,tsid) or all (none: controller.law, wbos unless set)",
    )
    arguments.add_robots(run, "each with its controller profile and scaled scenarios")
    run.add_argument("--duration", type=arguments.positive_float, help="simulated seconds (none: the scenario's)")
    run.add_argument(
        "--seed",
        type=arguments.seeds,
        default=[0],
        metavar="SEEDS",
        help=f"random seed of the sensor noise: one (3), a list (0,3,7) or a range (0-9); one run per seed, at most {arguments.MAX_SEEDS}",
    )
    run.add_argument("--dt", type=arguments.positive_float, default=0.001, help="engine time step [s]")
    run.add_argument("--out", type=arguments.out_folder, default=Path("out"), help="results folder")
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="assignments",
        help="override a parameter (repeatable): a scenario key (push.force=3000, obstacle.height=0.05), "
        "controller.KEY, robot.KEY or engine.KEY (an engine's own setting); `wbos-bench scenarios` lists them. A disturbance's "
        "key turns it on in a scenario without it; with several scenarios it sets it only in the scenarios that have it, and with "
        "several engines an engine.KEY sets it only in the engines that have it",
    )
    run.add_argument("--workers", type=arguments.positive_int, help="parallel runs (none: one per core)")
    run.add_argument(
        "--resume",
        action="store_true",
        help="skip runs whose folders are complete with the same parameters, "
        "and add the rows of complete folders that have none (rebuilding an unreadable results table)",
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bars")
    live.add_arguments(
        run.add_argument_group(
            "live view", "stream each run to Rerun while it runs (Rerun's own flags); with none of them nothing is streamed or spawned"
        )
    )


FIGURES = (
    ("disturbance_missed", "{}"),
    ("invalid_reasons", "{}"),  # what did not happen as asked, and why a figure is not to be trusted
    ("fell", "{}"),
    ("fall_time", "{}"),
    ("steps", "{}"),
    ("step_frequency", "{:.3f} Hz"),
    ("swing_time_mean", "{:.4f} s"),
    ("swing_time_std", "{:.4f} s"),
    ("com_z_min", "{:.5f} m"),
    ("com_z_max", "{:.5f} m"),
    ("com_z_band", "{:.5f} m"),
    ("com_xy_max_excursion", "{:.3f} m"),
    ("grf_model_pulling_fraction", "{:.4f}"),
    ("grf_model_outside_cone_fraction", "{:.4f}"),
    ("push_impulse_applied", "{:.3f} N*s"),
    ("momentum_change_along_push", "{:.3f} N*s"),
    ("push_peak_excursion", "{:.3f} m"),
    ("push_peak_velocity", "{:.3f} m/s"),
    ("steps_to_recover", "{}"),
    ("recovered", "{}"),
    ("obstacle_placed_at", "{:.3f} s"),
    ("obstacle_touchdowns", "{}"),
    ("swing_time_on_obstacle_mean", "{:.4f} s"),
    ("swing_time_off_obstacle_mean", "{:.4f} s"),
    ("slip_distance", "{:.4f} m"),
    ("slip_per_step_mean", "{:.5f} m"),
    ("noise_position_amplitude", "{:.4f} rad"),
    ("noise_velocity_amplitude", "{:.4f} rad/s"),
    ("control_rate", "{:g} Hz"),
    *((f"{column}_{stat}", "{:.1f} us") for column in TIMING_COLUMNS for stat in ("median", "p99")),
    ("real_time_factor", "{:.2f}"),
    ("wall_time", "{:.1f} s"),
    ("recording_seconds", "{:.2f} s"),
    ("recording_share", "{:.1%} of the run's wall time"),
    ("live_seconds", "{:.2f} s"),
    ("live_share", "{:.1%} of the run's wall time"),
)


def print_summary(summary: dict[str, object]) -> None:
    print(f"{summary['run']}: {summary['status']}{failed_at(summary)}" + (f" ({summary['error']})" if summary.get("error") else ""))
    for key, fmt in FIGURES:
        if key in summary and summary[key] is not None:
            print(f"  {key:28s} {fmt.format(summary[key])}")


def make_configs(args: argparse.Namespace) -> list[RunConfig]:
    """Every run asked for, each checked (scenarios.limits) before anything runs or is written."""
    groups = parse_assignments(args.assignments)
    if args.controller and "law" in groups["controller"]:
        raise ValueError("--controller and --set controller.law both choose the control law: give one of them")
    engines = resolve_engines(args.engine, skip_missing=False)  # a run of a missing engine is a failed row
    check_robot_keys(args.robot, groups)
    configs = []
    for robot in args.robot:
        scenarios = [get_scenario(name, robot_class(robot)) for name in args.scenario]
        configs += run_configs(
            engines,
            scenarios,
            groups,
            laws=args.controller,
            seeds=args.seed,
            dt=args.dt,
            duration=args.duration,
            robot=robot,
            every_robot=len(args.robot) > 1,
        )
    for config in configs:
        check_run(config)
    return configs


def run(args: argparse.Namespace) -> int:
    configs = make_configs(args)
    check_target(args, len(configs))
    arguments.prepare_output(args.out, args.resume)
    if args.resume:
        done = [c for c in configs if complete_summary(args.out, c) is not None]
        if done:
            print(f"resuming: {len(done)} complete run(s) kept: {', '.join(c.name for c in done)}")
        configs = [c for c in configs if c not in done]
    with contextlib.redirect_stdout(sys.stderr) if args.stdout else contextlib.nullcontext():  # stdout carries the stream
        target, server, viewer = live_target(args)
        try:
            workers = 1 if target is not None and (target.stdout or target.save) else args.workers  # one writer: this process
            started = time.perf_counter()
            summaries = run_matrix(configs, args.out, workers, progress=not args.no_progress, live=target) if configs else []
            for summary in summaries:
                print_summary(summary)
            print(f"{len(summaries)} run(s) in {time.perf_counter() - started:.1f} s wall; results in {args.out / 'results.csv'}")
            if server is not None:
                rr.script_teardown(args)  # serves until Ctrl-C, as Rerun's scripts do
        finally:
            stop(viewer)
    return 0 if all(s["status"] == "ok" for s in summaries) else 1


COMMAND = Command(
    "run",
    "run a scenario on an engine",
    add_arguments,
    run,
    stopped="the runs that ended are kept, with their rows; the same command with --resume runs the rest",
)
