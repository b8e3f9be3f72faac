"""The pool on a Dask cluster (docs/design.md §6.1): a LocalCluster started here, or a running
scheduler (`make cluster`, or one per machine by hand), reached over mutual TLS.

A Dask peer runs what it is sent, and a loopback port is open to every user of the machine: so a
LocalCluster's scheduler and workers speak TLS with credentials made for it and held in memory,
and `make cluster`'s with credentials written for it into a folder only this user may enter
(`write_credentials`), which its workers and `wbos-bench sweep --tls DIR` read. A scheduler is
reached within `--connect-timeout` by distributed's own connection, its handshake included (which
distributed's connect alone does not bound: a peer that never answers would hold it forever).

This module is also the Dask preload of the workers (`dask worker --preload
experiments.processes.cluster`): `dask_setup` makes them ignore the terminal's signals as the
local pool's workers do."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import sys
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any
from urllib.parse import urlsplit

import psutil

from scenarios.files import private_folder

from .lifecycle import group_signals_held, start_resource_tracker, worker_setup
from .pool import Ended, Pool, Task

if TYPE_CHECKING:
    from distributed import LocalCluster
    from distributed.security import Security

SCHEMES = ("tcp", "tls")
# A scheduler and each worker serve HTTP on a loopback port whatever their dashboard flag, in the
# clear: the cluster's state, its workers' logs and call stacks, a proxy to them. No routes: nothing served.
NO_HTTP_ROUTES: dict[str, list[str]] = {"distributed.scheduler.http.routes": [], "distributed.worker.http.routes": []}
CA, KEY = "ca.pem", "key.pem"  # in a credentials folder: the cluster's own certificate (its CA too) and its key


class ExecutorUnavailable(RuntimeError):
    """The Dask scheduler cannot be reached, or has no workers."""


def dask_setup(worker: object) -> None:
    """A Dask worker's set-up, this module being its preload."""
    worker_setup(None)


def quiet_dask() -> None:
    """Only distributed's critical messages from here on, in this process."""
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


def check_scheduler_address(address: str) -> None:
    try:
        parts = urlsplit(address)
        valid = parts.scheme in SCHEMES and bool(parts.hostname) and bool(parts.port) and parts.path in ("", "/")
    except ValueError:  # a port that is not a number in 0..65535
        valid = False
    if not valid:
        raise ValueError(f"bad scheduler address {address!r}: expected tls://HOST:PORT (or tcp://HOST:PORT)")


def write_credentials(folder: Path) -> Path:
    """A cluster's TLS credentials in `folder`, made if missing (self-signed, by distributed's own
    `Security.temporary`), the folder and files this user's alone; refused (PermissionError) if
    the folder is not a private folder of this user."""
    from distributed.security import Security

    private_folder(folder)
    if not (folder / CA).exists() or not (folder / KEY).exists():
        made = Security.temporary()
        for name, text in ((CA, made.tls_ca_file), (KEY, made.tls_scheduler_key)):
            with os.fdopen(os.open(folder / name, os.O_CREAT | os.O_TRUNC | os.O_WRONLY | os.O_NOFOLLOW, 0o600), "w") as file:
                file.write(text)
    return folder


def credentials(folder: Path | None) -> Security:
    """The client's side of the credentials in `folder` (`write_credentials`); None: dask's own
    configuration (distributed.comm.tls.*, e.g. DASK_DISTRIBUTED__COMM__TLS__CA_FILE)."""
    from distributed.security import Security

    if folder is None:
        return Security()
    if not (folder / CA).is_file() or not (folder / KEY).is_file():
        raise ValueError(f"--tls {folder}: no cluster credentials there ({CA}, {KEY}; make cluster writes them)")
    private_folder(folder)
    ca, key = str(folder / CA), str(folder / KEY)
    return Security(require_encryption=True, tls_ca_file=ca, tls_client_cert=ca, tls_client_key=key)


CONNECTING = 0.9  # of the timeout, distributed's own attempts to connect: a port where no one listens says so before the whole bound


def reach_scheduler(address: str, security: Security, timeout: float) -> None:
    """That a Dask scheduler answers at `address` within `timeout` seconds, its handshake included."""
    from distributed.comm import connect

    async def handshake() -> None:
        connecting = connect(address, timeout=CONNECTING * timeout, **security.get_connection_args("client"))
        comm = await asyncio.wait_for(connecting, timeout)
        await comm.close()

    try:
        asyncio.run(handshake())
    except TimeoutError:
        raise ExecutorUnavailable(
            f"the peer at {address} accepted but did not answer as a Dask scheduler within {timeout:g} s (--connect-timeout)"
        ) from None
    except OSError as error:  # refused, unreachable, a TLS peer that refuses our credentials, or one that closed
        raise ExecutorUnavailable(f"cannot reach the Dask scheduler at {address}: {error}") from error
    except Exception as error:  # frames that are not Dask's: msgpack and distributed raise several kinds
        raise ExecutorUnavailable(
            f"the peer at {address} does not speak Dask's protocol ({type(error).__name__}): not a Dask scheduler"
        ) from None


def local_cluster(workers: int) -> LocalCluster:
    """A loopback LocalCluster of `workers` single-threaded processes whose scheduler reschedules a
    run whose worker died once, then fails it with KilledWorker (allowed-failures = 1), whose
    workers ignore the group's signals (`dask_setup`), and which admits only a peer holding the
    credentials made for it."""
    import dask
    from distributed import LocalCluster
    from distributed.security import Security

    # read when the in-process scheduler and the nannies start; a nanny gives a restarted worker the same preload
    settings = {"distributed.scheduler.allowed-failures": 1, "distributed.worker.preload": [__name__], **NO_HTTP_ROUTES}
    start_resource_tracker()
    with dask.config.set(settings), group_signals_held():  # its event loop's thread starts the workers
        return LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            security=Security.temporary(),
        )


