"""No one outside a sweep reaches its processes (docs/design.md §6.1): its kept pasts
(experiments.processes.kept_pasts) and its Dask LocalCluster.

While a push sweep runs, an attacker process watches the machine's Unix sockets for a keeper of
the sweep and, once one listens, connects to it and sends requests whose unpickling would create a
folder and whose serving would write runs: in each framing a keeper could read, and through
`multiprocessing.connection` with a guessed secret. Once as another user (the test forks and
drops to `nobody`, so it needs root, as CI runs it) and once as the sweep's own user without the
executor's secret: neither may get anything run or written, and the sweep must end as usual. A
LocalCluster's scheduler admits only a client with the credentials made for it."""

from __future__ import annotations

import asyncio
import json
import os
import pickle
import signal
import socket
import ssl
import struct
import subprocess
import sys
import time
from multiprocessing.connection import Client
from pathlib import Path

import pytest

from experiments.processes.cluster import NO_HTTP_ROUTES, DaskPool

from .test_sweep import TINY_PUSH

NOBODY = 65534
ATTACK_WINDOW = 120.0  # [s] the attacker watches this long for a keeper


class Mkdir:
    """Unpickled, it makes a folder: what a keeper that unpickles a stranger's bytes would do."""

    def __init__(self, path: str):
        self.path = path

    def __reduce__(self) -> tuple[object, tuple[str]]:
        return (os.mkdir, (self.path,))


def keeper_addresses() -> list[str]:
    """The Unix sockets of the machine that look like a keeper's, abstract ("\\0" first) or not."""
    with open("/proc/net/unix") as table:
        names = [fields[-1] for line in table.read().splitlines()[1:] if len(fields := line.split()) > 7]
    return sorted({("\0" + n[1:]) if n.startswith("@") else n for n in names if "wbos-pasts" in n})


def attack(address: str, payloads: list[bytes], hostile: bytes) -> list[str]:
    """Send each framed payload to `address` on a connection of its own, then `hostile` through
    `multiprocessing.connection` with a guessed secret; what each connection allowed."""
    outcomes = []
    for payload in payloads:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as connection:
            connection.settimeout(5)
            try:
                connection.connect(address)
                connection.sendall(payload)
                outcomes.append(f"sent, answered {connection.recv(64)!r}")
            except OSError as error:
                outcomes.append(f"refused: {type(error).__name__}")
    signal.signal(signal.SIGALRM, _timed_out)
    signal.alarm(5)  # the client waits for a challenge, without end if the peer never sends one
    try:
        with Client(address, family="AF_UNIX", authkey=b"a guessed secret") as client:
            client.send_bytes(hostile)
            outcomes.append("admitted with a guessed secret")
    except Exception as error:
        outcomes.append(f"client refused: {type(error).__name__}")
    finally:
        signal.alarm(0)
    return outcomes


def _timed_out(signum: int, frame: object) -> None:
    raise TimeoutError("no answer")


