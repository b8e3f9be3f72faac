"""Engine logs into the run folder. MuJoCo appends its warnings to MUJOCO_LOG.TXT in the current
folder, wherever the run's output goes, unless told another file; the other engines print theirs."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

LOG_FILES = {"mujoco": "MUJOCO_LOG.TXT"}  # engine -> the name its log gets in the run folder


@contextmanager
def engine_log(engine: str, path: Path) -> Iterator[None]:
    """While the block runs, `engine` logs to `path` (created only if it logs anything)."""
    try:
        if engine != "mujoco":
            raise ImportError
        import mujoco
    except ImportError:  # not an engine that writes a log file, or not installed: the run says so
        yield
        return
    config = mujoco.MjLogConfig.get()
    previous = config.logfile
    config.logfile = str(path)
    mujoco.MjLogConfig.set(config)
    try:
        yield
    finally:
        config.logfile = previous
        mujoco.MjLogConfig.set(config)


__all__ = ["LOG_FILES", "engine_log"]
