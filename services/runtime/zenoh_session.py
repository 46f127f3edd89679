"""The one place that builds a Zenoh config: every process opens its session here.

Default: peer mode on loopback, multicast scouting off (unreliable in containers and
CI), each module of the mind listening on its own port (base + its place in
mind.toml) and connecting to all the others, so the mesh needs no router and no
start-up order. ZENOH_CONFIG replaces all of this with a json5 file: endpoints,
mode, routers, TLS and access control for deployments over several machines.

Every process runs Zenoh's tasks on one runtime (ONE_RUNTIME) unless ZENOH_RUNTIME says
otherwise: Zenoh's default spreads them over runtimes of their own (accepting, the network,
receiving, sending), so a lone message crosses more threads before it reaches the callback.
On two cores shared by nine processes that costs more than it gives. Measured in lockstep
(grip, 5,000 ticks, runs of the two alternated in one session): 1,795-2,085 ticks/s against
1,620-1,951 at Zenoh's default, and less CPU in each of the 4 pairs; in realtime at rate 1 no
difference beyond the noise (0.75-0.87 against 0.77-0.78 CPU-s per simulated second).
"""

from __future__ import annotations

import json
import logging
import os
import random
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path

import zenoh

from .settings import Settings

log = logging.getLogger(__name__)

#: How often a process still opening its session looks for a stop, and says what it waits for.
OPEN_POLL_S = 0.1
OPEN_SAY_S = 3.0

# Zenoh's runtimes handed over to its `app` runtime (zenoh-runtime's ZENOH_RUNTIME syntax); read once,
# when a process first opens a session.
ONE_RUNTIME = "(rx: (handover: app), tx: (handover: app), acc: (handover: app), net: (handover: app))"


def free_port_base(count: int) -> int:
    """A base with `count` consecutive free ports on loopback (for tests and benchmarks of whole minds).

    It stays below the ephemeral range (32768 and up on Linux): an outgoing connection takes an
    ephemeral port, so a listener chosen there can collide with one opened a moment later.
    """
    rng = random.Random()
    for _ in range(200):
        base = rng.randrange(20000, 32000 - count)
        try:
            for port in range(base, base + count):
                with socket.socket() as probe:
                    probe.bind(("127.0.0.1", port))
        except OSError:
            continue
        return base
    raise RuntimeError(f"no {count} consecutive free ports between 20000 and 32000")


def mesh_ports(settings: Settings, names: list[str]) -> dict[str, int]:
    """Each process's listening port in the default loopback mesh."""
    return {name: settings.zenoh_port + index for index, name in enumerate(names)}


def config(settings: Settings, process: str, names: list[str]) -> zenoh.Config:
    """The session config of one process; `names` lists every process of the mesh."""
    if settings.zenoh_config:
        return from_file(settings.zenoh_config, process)
    ports = mesh_ports(settings, names)
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    listen = [f"tcp/127.0.0.1:{ports[process]}"] if process in ports else []
    # Zenoh's default holds zenoh.open half a second for scouting (`scouting/delay`), which with
    # multicast off finds nothing: without it a process started again rejoins in well under a
    # second, and the start-up barrier (alive tokens) says when the mind is there.
    conf.insert_json5("scouting/delay", "0")
    connect = [f"tcp/127.0.0.1:{port}" for name, port in ports.items() if name != process]
    conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    # An observer outside the mesh (a bench's, a test's) is in no barrier: it tries every 50 ms, so it
    # is connected to a process within 50 ms of its listening, before that process's barrier passes.
    retry_max = 500 if listen else 50
    conf.insert_json5(
        "connect/retry", f'{{"period_init_ms": 50, "period_max_ms": {retry_max}, "period_increase_factor": 2}}'
    )
    return conf


class SessionError(RuntimeError):
    """The session could not be opened; the message says why and what to set."""


#: Written in a ZENOH_CONFIG file, this is replaced by the process's name: one file serves every process
#: of a host, each showing its own certificate (deploy/secure/client.json5: `certs/{process}.pem`).
PROCESS = "{process}"


