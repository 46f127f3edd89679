"""Start real processes of a mind for tests: free ports, env, clean shutdown."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from services.runtime.zenoh_session import free_port_base  # noqa: F401 - the tests take it from here

ROOT = Path(__file__).resolve().parents[2]


def mind_env(port_base: int, **extra: str) -> dict[str, str]:
    """The environment of a test mind's processes."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("LIDA_")}
    env.update({"LIDA_ZENOH_PORT": str(port_base), "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(ROOT)})
    env.update(extra)
    return env


def unreachable_router(folder: Path) -> Path:
    """A client config (as deploy/client.json5, waiting without end) whose router is not there."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    config = folder / "client.json5"
    endpoint = json.dumps([f"tcp/127.0.0.1:{port}"])
    config.write_text(f'{{ mode: "client", connect: {{ endpoints: {endpoint}, timeout_ms: -1 }}, '
                      "scouting: { multicast: { enabled: false } } }")
    return config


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


def stop_gently(proc: subprocess.Popen, timeout: float = 30.0) -> int:
    """SIGTERM one process (if still running) and its exit code; its process group is SIGKILLed after `timeout`."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.kill()
        return proc.wait(10)


def env_of(pid: int) -> dict[str, str]:
    """A running process's environment ({} if it is gone): tells one test's mind from another's."""
    try:
        raw = Path(f"/proc/{pid}/environ").read_bytes()
    except OSError:
        return {}
    return dict(item.split("=", 1) for item in raw.decode(errors="replace").split("\0") if "=" in item)


def messages_so_far(recording: Path) -> int:
    """Messages in a recording still being written (its header alone, the schemas, is tens of kB)."""
    from lida.recordings.reader import read  # noqa: PLC0415 - only the tests that watch a recording need it

    if not recording.exists():
        return 0
    try:
        return sum(1 for _ in read(recording, tolerate_truncation=True))
    except Exception:  # caught mid-write: count again on the next poll
        return 0


def start(command: str, env: dict[str, str], log: Path) -> tuple[subprocess.Popen, list[tuple[float, str]]]:
    """Run a Procfile line (through bash, as honcho does) in its own session; its output lines, timed, as they come."""
    from tests.support.mind import keep_lines  # noqa: PLC0415 - mind imports this module

    proc = subprocess.Popen(["bash", "-c", command], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, start_new_session=True)
    lines: list[tuple[float, str]] = []
    threading.Thread(target=keep_lines, args=(proc, lines, log), daemon=True).start()
    return proc, lines


def wait_for_line(lines: list[tuple[float, str]], text: str, timeout: float, name: str) -> None:
    """Until a line containing `text` has come (AssertionError with the output after `timeout`)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if any(text in line for _, line in list(lines)):
            return
        time.sleep(0.05)
    raise AssertionError(f"{name} never said {text!r}:\n" + "".join(line for _, line in lines)[-2000:])


def stop_timed(proc: subprocess.Popen, signum: int) -> tuple[float, int]:
    """Send `signum`; (seconds until the process was gone, its exit code)."""
    sent = time.monotonic()
    proc.send_signal(signum)
    try:
        code = proc.wait(30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return float("inf"), -9
    return time.monotonic() - sent, code


def stopped_once_said(command: str, env: dict[str, str], log: Path, said: str, signum: int,
                      before: tuple[int, str] | None = None) -> tuple[float, int]:
    """Start a Procfile line, wait until it says `said` (and, with `before`, send that signal and wait until
    it says that text), then send `signum`: (seconds until it was gone, its exit code)."""
    proc, lines = start(command, env, log)
    try:
        wait_for_line(lines, said, 60, log.stem)
        if before is not None:
            proc.send_signal(before[0])
            wait_for_line(lines, before[1], 30, log.stem)
        return stop_timed(proc, signum)
    finally:
        if proc.poll() is None:
            proc.kill()
