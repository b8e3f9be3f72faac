"""Runs that share a past, run once (docs/design.md §6.1): the probes of a push envelope at one engine,
setting, controller and moment of the gait walk the same seconds before their push, bit for bit,
and differ only from it on. The past runs once, in one process (and is kept there for the trunk's
later groups: experiments.processes.kept_pasts); each run then continues in a fork of that process made at the
branch point, which copies everything a run carries exactly: the engine
with its warm starts and contact caches, either controller kernel, the disturbances and their
random generators, the time series so far. So a branched run's folder, row and summary are those of
the same run made from t = 0 (tests/test_branching.py), its timings aside: its wall time is the
past's and its own."""

from __future__ import annotations

import contextlib
import math
import os
import secrets
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from scenarios.config import RunConfig
from scenarios.engine_log import engine_log
from scenarios.execute import execute
from scenarios.files import json_text, temporary_name
from scenarios.results import write_run
from scenarios.runner import RunResult, Simulation, failed_summary

from .forks import ForkDied, forked, result_of
from .kept_pasts import KeeperLost, Pasts, ask_keeper, keep

Summary = dict[str, Any]  # JSON data
BRANCHED = ("force", "direction", "point")  # what of a push sets branches apart; the rest is their shared past


def branch_point(config: RunConfig) -> int | None:
    """The tick before whose start the run does what every run of its trunk does: for a run with a
    push, the last tick that starts at or before push.time (a push with a swing phase begins later
    still). None: the run has nothing that sets it apart late."""
    push = config.scenario.push
    if push is None:
        return None
    tick = int(math.floor(push.time / config.control_period + 1e-9))
    return tick if tick > 0 else None


def trunk(config: RunConfig) -> str | None:
    """The past a run shares with others, as a key: every parameter but what of its push sets it
    apart (BRANCHED) and its name (tag, sweep id), with its branch point. None: it shares none."""
    tick = branch_point(config)
    if tick is None:
        return None
    params: dict[str, Any] = config.params()
    params["scenario"]["push"] = {k: v for k, v in params["scenario"]["push"].items() if k not in BRANCHED}
    del params["tag"], params["sweep_id"]
    return json_text({"tick": tick, "params": params}, indent=None)


@dataclass
class GroupRun:
    """What a group of runs of one trunk gave: their summaries, and whether their past was a kept
    one (experiments.processes.kept_pasts) rather than simulated for them."""

    summaries: list[Summary]
    kept_past: bool


def run_branched(configs: list[RunConfig], out: Path, pasts: Pasts | None = None) -> GroupRun:
    """Each run into its folder as `execute` writes it, their shared past run once (one trunk); with
    `pasts`, an executor's kept pasts (experiments.processes.kept_pasts): the past of an earlier
    group of the trunk if one is kept on this machine, else this one, kept for the groups to come."""
    key = trunk(configs[0])
    if key is None or any(trunk(config) != key for config in configs):
        raise ValueError("runs branch together only from one trunk (experiments.processes.branching.trunk)")
    if pasts is not None:
        with contextlib.suppress(KeeperLost):  # its keeper ended meanwhile: the past runs here
            answer = ask_keeper(pasts, key, (configs, out))
            if answer is not None:
                return GroupRun(result_of(answer), kept_past=True)
    first = configs[0]
    (out / "runs").mkdir(parents=True, exist_ok=True)
    log = temporary_name(out / "runs" / f"{first.name}.trunk")
    try:
        with contextlib.ExitStack() as open_past:
            try:
                open_past.enter_context(engine_log(first.engine, log))
                past = open_past.enter_context(Simulation(first, progress=False))
                past.loop.advance(branch_point(first))
            except Exception:  # the shared past itself failed (an engine that diverged): each run alone fails as it does
                open_past.close()
                return GroupRun([execute(config, out, progress=False) for config in configs], kept_past=False)
            if pasts is not None:
                keep_past(past, log, pasts, key)
            return GroupRun([branch(past, config, out, log) for config in configs], kept_past=False)
    finally:
        log.unlink(missing_ok=True)


def keep_past(past: Simulation, log: Path, pasts: Pasts, key: str) -> None:
    """A keeper of `past`, the trunk `key` among `pasts`, with its own copy of the past's engine log, which each run
    continuing it then starts with."""
    kept_log = Path(tempfile.gettempdir()) / f"wbos-past-{os.getpid()}-{secrets.token_hex(4)}.log"
    if log.exists():
        shutil.copyfile(log, kept_log)

    def serve(request: object) -> list[Summary]:
        configs, out = cast(tuple[list[RunConfig], Path], request)  # what run_branched sends
        return [branch(past, config, out, kept_log) for config in configs]

    if keep(pasts, key, serve, own=(kept_log,)) is None:
        kept_log.unlink(missing_ok=True)


def branch(past: Simulation, config: RunConfig, out: Path, log: Path) -> Summary:
    """`config`'s run, written by a fork of this process that continues `past` as it; a branch
    whose process dies is its failed summary."""

    def continued(run_config: RunConfig, progress: bool, watch: object = None) -> RunResult:
        past.branch(run_config)
        return past.run_to_end()

    try:
        return cast(Summary, forked(lambda: execute(config, out, progress=False, simulation=continued, past_log=log)))
    except ForkDied as error:
        summary = failed_summary(config, error)
        write_run(out, summary, None)
        return summary