def attacker(uid: int | None, marker: Path, written: Path, deadline: float) -> str:
    """Fork an attacker (of user `uid`, or this one); what it saw, as JSON, once the sweep's
    first keeper listened (or the deadline passed)."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        try:
            os.close(read)
            if uid is not None:
                os.setgroups([])
                os.setgid(uid)
                os.setuid(uid)
            hostile = [pickle.dumps(Mkdir(str(marker))), pickle.dumps(([], written))]
            payloads = [struct.pack(form, len(p)) + p for p in hostile for form in ("!Q", "!i")]
            found: dict[str, list[str]] = {}
            while not found and time.monotonic() < deadline:
                found = {address: attack(address, payloads, hostile[0]) for address in keeper_addresses()}
                time.sleep(0.005)
            os.write(write, json.dumps(found).encode())
        finally:
            os._exit(0)
    os.close(write)
    with os.fdopen(read) as pipe:
        seen = pipe.read()
    os.waitpid(pid, 0)
    return seen


@pytest.mark.slow
@pytest.mark.parametrize("stranger", ["another user", "this user without the secret"])
def test_a_stranger_gets_nothing_run_or_written_by_a_sweeps_keepers(stranger: str, tmp_path: Path) -> None:
    if stranger == "another user" and os.geteuid() != 0:
        pytest.fail("acting as another user needs root (CI runs as root)")
    marker, written = tmp_path / "made-by-a-stranger", tmp_path / "written-for-a-stranger"
    command = ["sweep", "push", "--engine", "mujoco", "--workers", "2", "--out", str(tmp_path / "out"), *TINY_PUSH]
    sweep = subprocess.Popen(
        [sys.executable, "-m", "commands", *command],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        seen = json.loads(attacker(NOBODY if stranger == "another user" else None, marker, written, time.monotonic() + ATTACK_WINDOW))
    finally:
        _, errors = sweep.communicate(timeout=600)
    assert seen, "no keeper listened while the sweep ran: nothing was attacked"
    assert sweep.returncode == 0, errors
    assert not marker.exists(), f"a keeper unpickled a stranger's bytes: {seen}"
    assert not written.exists(), f"a keeper served a stranger's runs: {seen}"
    assert all("admitted" not in outcome for outcomes in seen.values() for outcome in outcomes), seen


@pytest.mark.slow
def test_a_local_clusters_scheduler_refuses_a_client_without_its_credentials(tmp_path: Path) -> None:
    from distributed.comm import connect
    from distributed.security import Security

    def unverified_tls(certificate: tuple[str, str] | None) -> ssl.SSLContext:  # a client that trusts any server
        context = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
        context.check_hostname, context.verify_mode = False, ssl.CERT_NONE
        if certificate is not None:
            context.load_cert_chain(*certificate)
        return context

    async def handshake(address: str, **arguments: object) -> None:
        comm = await connect(address, timeout=3, **arguments)
        await comm.close()

    own = Security.temporary()  # a certificate of its own making, not signed by the sweep's authority
    with open(tmp_path / "own.pem", "w") as pem:
        pem.write(own.tls_client_cert + own.tls_client_key)
    pool = DaskPool(workers=1)
    try:
        assert pool.client.scheduler is not None
        address = str(pool.client.scheduler.address)
        assert address.startswith("tls://")
        assert pool.client.submit(sum, [1, 2]).result() == 3  # the sweep's own client is served
        asyncio.run(handshake(address, **pool.client.security.get_connection_args("client")))  # and its credentials open the door
        attempts: list[tuple[str, dict[str, object]]] = [
            (address, {"ssl_context": unverified_tls(None)}),  # TLS without a certificate
            (address, {"ssl_context": unverified_tls((str(tmp_path / "own.pem"), str(tmp_path / "own.pem")))}),
            (address.replace("tls://", "tcp://"), {}),  # in the clear
        ]
        for stranger, arguments in attempts:
            with pytest.raises(OSError):  # refused at the handshake: the scheduler reads no message of it
                asyncio.run(handshake(stranger, **arguments))
    finally:
        pool.close()


def http_statuses(port: int) -> list[int]:
    """What a Dask node's HTTP port on this machine answers a stranger for what it serves by default:
    health, the cluster's identity, its info pages (workers' logs and call stacks) and metrics."""
    import urllib.error
    import urllib.request

    statuses = []
    for path in ("/health", "/json/identity.json", "/info/main/workers.html", "/metrics"):
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=5) as answer:
                statuses.append(answer.status)
        except urllib.error.HTTPError as error:
            statuses.append(error.code)
    return statuses


def test_a_local_clusters_http_ports_serve_a_stranger_nothing() -> None:
    """A scheduler and its workers listen for HTTP in the clear whether or not a dashboard is asked
    for; a LocalCluster's serve nothing there (404), while their TLS ports serve the sweep."""
    pool = DaskPool(workers=1)
    try:
        info = pool.client.scheduler_info()
        ports = [info["services"]["dashboard"], *(worker["services"]["dashboard"] for worker in info["workers"].values())]
        assert len(ports) == 2
        assert pool.client.submit(sum, [1, 2]).result() == 3
        for port in ports:
            assert http_statuses(port) == [404] * 4, port
    finally:
        pool.close()


def test_make_clusters_scheduler_and_workers_get_the_same_empty_routes() -> None:
    """`make cluster` starts Dask's own commands, which read their settings from the environment
    (DASK_A__B_C is a.b-c): it must export each of NO_HTTP_ROUTES, empty."""
    makefile = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    recipe = makefile.split("\ncluster:", 1)[1].split("\n\n", 1)[0]
    for key, routes in NO_HTTP_ROUTES.items():
        variable = "DASK_" + key.upper().replace(".", "__").replace("-", "_")
        assert routes == [] and f"{variable}='[]'" in recipe, variable
