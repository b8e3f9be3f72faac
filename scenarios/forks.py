"""Processes forked from this one that die with it: a branch of a shared past, and the keeper of a
past (scenarios.branching, scenarios.kept_pasts); and what they hand back, a value or an error."""

from __future__ import annotations

import ctypes
import os
import signal
from collections.abc import Callable
from typing import Any

PR_SET_PDEATHSIG = 1  # linux/prctl.h


def fork_child(work: Callable[[], object]) -> int:
    """Run `work()` in a fork of this process, which dies with this process's calling thread; the
    child's pid. The child ends when `work` returns (status 0) or raises (status 1), with no
    parent's atexit handler run and no buffer of the parent's flushed twice."""
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            _die_with_parent()
            work()
            code = 0
        finally:
            os._exit(code)
    return pid


def outcome(work: Callable[[], object]) -> tuple[str, object]:
    """What `work()` gave, to hand across processes: ("result", its value) or ("error", the exception it raised)."""
    try:
        return ("result", work())
    except Exception as error:
        return ("error", error)


def result_of(handed: tuple[str, object]) -> Any:
    """The value an `outcome` holds, or its exception raised here."""
    kind, value = handed
    if kind == "error":
        assert isinstance(value, BaseException)
        raise value
    return value


def _die_with_parent() -> None:
    """The kernel sends SIGKILL when the thread that forked this process ends: a sweep killed or
    stopped leaves no fork behind."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the fork runs to its end alone
        pass


__all__ = ["fork_child", "outcome", "result_of"]
