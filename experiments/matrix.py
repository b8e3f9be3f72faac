"""Many runs: each in its own process (one per core, experiments.processes), each written atomically
as it finishes; a run that crashes, or whose engine package is missing, becomes a failed row and
the rest go on. Interrupted, a matrix loses only the runs in flight: every run that ended has its
folder and its row (killed outright, its folder: --resume adds the row)."""

from __future__ import annotations

import functools
import os
from pathlib import Path

from tqdm import tqdm

from scenarios.config import RunConfig
from scenarios.execute import execute
from scenarios.live import LiveTarget
from scenarios.results import OutputNotWritable, ResultsAppender, ended_summary, failed_at

from .processes.pool import LocalPool
from .processes.scheduling import Executor, rows_of_stopped_runs, run_quietly


def run_matrix(
    configs: list[RunConfig], out: Path, workers: int | None = None, progress: bool = True, live: LiveTarget | None = None
) -> list[dict[str, object]]:
    """Run every config; results.{parquet,csv} gain each row as soon as its run ends. With one
    worker the runs go one after another in this process, each with its own progress bar. With
    `live`, each run streams as it runs, from the process that runs it."""
    workers = max(1, min(len(configs), workers or os.cpu_count() or 1))
    summaries: list[dict[str, object]] = []
    if workers == 1:
        with ResultsAppender(out) as results:
            for config in tqdm(configs, desc="runs", unit="run", disable=not progress or len(configs) == 1):
                try:
                    summaries.append(execute(config, out, progress=progress, live=live))
                except OutputNotWritable:  # its failed folder, if it could be written, gets its row
                    if (ended := ended_summary(out, config)) is not None:
                        results.add(ended)
                    raise
                results.add(summaries[-1])
        return summaries
    task = run_quietly if live is None else functools.partial(run_streamed, live=live)
    with (
        ResultsAppender(out) as results,
        Executor(out, LocalPool(workers), task) as executor,
        tqdm(total=len(configs), desc="runs", unit="run", disable=not progress) as bar,
    ):
        with rows_of_stopped_runs(executor, results, out):
            for config in sorted(configs, key=lambda c: -c.scenario.duration):  # longest first packs the cores best
                executor.submit(config)
            for config, summary in executor.completed():
                summaries.append(summary)
                results.add(summary)
                bar.set_postfix_str(f"{config.name}: {_outcome(summary)}")
                bar.update()
    return summaries


def run_streamed(config: RunConfig, out: Path, live: LiveTarget) -> dict[str, object]:
    """A worker's run, streamed live (module level: a pool pickles it)."""
    return execute(config, out, progress=False, live=live)


def _outcome(summary: dict[str, object]) -> str:
    if summary["status"] != "ok":
        return f"failed{failed_at(summary)}"
    return f"fell at {summary['fall_time']:.2f} s" if summary["fell"] else f"{summary['steps']} steps"
