"""`lida bench --flood RATE`: a certified peer floods the mind; does the realtime mind keep its pace?

The secure profile (deploy/secure/) on one router with access control from mind.toml, certificates
made for the run (`lida.deploy.certs`), the whole mind realtime under honcho. Once the mind runs, a peer
holding perception's own certificate puts RATE undecodable messages a second on perception's
step key, which it may publish on: every consumer of perception receives each one, counts it
invalid and drops it. Three runs: no flood; the flood; the flood with the router downsampling
what each link may put on a module's step key (Zenoh's `downsampling`, per link, to `LIMIT_HZ`).
Each run's largest tick lag per module comes from the health messages recorded while the flood
lasted, and how many flood messages got through from the consumers' `invalid` counts.

Downsampling is for realtime only: it drops a message that follows its key's previous one within
1/LIMIT_HZ s, and lockstep needs every message (a dropped one stops the mind at that tick).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

from lida.deploy.certs import make, profile, tls_client
from lida.launch import mind_env
from lida.recordings.reader import read
from services.runtime.paths import ROOT
from services.runtime.settings import Settings
from services.runtime.wiring import wiring
from services.runtime.zenoh_session import free_port_base

AGENT = "flood"
FLOODER = "perception"  # whose certificate the flooding peer holds
GARBAGE = b"\xc1 not an envelope"
LIMIT_HZ = 1000.0  # per link and step key: ten times the fastest step at rate 1, twice at rate 5
START_TIMEOUT_S = 90.0


@dataclass
class FloodRun:
    """One run of the mind beside (or without) a flood."""

    label: str
    rate: float
    sent: int = 0
    got_through: dict[str, int] = field(default_factory=dict)  # invalid messages counted, per consumer of the key
    lag: dict[str, int] = field(default_factory=dict)  # largest tick lag per module while it lasted
    cpu_s: float = 0.0  # the machine's busy CPU-seconds from the flood's start to the mind's end
    flooder_cpu_s: float = 0.0  # of which the flooding peer's (this process)
    rc: int | None = None
    folder: str = ""


def _downsampling(key: str) -> str:
    item = {
        "id": "step-rate",
        "flows": ["ingress"],
        "messages": ["put"],
        "rules": [{"key_expr": key, "freq": LIMIT_HZ}],
    }
    return f"  downsampling: [{json.dumps(item)}],"


def _flood(session: zenoh.Session, key: str, rate: float, stop: threading.Event, run: FloodRun) -> None:
    """Put `rate` messages a second on `key`, in bursts every millisecond, until `stop`."""
    publisher = session.declare_publisher(key, congestion_control=zenoh.CongestionControl.DROP)
    start = time.monotonic()
    while not stop.is_set():
        due = int((time.monotonic() - start) * rate)
        while run.sent < due:
            publisher.put(GARBAGE)
            run.sent += 1
        time.sleep(0.001)


def _busy_s() -> float:
    """CPU-seconds the whole machine has been busy (every core, every process: /proc/stat)."""
    fields = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def run_once(label: str, rate: float, ticks: int, limit: bool) -> FloodRun:
    """The realtime mind in the secure profile for `ticks`, flooded at `rate` a second (0: not at all)."""
    folder = Path(tempfile.mkdtemp(prefix="lida-flood-"))
    mind = wiring()
    certs = folder / "certs"
    make(certs, mind, [])
    port = free_port_base(1)
    key = f"lida/{AGENT}/{FLOODER}/step"
    router = profile("router.json5", folder, certs, port, _downsampling("lida/*/*/step") if limit else "")
    client = profile("client.json5", folder, certs, port)
    recording = folder / "run.mcap"
    settings = Settings(agent=AGENT, pacing="realtime", ticks=ticks, recording=str(recording),
                        store=str(folder / "store"), log_level="WARNING")
    env = mind_env(settings)
    result = FloodRun(label, rate, folder=str(folder))
    logs = {name: open(folder / f"{name}.log", "wb") for name in ("router", "mind")}  # noqa: SIM115
    procs = {
        "router": subprocess.Popen(
            [sys.executable, "-m", "lida.deploy.router", str(router), "--mind", "mind.toml"],
            cwd=ROOT,
            env=env,
            stdout=logs["router"],
            stderr=subprocess.STDOUT,
        )
    }
    stop, session, flooder = threading.Event(), None, None
    try:
        time.sleep(1.0)
        procs["mind"] = subprocess.Popen(
            [str(Path(sys.executable).with_name("honcho")), "start"],
            cwd=ROOT,
            env={**env, "ZENOH_CONFIG": str(client)},
            stdout=logs["mind"],
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        session = zenoh.open(tls_client(port, certs, FLOODER))
        started = threading.Event()
        watcher = session.declare_subscriber(f"lida/{AGENT}/sensory_memory/step", lambda _s: started.set())
        if not started.wait(START_TIMEOUT_S):
            raise RuntimeError(f"the mind did not start (logs in {folder})")
        watcher.undeclare()
        flood_from = _first_tick_now(recording)
        if rate > 0:
            flooder = threading.Thread(target=_flood, args=(session, key, rate, stop, result), daemon=True)
            flooder.start()
        busy, own = _busy_s(), time.process_time()
        result.rc = procs["mind"].wait(ticks / 1000 * 4 + START_TIMEOUT_S)
        result.cpu_s, result.flooder_cpu_s = _busy_s() - busy, time.process_time() - own
    finally:
        stop.set()
        if flooder is not None:
            flooder.join(5)
        if session is not None:
            session.close()
        for proc in procs.values():
            if proc.poll() is None:
                proc.terminate()
                proc.wait(15)
    result.lag, result.got_through = _health(recording, flood_from)
    return result


def _first_tick_now(recording: Path) -> int:
    """The newest tick recorded so far (the flood starts after it)."""
    try:
        return max((r.message.tick for r in read(recording, tolerate_truncation=True)), default=0)
    except Exception:  # noqa: BLE001 - caught mid-write: from the start, then
        return 0


def _health(recording: Path, since: int) -> tuple[dict[str, int], dict[str, int]]:
    """Each module's largest tick lag in the health it sent after tick `since`, and its last invalid count."""
    lag: dict[str, int] = {}
    invalid: dict[str, int] = {}
    for r in read(recording):
        if r.topic.endswith("/health") and r.message.tick >= since:
            src, body = r.message.src, r.message.body
            lag[src] = max(lag.get(src, 0), int(body["tick_lag"]))
            invalid[src] = int(body["invalid"])
    return lag, invalid


