"""A real Dask cluster: a scheduler and two workers started as processes of their own with the
`dask` command, as `make cluster` starts them, a sweep sent to it with --scheduler, and one
worker killed while the sweep runs: the same table as the local pool's, branched runs included."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from .test_branching import SMALL_PUSH
from .test_sweep import TIMING, sweep

ROOT = Path(__file__).resolve().parents[1]
DASK = Path(sys.executable).with_name("dask")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def started(*args: str) -> subprocess.Popen:
    """A process of its own group, importing this checkout's code."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [str(DASK), *args], env=env, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )


def killed(process: subprocess.Popen) -> None:
    """The process and what it started (a worker's nanny and the worker)."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()


@pytest.fixture
def cluster() -> Iterator[tuple[str, list[subprocess.Popen]]]:
    from distributed import Client

    address = f"tcp://127.0.0.1:{free_port()}"
    scheduler = started("scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1], "--no-dashboard")
    workers = [
        started("worker", address, "--nthreads", "1", "--no-dashboard", "--preload", "experiments.executors", "--name", f"w{i}")
        for i in range(2)
    ]
    try:
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=90)
        yield address, workers
    finally:
        for process in (*workers, scheduler):
            killed(process)


def rows(out: Path) -> int:
    try:
        return len(pd.read_csv(out / "results.csv"))
    except (OSError, pd.errors.EmptyDataError):
        return 0


def test_a_sweep_on_a_real_cluster_survives_a_killed_worker(cluster: tuple[str, list[subprocess.Popen]], tmp_path: Path) -> None:
    address, workers = cluster
    common = ["--engine", "mujoco", "--sweep-id", "same", "--no-progress", *SMALL_PUSH]
    assert sweep("push", *common, "--out", str(tmp_path / "local"), "--workers", "2") == 0
    remote = tmp_path / "remote"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    command = [sys.executable, "-m", "commands", "sweep", "push", *common, "--out", str(remote), "--scheduler", address]
    running = subprocess.Popen(command, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 120
    while rows(remote) == 0 and running.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert running.poll() is None, "the sweep ended before a worker could be killed: make it longer"
    killed(workers[0])  # the runs it held are rescheduled on the other
    output, _ = running.communicate(timeout=600)
    assert running.returncode == 0, output
    tables = [
        pd.read_parquet(out / "sweeps" / "push-envelope-same.parquet").drop(columns=list(TIMING), errors="ignore")
        for out in (tmp_path / "local", remote)
    ]
    pd.testing.assert_frame_equal(tables[0], tables[1], check_exact=True)
    assert "branching:" in output and "branching: 0 runs continued" not in output  # the branched groups ran on the cluster too
