"""Many runs: each in its own process (one per core, scenarios.executors), each written atomically
as it finishes; a run that crashes, or whose engine package is missing, becomes a failed row and
the rest go on. Interrupted, a matrix loses only the runs in flight: every run that ended has its
folder and its row."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from tqdm import tqdm

from backends import backend_class
from reports.blueprint import write_blueprint
from reports.recording import write_recording

from .engine_log import LOG_FILES, engine_log
from .files import temporary_name
from .results import append_results, write_run
from .runner import RunConfig, failed_summary, simulate


def execute(config: RunConfig, out: Path, progress: bool) -> dict[str, object]:
    """Simulate one run and write its folder (with its Rerun recording and the engine's log);
    never raises for a failure of the run itself."""
    runs = out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    log = temporary_name(runs / config.name)  # moved into the folder once the run has one
    try:
        with engine_log(config.engine, log):
            try:
                backend_class(config.engine)
                result = simulate(config, progress=progress)
                summary, timeseries = result.summary, result.timeseries
            except Exception as error:  # EngineUnavailable included: that engine's row says which package
                summary, timeseries = failed_summary(config, error), None

        def extras(folder: Path) -> None:
            if log.exists():
                os.replace(log, folder / LOG_FILES[config.engine])
            if timeseries is not None and config.recording:
                record(summary, timeseries, config, folder)

        if write_run(out, summary, timeseries, extras) is None:
            print(f"{config.name}: {summary['error']}; the complete earlier run of these parameters is kept", file=sys.stderr)
    finally:
        log.unlink(missing_ok=True)
    return summary


def record(summary: dict[str, object], timeseries, config: RunConfig, folder: Path) -> None:
    """The run's Rerun recording and layout; a recording that fails is said, not hidden, and the run stands."""
    try:
        seconds = write_recording(folder / "recording.rrd", summary, timeseries, config.robot)
        write_blueprint(folder / "blueprint.rbl", config.scenario.name)
    except Exception as error:
        summary["recording_error"] = f"{type(error).__name__}: {error}"
        print(f"{config.name}: no recording: {summary['recording_error']}", file=sys.stderr)
        return
    summary["recording_seconds"] = seconds
    summary["recording_share"] = seconds / float(summary["wall_time"])


def run_matrix(configs: list[RunConfig], out: Path, workers: int | None = None, progress: bool = True) -> list[dict[str, object]]:
    """Run every config; results.{parquet,csv} gain each row as soon as its run ends. With one
    worker the runs go one after another in this process, each with its own progress bar."""
    workers = max(1, min(len(configs), workers or os.cpu_count() or 1))
    summaries: list[dict[str, object]] = []
    if workers == 1:
        for config in tqdm(configs, desc="runs", unit="run", disable=not progress or len(configs) == 1):
            summaries.append(execute(config, out, progress=progress))
            append_results(out, summaries[-1:])
        return summaries
    from .executors import LocalExecutor  # which itself runs execute() from here

    with LocalExecutor(out, workers) as pool, tqdm(total=len(configs), desc="runs", unit="run", disable=not progress) as bar:
        for config in sorted(configs, key=lambda c: -c.scenario.duration):  # longest first packs the cores best
            pool.submit(config)
        for config, summary in pool.completed():
            summaries.append(summary)
            append_results(out, [summary])
            bar.set_postfix_str(f"{config.name}: {_outcome(summary)}")
            bar.update()
    return summaries


def _outcome(summary: dict[str, object]) -> str:
    if summary["status"] != "ok":
        return "failed"
    return f"fell at {summary['fall_time']:.2f} s" if summary["fell"] else f"{summary['steps']} steps"