def from_file(path: str, process: str) -> zenoh.Config:
    """A ZENOH_CONFIG file as `process` reads it: every `{process}` in it replaced by the process's name."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise SessionError(f"ZENOH_CONFIG={path}: cannot read it ({exc.strerror})") from None
    return zenoh.Config.from_json5(text.replace(PROCESS, process))


def one_runtime() -> None:
    """Zenoh's tasks on one runtime in this process, unless ZENOH_RUNTIME says otherwise (before its first session)."""
    os.environ.setdefault("ZENOH_RUNTIME", ONE_RUNTIME)


class Interrupted(Exception):  # noqa: N818 - what happened, not an error
    """A stop (SIGTERM, SIGINT) came while the session was still opening: the process ends cleanly."""


def open_session(
    settings: Settings, process: str, names: list[str], stopping: Callable[[], bool] = lambda: False
) -> zenoh.Session:
    """Open this process's session; a taken port is a SessionError that says what to do.

    `stopping` is polled while Zenoh opens: a client whose router is down (or at a wrong
    address) waits in zenoh.open without end, and a signal handler runs only when the main
    thread is in Python, so the open runs on a thread of its own and the main thread watches.
    """
    one_runtime()
    try:
        return _open(config(settings, process, names), process, stopping)
    except zenoh.ZError as exc:
        if "Address already in use" not in str(exc):
            raise
        where = settings.zenoh_config or f"port {mesh_ports(settings, names).get(process)} of the loopback mesh"
        raise SessionError(
            f"{process}: cannot listen on {where}: the address is in use (another mind on this machine?); "
            f"give this mind its own ports with LIDA_ZENOH_PORT (the mesh takes {len(names)} from it) "
            "or its own ZENOH_CONFIG"
        ) from None


def _open(conf: zenoh.Config, process: str, stopping: Callable[[], bool]) -> zenoh.Session:
    """zenoh.open on a helper thread; Interrupted if `stopping()` turns true first."""
    outcome: dict[str, object] = {}

    def opening() -> None:
        try:
            outcome["session"] = zenoh.open(conf)
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread as it is
            outcome["error"] = exc

    worker = threading.Thread(target=opening, name=f"{process}-zenoh-open", daemon=True)
    worker.start()
    say_at = time.monotonic() + OPEN_SAY_S
    while worker.is_alive():
        worker.join(OPEN_POLL_S)
        if stopping():
            # The helper may stay blocked in Zenoh; as a daemon thread it does not hold the exit up.
            raise Interrupted(f"{process}: stopped while opening its session")
        if time.monotonic() >= say_at:
            log.info("%s: waiting for Zenoh to connect (%s)", process, _endpoints(conf))
            say_at = time.monotonic() + OPEN_SAY_S
    if "error" in outcome:
        raise outcome["error"]  # type: ignore[misc]
    return outcome["session"]  # type: ignore[return-value]


def _endpoints(conf: zenoh.Config) -> str:
    """What a waiting session waits for, as a person would name it: its mode and the endpoints it connects to."""
    try:
        mode, endpoints = conf.get_json("mode"), conf.get_json("connect/endpoints")
    except Exception:  # noqa: BLE001 - a config without them: say what is known
        return "its configured endpoints"
    return f"{json.loads(mode)} of {', '.join(json.loads(endpoints)) or 'no endpoint'}"


def open_watcher(settings: Settings, name: str, names: list[str]) -> zenoh.Session:
    """A read-only session on a mind (lida top, the Foxglove bridge): it connects to every process
    of the mesh and listens on none of their ports, over a ZENOH_CONFIG too; `name` must not be
    one of `names`. It declares nothing: the mind neither waits for it nor notices it."""
    conf = config(settings, name, names)
    conf.insert_json5("listen/endpoints", "[]")
    one_runtime()
    return zenoh.open(conf)
