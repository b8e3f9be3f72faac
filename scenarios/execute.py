"""One run into its folder: simulate, then write the summary, time series, Rerun recording and
the engine's log atomically (scenarios.results); the unit that a matrix or a sweep hands to a worker."""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

from backends import backend_class

from .blueprint import write_blueprint
from .config import RunConfig
from .engine_log import LOG_FILES, engine_log
from .files import OutputNotWritable, temporary_name, writing
from .recording import write_recording
from .results import write_run
from .runner import failed_summary, simulate


def execute(config: RunConfig, out: Path, progress: bool) -> dict[str, object]:
    """Simulate one run and write its folder (with its Rerun recording and the engine's log);
    never raises for a failure of the run itself, only OutputNotWritable for the output's."""
    runs = out / "runs"
    with writing(runs):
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

        try:
            written = write_run(out, summary, timeseries, extras)
        except OutputNotWritable as error:  # a full disk, say: a failed run if even that fits, and the caller stops
            with contextlib.suppress(OutputNotWritable):
                write_run(out, failed_summary(config, error), None)
            raise
        if written is None:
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
