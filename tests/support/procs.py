"""Start real processes of a mind for tests: free ports, env, clean shutdown."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

from services.runtime.zenoh_session import free_port_base  # noqa: F401 - the tests take it from here

ROOT = Path(__file__).resolve().parents[2]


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
