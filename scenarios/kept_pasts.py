"""Pasts kept at their branch point for the groups that come later (docs/design.md §6.1).

A bisection sends its probes out round after round, so the runs of one trunk come in several
groups. The first group's worker runs the past and forks a keeper of it: a process that waits, at
the branch point, on a Unix socket named after the executor's pasts and the trunk (in Linux's
abstract namespace: no file to leave behind, no path too long). A later
group of that trunk, on any worker of the machine, sends its runs to the keeper, which forks a copy
of the kept past per group (and that copy one per run, as `branching.branch` does), writes their
folders and hands their summaries back: the past runs once per machine and executor. A keeper ends
when it is told to (`close_pasts`, when the executor closes), when no group has come for
`KEEP_IDLE` seconds, or with the worker that forked it; a group that cannot reach one runs the
past itself."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import pickle
import socket
import struct
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .forks import fork_child, outcome

KEEP_IDLE = 300.0  # [s] a keeper no group has reached for this long ends
STOP = "stop"  # the request that ends a keeper

Summary = dict[str, Any]  # JSON data


class KeeperLost(RuntimeError):
    """The keeper of a past ended before it handed back the group's summaries."""


def past_address(pasts: str, key: str) -> str:
    """The socket of the keeper of trunk `key` among the executor's `pasts`: an abstract name (its
    leading NUL), which ends with the last process that holds it."""
    return f"\0{pasts}/{hashlib.sha256(key.encode()).hexdigest()[:24]}"


def send(connection: socket.socket, value: object) -> None:
    data = pickle.dumps(value)
    connection.sendall(struct.pack("!Q", len(data)) + data)


def receive(connection: socket.socket) -> Any:
    header = _exactly(connection, 8)
    return pickle.loads(_exactly(connection, struct.unpack("!Q", header)[0]))


def _exactly(connection: socket.socket, size: int) -> bytes:
    data = bytearray()
    while len(data) < size:
        chunk = connection.recv(min(size - len(data), 1 << 20))
        if not chunk:
            raise KeeperLost("the keeper of the past closed the connection before its answer")
        data += chunk
    return bytes(data)


def ask_keeper(address: str, request: object) -> Any:
    """The keeper's answer to `request`; None: no keeper listens there (none started, or it ended).
    KeeperLost: it took the request and ended before answering."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as connection:
        try:
            connection.connect(address)
        except (FileNotFoundError, ConnectionRefusedError):
            return None
        try:
            send(connection, request)
            return receive(connection)
        except OSError as error:
            raise KeeperLost(f"the keeper of the past ended: {error}") from error


_keepers: set[int] = set()  # the pids of the keepers this process forked, reaped once they end


def keep(address: str, serve: Callable[[object], object], own: tuple[Path, ...] = (), idle: float = KEEP_IDLE) -> int | None:
    """Fork a keeper of this process's state, which answers each request sent to `address` with
    `serve(request)`, run in a fork of itself, and removes the files `own` when it ends; its pid,
    or None if another keeper already listens there (or the system has no abstract sockets)."""
    _keepers.difference_update({pid for pid in _keepers if _ended(pid)})
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        listener.bind(address)
    except OSError:  # held by another worker's keeper of the same past
        listener.close()
        return None
    listener.listen()
    pid = fork_child(lambda: _serve(listener, own, serve, idle))
    listener.close()
    _keepers.add(pid)
    return pid


def _serve(listener: socket.socket, own: tuple[Path, ...], serve: Callable[[object], object], idle: float) -> None:
    """The keeper: a fork of itself per request, until told to stop or idle for `idle` seconds."""
    listener.settimeout(idle)
    handlers: set[int] = set()
    try:
        while True:
            try:
                connection, _ = listener.accept()
            except TimeoutError:
                handlers = {pid for pid in handlers if not _ended(pid)}
                if not handlers:
                    return
                continue
            with connection:
                connection.settimeout(None)
                try:
                    request = receive(connection)
                except (KeeperLost, OSError):  # the asker ended before its request was whole
                    continue
                if request == STOP:
                    return
                handlers.add(fork_child(functools.partial(_answer, listener, connection, serve, request)))
            handlers = {pid for pid in handlers if not _ended(pid)}
    finally:
        for path in own:
            path.unlink(missing_ok=True)


def _ended(child: int) -> bool:
    """Whether a child process has ended, reaping it if so (or someone else already did)."""
    try:
        return os.waitpid(child, os.WNOHANG) != (0, 0)
    except ChildProcessError:
        return True


def _answer(listener: socket.socket, connection: socket.socket, serve: Callable[[object], object], request: object) -> None:
    listener.close()  # the keeper's own: a handler that outlives it must not hold its address
    send(connection, outcome(lambda: serve(request)))


def close_pasts(pasts: str, timeout: float = 5.0) -> None:
    """Stop every keeper of this machine among the executor's `pasts`, and wait (at most `timeout`
    seconds) until they are gone."""
    for name in _bound(pasts):
        with contextlib.suppress(OSError, KeeperLost):
            ask_keeper(name, STOP)
    deadline = time.monotonic() + timeout
    while _bound(pasts) and time.monotonic() < deadline:
        time.sleep(0.01)


def _bound(pasts: str) -> list[str]:
    """The addresses of this machine's keepers among `pasts`: Linux lists the abstract sockets that
    are bound in /proc/net/unix, with "@" for the leading NUL."""
    try:
        with open("/proc/net/unix") as table:
            names = {fields[-1] for line in table.read().splitlines()[1:] if len(fields := line.split()) > 7}
    except OSError:
        return []
    return sorted("\0" + name[1:] for name in names if name.startswith(f"@{pasts}/"))


__all__ = ["KEEP_IDLE", "KeeperLost", "ask_keeper", "close_pasts", "keep", "past_address"]
