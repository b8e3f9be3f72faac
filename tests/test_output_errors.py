"""Output that cannot be written is a message and exit code 2, never a traceback, with the data
written before intact: a file the filesystem will not let grow (a full disk's error on the
same path), a read-only filesystem."""

from __future__ import annotations

import errno
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd

from commands.cli import main

from .flat_runs import run_flat

ROOT = Path(__file__).resolve().parents[1]
FILE_LIMIT = 1 << 20  # [bytes] below a 5 s run's time series, above every file of a 1.2 s run


def run(out: Path, duration: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "commands",
        "run",
        "--no-progress",
        "--engine",
        "mujoco",
        "--scenario",
        "flat",
        "--duration",
        duration,
        "--out",
        str(out),
    ]


def limit_file_size() -> None:
    """The kernel refuses to let a file grow past FILE_LIMIT (EFBIG), as a full disk refuses (ENOSPC)."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # else the kernel's signal kills the process at the limit
    resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_LIMIT, FILE_LIMIT))


def test_a_time_series_that_cannot_be_written_is_a_message_exit_2_and_a_failed_row(tmp_path):
    out = tmp_path / "out"
    assert subprocess.run(run(out, "1.2"), cwd=ROOT, capture_output=True).returncode == 0
    earlier = {p.name: p.read_bytes() for p in (out / "runs" / "mujoco__flat__duration=1.2").iterdir()}
    limited = subprocess.run(run(out, "5"), cwd=ROOT, capture_output=True, text=True, preexec_fn=limit_file_size)
    assert limited.returncode == 2 and "Traceback" not in limited.stderr
    assert f"wbos-bench: error: cannot write {out / 'runs' / 'mujoco__flat__duration=5' / 'timeseries.parquet'}" in limited.stderr
    assert {p.name: p.read_bytes() for p in (out / "runs" / "mujoco__flat__duration=1.2").iterdir()} == earlier
    table = pd.read_parquet(out / "results.parquet").set_index("run")
    assert table.loc["mujoco__flat__duration=1.2", "status"] == "ok"
    assert (
        table.loc["mujoco__flat__duration=5", "status"] == "failed" and "File too large" in table.loc["mujoco__flat__duration=5", "error"]
    )
    assert not [p for p in (out / "runs").iterdir() if p.name.startswith(".")]  # no staging left


def read_only(root: Path, monkeypatch) -> None:
    """What the kernel does under a read-only mount at `root`: creating, opening for writing or
    renaming anything there fails with EROFS, access() denies writing and statvfs says ST_RDONLY
    (a real mount needs privileges a test cannot count on)."""

    def refuses(path: str | bytes | os.PathLike[str]) -> bool:
        return Path(os.fsdecode(path)).absolute().is_relative_to(root)

    def fail(path: str | bytes | os.PathLike[str]) -> None:
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), os.fsdecode(path))

    real_open, real_mkdir, real_replace, real_access, real_statvfs = os.open, os.mkdir, os.replace, os.access, os.statvfs
    monkeypatch.setattr(
        os,
        "open",
        lambda path, flags, *a, **k: (
            fail(path) if refuses(path) and flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT) else real_open(path, flags, *a, **k)
        ),
    )
    monkeypatch.setattr(os, "mkdir", lambda path, *a, **k: fail(path) if refuses(path) else real_mkdir(path, *a, **k))
    monkeypatch.setattr(os, "replace", lambda src, dst, *a, **k: fail(dst) if refuses(dst) else real_replace(src, dst, *a, **k))
    monkeypatch.setattr(
        os, "access", lambda path, mode, *a, **k: False if refuses(path) and mode & os.W_OK else real_access(path, mode, *a, **k)
    )

    class ReadOnly:
        def __init__(self, real: os.statvfs_result):
            self.real = real

        def __getattr__(self, name: str) -> object:
            return getattr(self.real, name)

        @property
        def f_flag(self) -> int:
            return self.real.f_flag | os.ST_RDONLY

    monkeypatch.setattr(os, "statvfs", lambda path: ReadOnly(real_statvfs(path)) if refuses(path) else real_statvfs(path))


def test_a_report_on_a_read_only_filesystem_is_a_message_and_exit_2(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    assert run_flat(out, "--duration", "1.2") == 0
    read_only(out, monkeypatch)
    assert main(["report", "--out", str(out)]) == 2
    assert f"cannot write to output folder {str(out / 'report')!r}: a read-only filesystem" in capsys.readouterr().err
    monkeypatch.undo()
    assert not (out / "report").exists()
