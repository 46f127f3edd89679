"""A module killed with SIGKILL and started again by hand, as an operator would, outside honcho.

Realtime: the others run on; the new process joins at the current tick (its first step is at
the clock's tick, not 0), within about a second, and the SMS's long-term memory is intact.
Lockstep: the others wait and say for whom, go on when it is back, and stop cleanly when asked.
The processes are started one by one from the Procfile's lines (honcho would stop the whole set
when one dies); a Listener stands in for the recorder so every message's arrival time is known.
"""

from __future__ import annotations

import re
import signal
import sqlite3
import subprocess
import threading
import time
from pathlib import Path

import pytest

from services.runtime.envelope import Message
from services.runtime.settings import from_env
from services.runtime.wiring import wiring
from tests.support.listener import Listener
from tests.support.procs import ROOT, free_port_base, mind_env

pytestmark = pytest.mark.e2e

START_TIMEOUT_S = 120.0


def _procfile() -> dict[str, str]:
    entries = [line.partition(":") for line in (ROOT / "Procfile").read_text().splitlines() if line.strip()]
    return {name.strip(): command.strip() for name, _, command in entries}


class Mind:
    """The mind's processes, each started from its Procfile line; the recorder's place is a Listener."""

    def __init__(self, folder: Path, **env: str) -> None:
        self.folder = folder
        self.env = mind_env(free_port_base(9), LIDA_STORE=str(folder / "store"), LIDA_AGENT="rejoin", **env)
        self.commands = {n: c for n, c in _procfile().items() if n != "recorder"}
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
        threading.Thread(target=_keep, args=(proc, lines, self.folder / f"{name}.{self.starts[name]}.log"),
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


def _keep(proc: subprocess.Popen, lines: list[tuple[float, str]], log: Path) -> None:
    """Copy a process's output to its log, keeping each line with the monotonic time it came."""
    with open(log, "w") as out:
        for raw in proc.stdout:
            line = raw.decode(errors="replace")
            lines.append((time.monotonic(), line))
            out.write(line)
            out.flush()


def _memory(store: Path) -> tuple[str, set[tuple]]:
    """The SMS's long-term memory: its integrity check and every row of every table."""
    db = sqlite3.connect(f"file:{store / 'sms.sqlite'}?mode=ro", uri=True, timeout=30)
    try:
        tables = [r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
        rows = {(table, *row) for table in tables for row in db.execute(f"SELECT * FROM {table}")}  # noqa: S608
        return db.execute("PRAGMA integrity_check").fetchone()[0], rows
    finally:
        db.close()


def _first_from(mind: Mind, module: str, since: float, channel: str = "") -> tuple[float, Message]:
    """The first message (on `channel`, or any) `module` published after monotonic `since`, and its arrival."""

    def found() -> list[tuple[float, Message]]:
        return [(at, m) for at, m in mind.listener.since(since) if m.src == module and m.key.endswith(channel)]

    if not mind.listener.wait_for(lambda: bool(found()), 30):
        raise AssertionError(f"no {channel or 'message'} from {module} in 30 s; its log:\n{mind.log(module)[-3000:]}")
    return found()[0]


def test_a_killed_module_started_again_rejoins_a_realtime_mind_at_the_current_tick(tmp_path):
    mind = Mind(tmp_path, LIDA_PACING="realtime", LIDA_TICKS="0")
    figures = []
    try:
        for name in mind.commands:
            mind.start(name)
        mind.wait(lambda: mind.clock_tick() >= 3000, START_TIMEOUT_S, "the realtime mind to reach tick 3000")
        for victim in ("procedural", "sms"):
            mind.kill(victim)
            gone_at = mind.clock_tick()
            mind.wait(lambda: mind.clock_tick() >= gone_at + 500, 30, "the others to run on")  # noqa: B023
            memory_before = _memory(mind.folder / "store") if victim == "sms" else None
            tick_at_start = mind.clock_tick()
            started = mind.start(victim)
            joined_at, line = mind.said(victim, "joining a running mind at tick")
            joined_tick = int(re.search(r"at tick (\d+)", line).group(1))
            arrived, first = _first_from(mind, victim, started)
            figures.append((victim, joined_at - started, tick_at_start, joined_tick, arrived - started, first.key))
            assert joined_tick >= tick_at_start, f"{victim} joined at {joined_tick}, the mind was at {tick_at_start}"
            assert first.tick >= tick_at_start and first.seq == 0, first
            assert "Traceback" not in mind.log(victim)
            # it goes on stepping with the mind: its health counts nothing invalid
            _, health = _first_from(mind, victim, arrived, "/health")
            assert health.body["invalid"] == 0
            assert health.body["tick"] >= tick_at_start
            if memory_before is not None:
                integrity, rows = _memory(mind.folder / "store")
                assert integrity == "ok"
                assert memory_before[1] <= rows, "the SMS's long-term memory lost rows across the kill"
        # the mind's other modules took the new incarnations' seqs from 0 and counted nothing invalid
        for module in ("sensory_memory", "perception", "workspace", "global_workspace"):
            last = mind.last(f"/{module}/health")
            assert last is not None and last.body["invalid"] == 0, (module, last and last.body)
        codes = mind.stop()
    finally:
        mind.close()
    print("\nvictim      joined_s  mind_tick_at_start  joined_at_tick  first_message_s  first_message")
    for victim, seconds, at, tick, first_s, key in figures:
        print(f"{victim:<11} {seconds:8.3f}  {at:18d}  {tick:14d}  {first_s:15.3f}  {key.split('/', 2)[2]}")
    assert set(codes.values()) == {0}, codes
    for victim, seconds, *_ in figures:
        assert seconds < 5.0, f"{victim} took {seconds:.2f} s to rejoin"


def test_lockstep_waits_for_a_killed_module_says_for_whom_and_goes_on_when_it_is_back(tmp_path):
    mind = Mind(tmp_path, LIDA_PACING="lockstep", LIDA_TICKS="0")
    try:
        for name in mind.commands:
            mind.start(name)
        mind.wait(lambda: mind.through() >= 1500, START_TIMEOUT_S, "the lockstep mind to reach tick 1500")
        mind.kill("procedural")
        time.sleep(1.0)
        stalled = mind.through()
        time.sleep(6.0)  # past the 5 s after which a waiting module says what it waits for
        assert mind.through() == stalled, "lockstep went on without procedural"
        waiting = [n for n in mind.commands if n != "procedural" and "procedural not running" in mind.log(n)]
        assert waiting, "no module said it was waiting for procedural"
        mind.start("procedural")
        mind.wait(lambda: mind.through() >= stalled + 1000, 60, "lockstep to go on with procedural back")
        joined = mind.log("procedural")
        assert "joining a running mind at tick" in joined, joined[-2000:]
        # stop cleanly when asked, even while a module is missing
        mind.kill("sms")
        time.sleep(1.0)
        codes = mind.stop()
    finally:
        mind.close()
    print(f"\nlockstep stalled at sim through {stalled}; waiting said by {', '.join(waiting)}; went on; stop: {codes}")
    assert set(codes.values()) == {0}, codes
