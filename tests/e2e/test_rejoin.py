"""A module killed with SIGKILL and started again by hand, as an operator would, outside honcho.

Realtime: the others run on; the new process joins at the current tick (its first step is at
the clock's tick, not 0), within about a second, and the SMS's long-term memory is intact.
Lockstep: the others wait and say for whom, go on when it is back, and stop cleanly when asked.
The processes are started one by one from the Procfile's lines (honcho would stop the whole set
when one dies); a Listener stands in for the recorder so every message's arrival time is known.

Recipes run: none: the Procfile's lines started one by one, as an operator would.
"""

from __future__ import annotations

import re
import sqlite3
import time
from pathlib import Path

import pytest

from services.runtime.envelope import Message
from services.runtime.trust import HORIZON
from tests.support.mind import START_TIMEOUT_S, Mind

pytestmark = pytest.mark.e2e

# every module of the mind but the clock (a new sim is a new world; docs/faults.md), the SMS last:
# its long-term memory is checked across the kill
REJOINERS = ("sensory_memory", "perception", "workspace", "global_workspace", "procedural", "sms")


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
        mind.start_all()
        mind.wait(lambda: mind.clock_tick() >= 3000, START_TIMEOUT_S, "the realtime mind to reach tick 3000")
        for victim in REJOINERS:
            mind.kill(victim)
            # a module comes back past HORIZON: its first clock is a late one, held until the next agrees,
            # and the data that come before it cannot be judged by a time it does not have yet (rule 6)
            back_at = max(mind.clock_tick() + 500, HORIZON + 1000)
            mind.wait(lambda: mind.clock_tick() >= back_at, 30, "the others to run on")  # noqa: B023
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
        # the mind's modules took the new incarnations' seqs from 0 and counted nothing invalid
        for module in REJOINERS:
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
        mind.start_all()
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