def flood(rate: float, ticks: int) -> dict[str, Any]:
    """The three runs, printed as they come."""
    consumers = [m for m in wiring().names if any(i.module == FLOODER for i in wiring()[m].inputs)]
    print(
        f"realtime grip, {ticks} ticks, secure profile on one router; a peer with {FLOODER}'s certificate puts "
        f"{rate:.0f} undecodable messages a second on lida/{AGENT}/{FLOODER}/step (its own key; consumed by "
        f"{', '.join(consumers)})",
        flush=True,
    )
    report: dict[str, Any] = {}
    for label, r, limit in (
        ("no flood", 0.0, False),
        ("flood", rate, False),
        (f"flood, router downsampling each link's step keys to {LIMIT_HZ:.0f}/s", rate, True),
    ):
        run = run_once(label, r, ticks, limit)
        report[label] = run.__dict__
        through = {m: run.got_through.get(m, 0) for m in consumers}
        print(
            f"  {label}: sent {run.sent}, counted invalid by {through}; largest lag "
            f"{max(run.lag.values(), default=0)} ticks ({', '.join(f'{m} {g}' for m, g in run.lag.items())}); "
            f"machine busy {run.cpu_s:.1f} CPU-s, the flooder's {run.flooder_cpu_s:.1f}; rc {run.rc}",
            flush=True,
        )
    return report
