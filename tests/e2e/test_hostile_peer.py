"""A hostile peer on the mesh of a realtime mind cannot hijack its time (PROTOCOL.md 2.3, rules 5-9).

The attack a user reported: one `sim/clock` stamped 2**40 plus schema-valid mutants of real
messages made every realtime module race to millions of ticks and the SMS flood motor commands.
Here a peer that is no process of the mind (`tests/support/hostile.py`) joins the loopback mesh
of a real `lida run` mind under way, learns its messages and sends a counted attack; the run must
go on as if nothing had happened, each module counting exactly the forgeries on the keys it
consumes as invalid.

Run with -s to see the table of messages sent and counted per module.

Recipes run: none: an attack, not a use.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import pytest

from lida.recordings.reader import Recorded, metadata, read
from services.runtime.wiring import Wiring, wiring
from tests.support.hostile import HostilePeer, emptied, nan_in
from tests.support.procs import ROOT, env_of, free_port_base, messages_so_far, mind_env

pytestmark = pytest.mark.e2e

TICKS = 20000  # 20 s at rate 1: the attack at about tick 5000-8000 leaves 10 s or more to see what it did
ATTACK_AT = 5000  # clock tick at which the peer attacks
MARGIN = 1000  # ticks a module may be stamped past the sim's last clock (it runs at most 50 ahead)
BIG = 2**40
# The SMS's first motor plan can take seconds (it imports filterpy/scipy on first use; seen before any
# attack, with or without a peer on the mesh): the attack waits for this many motor commands, so that
# their rate before it can be measured.
MOTORS_BEFORE = 60


def _pids_of(pattern: str) -> list[int]:
    out = subprocess.run(["pgrep", "-f", "--", pattern], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]




def _attack(peer: HostilePeer, prefix: str, clock_key: str) -> None:
    """The counted attack: each forgery breaks one rule, and none may be taken."""
    sensors, motor = f"{prefix}/sim/sensors", f"{prefix}/sms/motor"
    broadcast, dorsal = f"{prefix}/global_workspace/broadcast", f"{prefix}/sensory_memory/dorsal"
    inf = math.inf

    # The clock: one stamped 2**40 with a valid body and the next seq (the reported attack), and its mutants.
    peer.forge_clock(clock_key, BIG)
    peer.repeat(clock_key)
    peer.mutate(clock_key, "rate NaN", nan_in(["rate"]))
    peer.mutate(clock_key, "rate +inf", nan_in(["rate"], inf))
    peer.mutate(clock_key, "rate -inf", nan_in(["rate"], -inf))
    peer.mutate(clock_key, "emptied body", emptied)
    peer.regress(clock_key)
    peer.impersonate(clock_key, "sms")

    # The sim's frames (sensory memory consumes them).
    tick = peer.latest(sensors).tick
    peer.repeat(sensors)
    peer.restamp(sensors, BIG)
    peer.restamp(sensors, tick + 10**6)
    peer.impersonate(sensors, "perception")
    peer.mutate(sensors, "aperture NaN", nan_in(["aperture"]))
    peer.mutate(sensors, "joint1 +inf", nan_in(["joints", "joint1"], inf))
    peer.mutate(sensors, "wrist_force[0] -inf", nan_in(["wrist_force", 0], -inf))
    peer.mutate(sensors, "emptied body", emptied)
    peer.regress(sensors)

    # The SMS's motor commands (the sim consumes them).
    tick = peer.latest(motor).tick
    peer.repeat(motor)
    peer.restamp(motor, tick + 10**6)
    peer.restamp(motor, BIG)
    peer.impersonate(motor, "sim")
    peer.mutate(motor, "commands[0].value NaN", nan_in(["commands", 0, "value"]))
    peer.mutate(motor, "commands[0].value +inf", nan_in(["commands", 0, "value"], inf))
    peer.mutate(motor, "emptied body", emptied)
    peer.regress(motor)

    # The broadcast (perception, workspace, procedural and the SMS consume it).
    tick = peer.latest(broadcast).tick
    peer.repeat(broadcast)
    peer.restamp(broadcast, BIG)
    peer.restamp(broadcast, tick + 10**6)
    peer.impersonate(broadcast, "workspace")
    peer.mutate(broadcast, "coalition.activation NaN", nan_in(["coalition", "activation"]))
    peer.mutate(broadcast, "emptied body", emptied)
    peer.regress(broadcast)

    # Sensory memory's dorsal stream (the SMS consumes it).
    tick = peer.latest(dorsal).tick
    peer.restamp(dorsal, tick + 10**6)
    peer.mutate(dorsal, "values.joint1 -inf", nan_in(["values", "joint1"], -inf))
    peer.repeat(dorsal)


def _consumed(mind: Wiring, module: str, prefix: str, clock_key: str) -> set[str]:
    """The keys `module` subscribes to in realtime: its producers' step keys, and the clock unless it is the clock."""
    keys = {f"{prefix}/{producer}/step" for producer in mind[module].producers}
    if module != mind.clock:
        keys.add(clock_key)
    return keys


