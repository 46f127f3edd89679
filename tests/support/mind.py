"""A mind whose processes a test starts one by one from the Procfile's lines, to kill and start again.

Honcho would stop the whole set when one process dies; an operator restarting a module by hand
starts its Procfile line again. A Listener stands in for the recorder, so every message's arrival
time is known, and each process's output lines are kept with the time they came.
"""

from __future__ import annotations

import signal
import subprocess
import threading
import time
from pathlib import Path

from services.runtime.envelope import Message
from services.runtime.settings import from_env
from services.runtime.wiring import wiring
from tests.support.listener import Listener
from tests.support.procs import ROOT, free_port_base, mind_env

START_TIMEOUT_S = 120.0


def procfile(name: str = "Procfile") -> dict[str, str]:
    """Process name -> command line, from a Procfile of the checkout."""
    entries = [line.partition(":") for line in (ROOT / name).read_text().splitlines() if line.strip()]
    return {name.strip(): command.strip() for name, _, command in entries}


class Mind:
    """The mind's processes, each started from its Procfile line; the recorder's place is a Listener."""

    def __init__(self, folder: Path, procfile_name: str = "Procfile", **env: str) -> None:
        self.folder = folder
        self.env = mind_env(free_port_base(9), LIDA_STORE=str(folder / "store"), LIDA_AGENT="rejoin", **env)
        self.commands = {n: c for n, c in procfile(procfile_name).items() if n != "recorder"}
        self.procs: dict[str, subprocess.Popen] = {}
        self.starts: dict[str, int] = {}
        self.lines: dict[tuple[str, int], list[tuple[float, str]]] = {}
        settings = from_env(self.env)
        self.listener = Listener(settings, wiring(settings.mind_path()).processes)

    def start(self, name: str) -> float:
        """Start `name` as its Procfile line does; the monotonic time it was started."""
        self.starts[name] = self.starts.get(name, 0) + 1
        at = time.monotonic()
        proc = subprocess.Popen(["bash", "-c", self.commands[name]], cwd=ROOT, env=self.env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, start_new_session=True)
        self.procs[name] = proc
        lines = self.lines[(name, self.starts[name])] = []
        threading.Thread(target=keep_lines, args=(proc, lines, self.folder / f"{name}.{self.starts[name]}.log"),
                         daemon=True).start()
        return at

    def said(self, name: str, text: str, timeout: float = 30.0) -> tuple[float, str]:
        """(monotonic time, line) of the first line of `name`'s latest process containing `text`."""
        lines = self.lines[(name, self.starts[name])]
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            found = [(at, line) for at, line in list(lines) if text in line]
            if found:
                return found[0]
            time.sleep(0.02)
        raise AssertionError(f"{name} did not say {text!r} in {timeout} s; its log:\n{self.log(name)[-3000:]}")

    def start_all(self) -> None:
        """Start every process of the mind, in the Procfile's order."""
        for name in self.commands:
            self.start(name)

    def kill(self, name: str) -> None:
        proc = self.procs[name]
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(10) == -signal.SIGKILL

    def log(self, name: str, run: int | None = None) -> str:
        return (self.folder / f"{name}.{run or self.starts[name]}.log").read_text(errors="replace")

    def stop(self) -> dict[str, int]:
        """SIGTERM every live process, as honcho would; their exit codes."""
        live = {n: p for n, p in self.procs.items() if p.poll() is None}
        for p in live.values():
            p.send_signal(signal.SIGTERM)
        codes = {}
        for name, p in live.items():
            try:
                codes[name] = p.wait(15)
            except subprocess.TimeoutExpired:
                p.kill()
                codes[name] = p.wait()
        return codes

    def close(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
        self.listener.close()

    # ----- what the mind did, from the listener ------------------------------
    def last(self, suffix: str) -> Message | None:
        messages = self.listener.on(suffix)
        return messages[-1] if messages else None

    def clock_tick(self) -> int:
        last = self.last("/sim/clock")
        return last.tick if last else -1

    def through(self) -> int:
        last = self.last("/sim/watermark")
        return last.body["through"] if last else -1

    def wait(self, predicate, timeout: float, what: str) -> None:  # noqa: ANN001
        assert self.listener.wait_for(predicate, timeout), f"timed out waiting for {what}"


def keep_lines(proc: subprocess.Popen, lines: list[tuple[float, str]], log: Path) -> None:
    """Copy a process's output to its log, keeping each line with the monotonic time it came."""
    with open(log, "w") as out:
        for raw in proc.stdout:
            line = raw.decode(errors="replace")
            lines.append((time.monotonic(), line))
            out.write(line)
            out.flush()