class DaskPool(Pool):
    """Tasks on a Dask cluster: the scheduler at `scheduler` (its own allowed-failures decides how
    often a task whose worker died is rescheduled, Dask's default is 3), with `security` (the
    client's credentials), or a LocalCluster of `workers` processes started here; a scheduler not
    reached within `connect_timeout` [s] is an error (Dask's own default, 30 s, is long to wait
    for a typo).

    Tasks are handed to Dask only while fewer are out than the cluster has threads (counted when
    connecting). The scheduler assigns a task without dependencies to a worker at once, busy or
    not, and a worker that dies makes every task assigned to it suspect: held back, a worker holds
    only the task it executes, and its death is charged to that task alone. Not always after a
    death: while the dead worker restarts, its task is rescheduled onto a busy worker, and a task
    submitted meanwhile may land there too; if one of the two kills that worker, both are
    charged, and with allowed-failures = 1 the innocent one ends with KilledWorker. That takes two
    deaths in a row; the rest goes on either way."""

    def __init__(
        self, scheduler: str | None = None, workers: int | None = None, security: Security | None = None, connect_timeout: float = 5.0
    ):
        from distributed import Client, KilledWorker, as_completed  # the local pool never pays for importing Dask

        super().__init__()
        self.cluster = None
        if scheduler:
            if workers:
                raise ValueError("--workers sizes a LocalCluster; a running scheduler has its own workers")
            check_scheduler_address(scheduler)
            security = security if security is not None else credentials(None)
            if urlsplit(scheduler).scheme == "tls" and not getattr(security, "tls_ca_file", None):
                raise ValueError(
                    f"{scheduler} speaks TLS: give its credentials, --tls DIR (make cluster writes them), or dask's distributed.comm.tls.*"
                )
            reach_scheduler(scheduler, security, connect_timeout)
            try:
                self.client = Client(scheduler, security=security, timeout=connect_timeout)
            except OSError as error:
                raise ExecutorUnavailable(f"cannot reach the Dask scheduler at {scheduler}: {error}") from error
        else:
            self.cluster = local_cluster(workers or os.cpu_count() or 1)
            self.client = Client(self.cluster)
        self.threads = sum(self.client.nthreads().values())
        if not self.threads:
            self.close()
            raise ExecutorUnavailable(f"the Dask scheduler at {scheduler} has no workers")
        self._futures = as_completed(loop=self.client.loop)
        self._handed_out: dict[str, Task] = {}  # future key -> its task, of the tasks handed to Dask
        self._killed = KilledWorker  # what the scheduler raises for a task whose workers died on every allowed attempt

    @property
    def description(self) -> str:
        if self.cluster:
            where = "LocalCluster"
        else:
            scheduler = self.client.scheduler
            assert scheduler is not None, "the client connected in __init__"
            where = f"scheduler {scheduler.address}"
        return f"dask {where}, {len(self.client.nthreads())} worker(s), {self.threads} thread(s)"

    @property
    def free(self) -> int:
        return max(0, self.threads - len(self._handed_out) - len(self._waiting))

    def _start(self) -> None:
        while self._waiting and len(self._handed_out) < self.threads:
            task = self._waiting.popleft()
            # a unique key: Dask would hand back an earlier future of the same key (another
            # sweep's task of the same name on a shared cluster) instead of running this one
            key = f"{getattr(task.call, '__name__', 'task')}-{uuid.uuid4().hex}"
            self._handed_out[key] = task
            self._futures.add(self.client.submit(task.call, *task.args, key=key))

    def completed(self) -> Iterator[Ended]:
        self._start()
        for future in self._futures:
            task = self._handed_out[future.key]  # still out while its result is fetched
            try:
                ended = Ended(task, future.result())
            except Exception as error:  # KilledWorker, or the task's own error
                ended = Ended(task, error=error)
            future.release()
            if task.parts and isinstance(ended.error, self._killed):  # which part killed them is not known: each again
                self._waiting.extendleft(reversed(task.parts))
                self.retries += len(task.parts)
                del self._handed_out[future.key]
            else:
                self._handed = self._handed_out.pop(future.key)
                yield from self._hand_back(ended)
            self._start()  # with what the caller submitted meanwhile

    def _out(self) -> list[Task]:
        return list(self._handed_out.values())

    def everywhere(self, call: Callable[..., Any], *args: Any) -> None:
        self.client.run(call, *args)

    def _close(self, abort: bool) -> None:
        if abort and self.cluster is not None:
            # Torn down with tasks executing, our own cluster's workers and scheduler log the tasks
            # cancelled and the heartbeats cut off, with tracebacks: noise of the stop, not news.
            with contextlib.suppress(Exception):
                self.client.run(quiet_dask)
            quiet_dask()
        workers = [psutil.Process(nanny.pid) for nanny in self.cluster.workers.values() if nanny.pid] if self.cluster is not None else []
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        # none of our workers may still be finishing a task once this returns: the caller then
        # reads the folders of the runs that were in flight, once
        _, alive = psutil.wait_procs(workers, timeout=5)
        for process in alive:
            with contextlib.suppress(psutil.NoSuchProcess):
                process.kill()
        psutil.wait_procs(alive, timeout=5)


if __name__ == "__main__":  # `python -m experiments.processes.cluster DIR`: make cluster's credentials
    print(write_credentials(Path(sys.argv[1])))


__all__ = [
    "DaskPool",
    "ExecutorUnavailable",
    "check_scheduler_address",
    "credentials",
    "dask_setup",
    "local_cluster",
    "reach_scheduler",
    "write_credentials",
]