def _logged_kinds(output: str) -> dict[str, set[tuple[str, str]]]:
    """(key, kind) of each 'dropped invalid message' warning, per module (logged once per key and kind)."""
    found: dict[str, set[tuple[str, str]]] = defaultdict(set)
    for m in re.finditer(r"WARNING (\w+): \w+: dropped invalid message on (\S+) \((\w+)\)", output):
        found[m.group(1)].add((m.group(2), m.group(3)))
    return found


def test_a_hostile_peer_cannot_hijack_a_realtime_mind(tmp_path):
    started = time.monotonic()
    mind = wiring(ROOT / "mind.toml")
    agent = f"hostile{os.getpid() % 100000}"
    prefix, clock_key = f"lida/{agent}", f"lida/{agent}/{mind.clock}/clock"
    recording, log = tmp_path / "run.mcap", tmp_path / "honcho.log"
    base = free_port_base(len(mind.processes) + 1)
    env = mind_env(base, LIDA_PACING="realtime", LIDA_TICKS=str(TICKS), LIDA_RATE="1",
                   LIDA_RECORDING=str(recording), LIDA_AGENT=agent)
    lida = Path(sys.executable).with_name("lida")
    with open(log, "wb") as out:
        honcho = subprocess.Popen([str(lida), "run"], env=env, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
                                  start_new_session=True)
    peer: HostilePeer | None = None
    before: dict[str, int] = {}
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and messages_so_far(recording) <= 150 and honcho.poll() is None:
            time.sleep(0.5)  # the mind is under way
        assert honcho.poll() is None, log.read_text()[-3000:]
        peer = HostilePeer(prefix, [base + i for i in range(len(mind.processes))])
        motor = f"{prefix}/sms/motor"
        needed = [clock_key, *(f"{prefix}/{k}" for k in
                               ("sim/sensors", "sms/motor", "global_workspace/broadcast", "sensory_memory/dorsal"))]

        def ready() -> bool:
            clock = peer.latest(clock_key)
            return (clock is not None and clock.tick >= ATTACK_AT and all(peer.latest(k) for k in needed)
                    and peer.heard[motor] >= MOTORS_BEFORE and all(m in peer.health for m in mind.names))

        assert peer.wait_for(ready, 40), (
            "before any attack, the mind did not get going (the SMS's first motor plan stalled?): "
            f"the peer heard {dict(peer.heard)}"
        )
        peer.declare(needed)
        time.sleep(1.0)  # let the routes to the mind's subscribers settle
        before = {m: peer.health[m].body["invalid"] for m in mind.names}
        attack_tick = peer.latest(clock_key).tick
        _attack(peer, prefix, clock_key)
        attack_done = peer.latest(clock_key).tick
        honcho.wait(timeout=60)  # the run ends by itself at TICKS
        time.sleep(0.2)
    finally:
        if honcho.poll() is None:
            os.killpg(honcho.pid, signal.SIGKILL)
        for pid in _pids_of("-m (sim|services|recorder)"):
            if env_of(pid).get("LIDA_AGENT") == agent:
                os.kill(pid, signal.SIGKILL)
        if peer is not None:
            peer.close()
    output = log.read_text(errors="replace")
    records = list(read(recording))
    forged = {sig for s in peer.sent if s.kind != "seq" or s.what != "a copy of a real message" for sig in s.signatures}
    copies = Counter(s.signature for s in peer.sent if s.what == "a copy of a real message")

    def real(r: Recorded) -> bool:
        m = r.message
        return (r.topic, m.src, m.seq, m.tick) not in forged

    hostile_at = [i for i, r in enumerate(records) if not real(r)]
    assert hostile_at, "the recorder recorded none of the forgeries"
    first_hostile, last_hostile = hostile_at[0], hostile_at[-1]

    # Each module's last health: the recording's, or the one the peer heard at the very end.
    last_health = {}
    for r in records:
        if r.topic.endswith("/health") and real(r):
            last_health[r.topic.split("/")[-2]] = r.message
    for module, message in peer.health.items():
        if module not in last_health or message.seq > last_health[module].seq:
            last_health[module] = message

    # The table: sent on the keys each module consumes vs the invalid messages its health counted.
    rows, expected, counted = [], {}, {}
    for module in mind.names:
        keys = _consumed(mind, module, prefix, clock_key)
        sent = peer.sent_on(keys)
        expected[module] = len(sent)
        counted[module] = last_health[module].body["invalid"] - before[module]
        kinds = Counter(s.kind for s in sent)
        kinds_text = ", ".join(f"{k} {n}" for k, n in sorted(kinds.items()))
        rows.append((module, len(sent), counted[module], before[module], kinds_text))
    print(f"\nattack at clock tick {attack_tick} (done by {attack_done}); {len(peer.sent)} hostile messages:")
    for key, n in Counter(s.key for s in peer.sent).items():
        print(f"  {key:45} {n:3}  {', '.join(s.what for s in peer.sent if s.key == key)}")
    print(f"{'module':18} {'sent':>5} {'counted':>8} {'before':>7}  kinds sent")
    for module, sent_n, count_n, before_n, kinds in rows:
        print(f"{module:18} {sent_n:5} {count_n:8} {before_n:7}  {kinds}")

    # (1) Nothing raced: no message of the mind's modules stamped past the sim's last clock + MARGIN.
    clocks = [r.message.tick for r in records if r.topic == clock_key and real(r)]
    last_clock = max(clocks)
    raced = [(r.topic, r.message.tick) for r in records
             if real(r) and r.message.src in mind.names and r.message.tick > last_clock + MARGIN]
    racing_health = {m: h.tick for m, h in last_health.items() if h.body["tick"] > last_clock + MARGIN}
    print(f"sim's last clock tick {last_clock}; messages past it + {MARGIN}: {len(raced)}")

    # (3) The SMS's motor commands at their rate before the attack, per tick of the clock.
    motor_key = f"{prefix}/sms/motor"

    def rate(span: list[Recorded]) -> tuple[int, int, float]:
        motors = {r.message.seq for r in span if r.topic == motor_key and real(r)}
        ticks = [r.message.tick for r in span if r.topic == clock_key and real(r)]
        width = max(ticks) - min(ticks) if len(ticks) > 1 else 0
        return len(motors), width, len(motors) / max(width, 1)

    first_motor = next(i for i, r in enumerate(records) if r.topic == motor_key)
    pre, post = rate(records[first_motor:first_hostile]), rate(records[last_hostile + 1:])
    print(f"sms/motor: {pre[0]} in {pre[1]} ticks before the attack ({pre[2]:.4f}/tick), "
          f"{post[0]} in {post[1]} ticks after ({post[2]:.4f}/tick)")

    # The recorder records the forgeries too; its accounting takes no stray seq for a loss or a restart.
    meta = metadata(recording)
    inspect = subprocess.run([str(lida), "inspect", str(recording)], cwd=ROOT, capture_output=True, text=True)
    print(inspect.stdout)
    gaps, counts = meta.get("lida.gaps", {}), meta.get("lida.counts", {})
    print("lida.gaps (keys with gaps):", json.dumps({k: v for k, v in gaps.items() if v not in ("0", "")}))
    attacked = {s.key for s in peer.sent}
    def attacked_count(name: str) -> bool:
        key, _, what = name.rpartition(".")
        return key in attacked and what in ("reordered", "unconfirmed")

    shown = {k: v for k, v in counts.items() if "." not in k or attacked_count(k)}
    print("lida.counts (totals, and the attacked keys' reorderings and unconfirmed):", json.dumps(shown))
    logged = _logged_kinds(output)
    for module in mind.names:
        print(f"  {module} logged: {sorted(logged.get(module, set()))}")
    print(f"run time {time.monotonic() - started:.1f} s")

    assert not raced, f"messages of the mind raced past the clock: {raced[:10]}"
    assert not racing_health, f"health ticks past the sim's last clock {last_clock}: {racing_health}"
    assert counted == expected, (
        "each module's health must count exactly the forgeries on the keys it consumes: "
        f"counted {counted}, sent {expected}"
    )
    for module in mind.names:  # the kinds logged (once per key and kind) are the kinds sent
        sent_kinds = {(s.key, s.kind) for s in peer.sent_on(_consumed(mind, module, prefix, clock_key))}
        sure = sent_kinds - {(clock_key, "clock")}  # the forged clock may arrive after the real next one: seq
        got = logged.get(module, set())
        assert sure <= got <= sent_kinds, f"{module}: logged {sorted(got)}, sent {sorted(sent_kinds)}"
    assert pre[1] > 400 and post[1] > 3000, f"too short a span to compare rates: {pre}, {post}"
    assert 0.5 * pre[2] <= post[2] <= 1.5 * pre[2], f"sms/motor rate before {pre}, after {post}"
    assert copies, "no copies were sent"
    assert gaps.get("complete") == "true", f"the forgeries made the recording look incomplete: {gaps}"
    assert counts.get("restarts") == "0", f"a forged seq 0 passed for a restart: {counts.get('restarts')}"

    # (4) Every module alive to the end: stepping long after the attack, stopped by the run's end with rc 0.
    for module, health in last_health.items():
        assert health.body["tick"] >= attack_done + 3000, f"{module} stopped stepping after the attack: {health}"
    assert f"{mind.clock}.1 stopped (rc=0)" in output, output[-3000:]
    stops = re.findall(r"system\s+\| (\w+)\.1 stopped \(rc=(-?\d+)\)", output)
    assert stops and stops[0][0] == mind.clock, f"the first process to stop must be the clock at its end: {stops}"
    assert sorted(stops) == sorted((p, "0") for p in mind.processes), stops
    before_end = output.split(f"{mind.clock}.1 stopped (rc=0)")[0]
    assert "SIGTERM" not in before_end, "a process was stopped before the run's end"
