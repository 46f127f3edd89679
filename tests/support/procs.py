"""Start real processes of a mind for tests: free ports, env, clean shutdown."""

from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def free_port_base(count: int) -> int:
    """A base port with `count` consecutive free ports on loopback, below the ephemeral range.

    Outgoing connections take ephemeral ports (32768 and up here), so a listener chosen there
    can collide with one opened a moment later; 20000-32000 is left to listeners.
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
    raise RuntimeError("no free port range")


def mind_env(port_base: int, **extra: str) -> dict[str, str]:
    """The environment of a test mind's processes."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("LIDA_")}
    env.update({"LIDA_ZENOH_PORT": str(port_base), "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(ROOT)})
    env.update(extra)
    return env


def start_module(name: str, target: str, env: dict[str, str], log: Path) -> subprocess.Popen:
    """Start `target` ("pkg.mod:Class" core) as module `name`, logging to `log`."""
    module, _, cls = target.partition(":")
    code = f"from services.runtime.service import run; from {module} import {cls}; run({name!r}, {cls})"
    out = open(log, "wb")  # noqa: SIM115 - closed with the process
    return subprocess.Popen([sys.executable, "-c", code], env=env, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT)


def stop_all(procs: list[subprocess.Popen], timeout: float = 8.0) -> list[int]:
    """SIGTERM every process, as honcho does, and collect exit codes (SIGKILL after timeout)."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(timeout))
        except subprocess.TimeoutExpired:
            p.kill()
            codes.append(p.wait())
    return codes
