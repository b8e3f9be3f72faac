"""Runs that share a past, run once (docs/design.md §6.1): the probes of a push envelope at one engine,
setting, controller and moment of the gait walk the same seconds before their push, bit for bit,
and differ only from it on. The past runs once, in one process; each run then continues in a fork of
that process made at the branch point, which copies everything a run carries exactly: the engine
with its warm starts and contact caches, either controller kernel, the disturbances and their
random generators, the time series so far. So a branched run's folder, row and summary are those of
the same run made from t = 0 (tests/test_branching.py), its timings aside: its wall time is the
past's and its own."""

from __future__ import annotations

import ctypes
import math
import os
import pickle
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .config import RunConfig
from .engine_log import engine_log
from .execute import execute
from .files import json_text, temporary_name
from .results import write_run
from .runner import RunResult, Simulation, failed_summary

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


class BranchDied(RuntimeError):
    """A branch's process ended without handing back its summary."""


def run_branched(configs: list[RunConfig], out: Path) -> list[Summary]:
    """Each run into its folder as `execute` writes it, their shared past run once (one trunk)."""
    if len({trunk(config) for config in configs}) != 1 or trunk(configs[0]) is None:
        raise ValueError("runs branch together only from one trunk (scenarios.branching.trunk)")
    first = configs[0]
    (out / "runs").mkdir(parents=True, exist_ok=True)
    log = temporary_name(out / "runs" / f"{first.name}.trunk")
    try:
        with engine_log(first.engine, log), Simulation(first, progress=False) as past:
            past.loop.advance(branch_point(first))
            return [branch(past, config, out, log) for config in configs]
    except Exception:  # the shared past itself failed (an engine that diverged): each run alone fails as it does
        return [execute(config, out, progress=False) for config in configs]
    finally:
        log.unlink(missing_ok=True)


def branch(past: Simulation, config: RunConfig, out: Path, log: Path) -> Summary:
    """`config`'s run, written by a fork of this process that continues `past` as it; a branch
    whose process dies is its failed summary."""

    def continued(run_config: RunConfig, progress: bool, watch: object = None) -> RunResult:
        past.branch(run_config)
        past.loop.advance()
        return past.result()

    try:
        return forked(lambda: execute(config, out, progress=False, simulation=continued, past_log=log))
    except BranchDied as error:
        summary = failed_summary(config, error)
        write_run(out, summary, None)
        return summary


def forked(work: Callable[[], Summary]) -> Summary:
    """`work()` in a fork of this process, which dies with it; its result, or the exception it
    raised (an output that cannot be written), handed back through a pipe."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(read)
        code = 1
        try:
            _die_with_parent()
            try:
                outcome: tuple[str, object] = ("result", work())
            except Exception as error:
                outcome = ("error", error)
            data = pickle.dumps(outcome)
            with os.fdopen(write, "wb") as pipe:
                pipe.write(data)
            code = 0
        finally:
            os._exit(code)  # no parent's atexit handler, no flush of its buffers twice
    os.close(write)
    with os.fdopen(read, "rb") as pipe:
        data = pipe.read()
    _, status = os.waitpid(pid, 0)
    if status != 0 or not data:
        raise BranchDied(f"the branch's process ended with status {status} before its summary")
    kind, value = pickle.loads(data)
    if kind == "error":
        raise value
    return value


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _die_with_parent() -> None:
    """The kernel sends SIGKILL when the process that forked this one ends: a sweep killed or
    stopped leaves no branch behind."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the branch runs to its end alone
        pass
