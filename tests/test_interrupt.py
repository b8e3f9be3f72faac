"""A matrix or a sweep stopped by SIGINT, SIGTERM or SIGKILL of its parent leaves no process behind
and loses only the runs in flight: --resume completes the table, and a resumed sweep's table is
the uninterrupted sweep's; a stopped matrix leaves no staging folder, and `accuracy` killed
outright leaves no process and no temporary folder either."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
MATRIX = ["run", "--no-progress", "--engine", "mujoco", "--scenario", "flat", "--seed", "0-3", "--duration", "5", "--workers", "2"]
SWEEP = [
    "sweep",
    "obstacle",
    "--engine",
    "mujoco",
    "--no-progress",
    "--workers",
    "1",
    "--sweep-id",
    "stop",
    "--set",
    "duration=1.5",
    "--set",
    "obstacle.time=0.5",
    "--set",
    "sweep.heights=0,0.01,0.02,0.03,0.04",
]


def bench(*args: str, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "commands", *args, "--out", str(out)], capture_output=True, text=True, cwd=ROOT, timeout=120
    )


def interrupt_after_first_run(args: list[str], out: Path, signum: int, group: bool = False) -> tuple[int, list[psutil.Process], str]:
    """Start the command, send `signum` to it (`group`: to its whole process group, as a terminal
    sends Ctrl-C and the hang-up of its closing) once a run has ended; its exit code, the processes
    it had started that are still alive 3 s later, and its stderr."""
    # SIGINT as a terminal sends it, whatever this test inherited: a job started in the background
    # by a shell without job control has it ignored, and Python then installs no handler for it.
    process = subprocess.Popen(
        [sys.executable, "-m", "commands", *args, "--out", str(out)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        process_group=0 if group else None,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    family: set[psutil.Process] = set()
    deadline = time.monotonic() + 60
    while not (out / "results.parquet").exists() and time.monotonic() < deadline:
        family |= set(psutil.Process(process.pid).children(recursive=True))
        time.sleep(0.05)
    family |= set(psutil.Process(process.pid).children(recursive=True))
    os.killpg(process.pid, signum) if group else process.send_signal(signum)
    _, err = process.communicate(timeout=30)
    time.sleep(3.0)  # a worker checks every 0.5 s that its parent is there
    alive = [p for p in family if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    for p in alive:
        p.kill()
    return process.returncode, alive, err


@pytest.mark.parametrize(
    "signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGKILL], ids=["SIGINT", "SIGTERM", "SIGHUP", "SIGKILL"]
)
def test_an_interrupted_matrix_leaves_no_process_and_resume_completes_it(tmp_path, signum):
    out = tmp_path / "out"
    code, alive, err = interrupt_after_first_run(MATRIX, out, signum)
    assert alive == []
    assert code == (-signal.SIGKILL if signum == signal.SIGKILL else 128 + signum)  # 130, 143, 129: as a shell gives them
    if signum != signal.SIGKILL:
        assert "interrupted" in err and "Traceback" not in err
        assert "leaked semaphore" not in err  # the workers' progress bars hold no named semaphore the stop would leave behind
    finished = {p.name for p in (out / "runs").iterdir() if not p.name.startswith(".")}
    assert finished and len(pd.read_parquet(out / "results.parquet")) >= 1
    resumed = bench(*MATRIX, "--resume", out=out)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(finished)} complete run(s) kept" in resumed.stdout
    table = pd.read_parquet(out / "results.parquet")
    assert sorted(table["seed"]) == [0, 1, 2, 3] and set(table["status"]) == {"ok"}


def test_an_interrupted_sweep_resumes_to_the_uninterrupted_table(tmp_path):
    whole = bench(*SWEEP, out=tmp_path / "whole")
    assert whole.returncode == 0, whole.stderr
    out = tmp_path / "stopped"
    code, alive, err = interrupt_after_first_run(SWEEP, out, signal.SIGINT)
    assert code == 130, err
    assert alive == [] and not (out / "sweeps" / "obstacle-height-stop.parquet").exists()  # its record, not its table
    resumed = bench(*SWEEP, "--resume", out=out)
    assert resumed.returncode == 0, resumed.stderr
    assert "kept from before" in resumed.stdout
    expected, got = (pd.read_parquet(d / "sweeps" / "obstacle-height-stop.parquet") for d in (tmp_path / "whole", out))
    pd.testing.assert_frame_equal(got, expected)
    assert sorted(pd.read_parquet(out / "results.parquet")["run"]) == sorted(pd.read_parquet(tmp_path / "whole" / "results.parquet")["run"])


@pytest.mark.parametrize("executor", ["local", "dask"])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGHUP], ids=["Ctrl-C", "hang-up"])
def test_a_sweep_stopped_from_its_terminal_keeps_a_row_for_every_folder_and_prints_no_worker_traceback(tmp_path, executor, signum):
    """The signal reaches every process of the group, the workers too: they ignore it, the sweep
    stops them, and every run folder left has its row (the dt sweep has all its runs out at once)."""
    out = tmp_path / "out"
    args = [
        "sweep",
        "dt",
        "--engine",
        "mujoco",
        "--no-progress",
        "--workers",
        "2",
        "--executor",
        executor,
        "--sweep-id",
        "stop",
        "--set",
        "duration=2",
        "--set",
        "sweep.steps=0.00025,0.0005,0.001,0.002,0.004",
    ]
    code, alive, err = interrupt_after_first_run(args, out, signum, group=True)
    assert code == 128 + signum, err
    assert alive == []
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "the runs that ended are kept, with their rows" in err
    folders = {p.name for p in (out / "runs").iterdir() if not p.name.startswith(".")}
    assert folders and folders == set(pd.read_parquet(out / "results.parquet")["run"])


def descendants(pid: int) -> set[psutil.Process]:
    try:
        return set(psutil.Process(pid).children(recursive=True))
    except psutil.NoSuchProcess:
        return set()


def workers_own_pools(pid: int, family: set[psutil.Process]) -> list[psutil.Process]:
    """The processes of `family` that a child of `pid` spawned as a pool of its own (the replay's
    fresh interpreter), not the short-lived helpers a library's import runs."""
    found = []
    for process in family:
        with contextlib.suppress(psutil.NoSuchProcess):
            if process.ppid() != pid and "spawn_main" in " ".join(process.cmdline()):
                found.append(process)
    return found


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_matrix_stopped_while_a_run_is_written_leaves_no_staging_folder(tmp_path, signum):
    """The signal comes while a worker writes a run's folder under a hidden temporary name: the
    stop kills that worker, and removes what it left."""
    out = tmp_path / "out"
    args = ["run", "--no-progress", "--engine", "mujoco,pybullet", "--scenario", "flat", "--duration", "8", "--workers", "2"]
    process = subprocess.Popen(
        [sys.executable, "-m", "commands", *args, "--out", str(out)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 90
    while not list((out / "runs").glob(".*.tmp/")) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.005)
    assert list((out / "runs").glob(".*.tmp/")), "no run was being written: the runs ended too soon"
    process.send_signal(signum)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 128 + signum, err
    assert [p.name for p in (out / "runs").iterdir() if p.name.startswith(".")] == []


SMALL_ACCURACY = [
    "accuracy",
    "--no-progress",
    "--engine",
    "mujoco",
    "--workers",
    "2",
    *("--set", "accuracy.settings=false", "--set", "accuracy.steps=0.002", "--set", "accuracy.replay_duration=4"),
]


def test_accuracy_killed_outright_leaves_no_process_and_no_temporary_folder(tmp_path):
    """SIGKILL of `accuracy`: its workers, and the fresh process the replay contract starts, end with
    it, and leave nothing in the temporary folder (one of the test's own: others share the machine's)."""
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    process = subprocess.Popen(
        [sys.executable, "-m", "commands", *SMALL_ACCURACY, "--out", str(tmp_path / "out")],
        cwd=ROOT,
        env={**os.environ, "TMPDIR": str(temporary)},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    family: set[psutil.Process] = set()
    replay: list[psutil.Process] = []
    deadline = time.monotonic() + 180
    while not replay and time.monotonic() < deadline and process.poll() is None:
        family |= descendants(process.pid)  # until the replay's own process runs, below a worker
        replay = workers_own_pools(process.pid, family)
        time.sleep(0.05)
    assert replay, "the replay did not start: make it longer"
    family |= descendants(process.pid)
    process.kill()
    process.wait(10)
    time.sleep(3.0)
    alive = [p for p in family if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    for p in alive:
        p.kill()
    assert alive == []
    assert list(temporary.iterdir()) == []
