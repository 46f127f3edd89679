"""The lockstep rule's properties: no step before its inputs are complete; any arrival order, the same steps."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from services.runtime.envelope import Message
from services.runtime.lockstep import Lockstep, Port

PORTS = [Port("a", "out", "from_a"), Port("b", "out", "from_b"), Port("b", "side", "side")]
CHANNELS = {"a": ["out"], "b": ["out", "side"]}
END = 60


def producer_events(module: str, period: int, phase: int, counts: list[int]) -> list[tuple]:
    """What one producer sends, in its own order: its messages of each step, then the step's watermark."""
    events: list[tuple] = [("promise", module, phase - 1, {c: -1 for c in CHANNELS[module]}, False)]
    seqs = {c: -1 for c in CHANNELS[module]}
    for index, tick in enumerate(range(phase, END + 1, period)):
        for channel in CHANNELS[module]:
            for _ in range(counts[(index + len(channel)) % len(counts)]):
                seqs[channel] += 1
                events.append(("message", module, channel, Message("t", 1, module, seqs[channel], tick, {})))
        events.append(("promise", module, tick + period - 1, dict(seqs), False))
    events.append(("promise", module, END, dict(seqs), True))
    return events


def arrival(streams: list[list[tuple]], rng: random.Random) -> list[tuple]:
    """Interleave the producers' events at random, keeping order only per key (what Zenoh keeps)."""
    queues: dict[tuple, list[tuple]] = {}
    for stream in streams:
        for event in stream:
            key = (event[1], "watermark") if event[0] == "promise" else (event[1], event[2])
            queues.setdefault(key, []).append(event)
    out = []
    while queues:
        key = rng.choice(sorted(queues))
        out.append(queues[key].pop(0))
        if not queues[key]:
            del queues[key]
    return out


def consume(events: list[tuple], period: int, phase: int) -> list[tuple[int, dict]]:
    """A consumer stepping at its schedule as soon as the rule lets it; (tick, inputs) per step."""
    lockstep = Lockstep(PORTS)
    steps, tick = [], phase
    for event in events:
        if event[0] == "promise":
            lockstep.promise(event[1], event[2], event[3], event[4])
        else:
            lockstep.receive(event[1], event[2], event[3])
        while tick <= END and lockstep.ready(tick):
            taken = lockstep.take(tick)
            steps.append((tick, {p: [(m.src, m.seq, m.tick) for m in ms] for p, ms in taken.items()}))
            tick += period
    return steps


schedules = st.tuples(st.integers(1, 7), st.integers(0, 6)).map(lambda pp: (pp[0], pp[1] % pp[0]))
counts = st.lists(st.integers(0, 2), min_size=1, max_size=4)


@settings(max_examples=150)
@given(a=schedules, b=schedules, me=schedules, ca=counts, cb=counts, seed=st.integers(0, 2**32 - 1))
def test_any_arrival_order_gives_the_same_complete_steps(a, b, me, ca, cb, seed):
    streams = [producer_events("a", *a, ca), producer_events("b", *b, cb)]
    everything = [e[3] for s in streams for e in s if e[0] == "message"]
    first = consume(arrival(streams, random.Random(seed)), *me)
    again = consume(arrival(streams, random.Random(seed + 1)), *me)
    assert first == again
    assert [t for t, _ in first] == list(range(me[1], END + 1, me[0]))  # every step happened
    previous = -1
    for tick, inputs in first:
        got = sorted((src, seq, t) for ms in inputs.values() for src, seq, t in ms)
        due = sorted((m.src, m.seq, m.tick) for m in everything if previous <= m.tick < tick)
        assert got == due, f"step {tick} took {got}, the rule says {due}"  # complete, nothing early
        for messages in inputs.values():
            assert messages == sorted(messages, key=lambda m: (m[2], m[0], m[1]))
        previous = tick


def test_not_ready_while_a_promised_message_is_missing():
    lockstep = Lockstep(PORTS)
    lockstep.promise("a", 9, {"out": 0})
    lockstep.promise("b", 9, {"out": -1, "side": -1})
    assert not lockstep.ready(10)
    assert lockstep.waiting(10) == ["a/out seq 0"]
    lockstep.receive("a", "out", Message("t", 1, "a", 0, 4, {}))
    assert lockstep.ready(10)
    assert list(lockstep.take(10)) == ["from_a"]


def test_an_old_promise_never_takes_back_a_newer_one():
    lockstep = Lockstep(PORTS)
    lockstep.promise("a", 20, {"out": -1})
    lockstep.promise("a", 5, {"out": 3})
    lockstep.promise("b", 20, {"out": -1, "side": -1})
    assert lockstep.ready(21)


def test_a_final_producer_never_holds_a_consumer_back():
    lockstep = Lockstep(PORTS)
    lockstep.promise("a", 3, {"out": -1}, final=True)
    lockstep.promise("b", 100, {"out": -1, "side": -1})
    assert lockstep.ready(50)
    assert lockstep.waiting(50) == []
