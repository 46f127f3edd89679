"""Garbage on a running mind's keys: counted, logged once per key and kind, dropped; the mind carries on.

The toy mind runs as real processes (as in test_shell_toy.py) for far more ticks than the test lasts; the
Listener's session then publishes on the keys the echo module subscribes: random bytes, msgpack that is no
envelope, envelopes of a wrong version and envelopes whose body fails the schema.
"""

from __future__ import annotations

import contextlib
import random
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import msgpack
import pytest
import zenoh

from services.runtime.envelope import Message, encode
from services.runtime.schemas import registry
from services.runtime.settings import Settings, from_env
from tests.support.listener import Listener
from tests.support.procs import free_port_base, mind_env, start_module, stop_all
from tests.support.toy import TOY_MIND

pytestmark = pytest.mark.e2e

TICKS = 1_000_000  # far more than the test lasts: the mind is still running when it is stopped
REPEAT = 4  # each kind of garbage is sent this many times on each key
WARNING = re.compile(r"dropped invalid message on (\S+) \((\w+)\)")

# Per schema: a body that fits it (sent with a wrong version) and one that does not. The bad step message
# fits the step schema but carries an output that fails its channel's schema (features).
BAD_OUT = {"channel": "out", "schema": "features", "version": 1, "seq": 0, "body": {"features": {"n": "one"}}}
BODIES = {
    "step": ({"out": [], "consumed": [], "promise": {"through": -1, "seqs": {}, "final": False}},
             {"out": [BAD_OUT], "consumed": []}),
    "clock": ({"rate": 1.0}, {"rate": 0}),
}


def garbage(schema: str, rng: random.Random) -> list[tuple[str, str, bytes]]:
    """(kind of garbage, kind the shell logs, payload), REPEAT of each."""
    good, bad = BODIES[schema]
    version = registry()[schema].version
    out = []
    for i in range(REPEAT):
        out += [
            ("random bytes", "decode", rng.randbytes(rng.randint(1, 64))),
            ("a list", "decode", msgpack.packb([1, "two", 3.0, i])),
            ("a map missing fields", "decode", msgpack.packb({"schema": schema, "version": version, "seq": i})),
            ("wrong version", "version", encode(Message(schema, version + 1, "intruder", i, 0, good))),
            ("bad body", "schema", encode(Message(schema, version, "intruder", i, 0, bad))),
        ]
    return out


def ticks_of(listener: Listener, suffix: str, src: str) -> list[int]:
    return [m.tick for m in listener.on(suffix) if m.src == src]


@contextlib.contextmanager
def running_toy(tmp_path: Path, pacing: str):
    """The toy mind as two processes, with the Listener as its recorder; stopped (SIGTERM) on exit."""
    mind = tmp_path / "mind.toml"
    mind.write_text(TOY_MIND + "\n[recorder]\n")
    env = mind_env(free_port_base(4), LIDA_MIND=str(mind), LIDA_PACING=pacing, LIDA_TICKS=str(TICKS),
                   LIDA_RATE="1.0", LIDA_SEED="5")
    run = ToyRun(from_env(env), {name: tmp_path / f"{name}.log" for name in ("echo", "tick")})
    run.listener = Listener(run.settings, ["tick", "echo", "recorder"])
    run.procs = [
        start_module("echo", "tests.support.toy:EchoCore", env, run.logs["echo"]),
        start_module("tick", "tests.support.toy:TickCore", env, run.logs["tick"]),
    ]
    try:
        # the mind is up and running
        up = run.listener.wait_for(lambda: ticks_of(run.listener, "/echo/echo", "echo"), 15)
        assert up, run.logs["echo"].read_text()
        yield run
    finally:
        run.codes = stop_all(run.procs)
        run.listener.close()


@dataclass
class ToyRun:
    settings: Settings
    logs: dict[str, Path]
    listener: Listener | None = None
    procs: list = field(default_factory=list)
    codes: list[int] = field(default_factory=list)

    def put(self, key: str, payload: bytes) -> None:
        """Publish from the Listener's session to the mind only (the Listener does not hear itself)."""
        self.listener.session.put(
            key, payload, congestion_control=zenoh.CongestionControl.BLOCK, allowed_destination=zenoh.Locality.REMOTE
        )

    def text(self, name: str) -> str:
        return self.logs[name].read_text()


@pytest.mark.parametrize("pacing", ["lockstep", "realtime"])
def test_garbage_is_counted_logged_once_and_dropped(tmp_path, pacing):
    with running_toy(tmp_path, pacing) as run:
        settings, listener, procs = run.settings, run.listener, run.procs
        targets = {settings.key("tick", "step"): "step"}  # the tick module's outputs and promise
        if pacing == "realtime":
            targets[settings.key("tick", "clock")] = "clock"  # echo steps as the clock passes its ticks
        before_out = max(ticks_of(listener, "/tick/out", "tick"))
        before_echo = max(ticks_of(listener, "/echo/echo", "echo"))

        rng = random.Random(11)
        sent = Counter()
        for key, schema in targets.items():
            for _what, kind, payload in garbage(schema, rng):
                run.put(key, payload)
                sent[key, kind] += 1
        total = sum(sent.values())
        assert total == len(targets) * 5 * REPEAT

        # the echo module's health report counts every one of them as invalid
        def counted() -> list[Message]:
            return [h for h in listener.on("/echo/health") if h.body["invalid"] >= total]

        assert listener.wait_for(counted, 10), [h.body for h in listener.on("/echo/health")][-3:]
        health = counted()[0].body
        assert health["pacing"] == pacing
        assert health["dropped"] == 0
        assert health["msgs_in"] >= total

        # and the mind makes progress after the garbage
        def moved_on() -> bool:
            outs, echoes = ticks_of(listener, "/tick/out", "tick"), ticks_of(listener, "/echo/echo", "echo")
            return max(outs) > before_out + 200 and max(echoes) > before_echo + 200

        assert listener.wait_for(moved_on, 10)
        assert [p.poll() for p in procs] == [None, None], "a process of the mind died"
    texts = {name: run.text(name) for name in run.logs}
    assert run.codes == [0, 0], texts

    outs = ticks_of(listener, "/tick/out", "tick")
    echoes = ticks_of(listener, "/echo/echo", "echo")
    assert outs == sorted(set(outs)) and all(t % 5 == 0 for t in outs)
    assert echoes == sorted(echoes) and all(t % 2 == 1 for t in echoes)
    if pacing == "lockstep":  # nothing is lost in lockstep: every output is echoed, in order
        echoed = [int(m.body["values"]["n"]) for m in listener.on("/echo/echo") if m.src == "echo"]
        assert echoed == outs[: len(echoed)]
    assert not [m for m in listener.messages if m.src == "intruder"]  # REMOTE only: the Listener kept none

    # one warning line per (key, kind), however many messages of that kind came
    warned = Counter(WARNING.findall(texts["echo"]))
    assert warned == {pair: 1 for pair in sent}, texts["echo"]
    assert all(count >= 2 for count in sent.values())
    assert "Traceback" not in texts["echo"] and "Traceback" not in texts["tick"]
    # the tick module consumes the echo's step messages: it, too, warns once per kind at most
    assert all(count == 1 for count in Counter(WARNING.findall(texts["tick"])).values()), texts["tick"]


def deeply_nested(depth: int) -> bytes:
    """A valid ~1 KB envelope whose body nests `depth` arrays: msgpack decodes it (its limit is 1024)."""
    p = msgpack.packb
    fields = ("schema", "step", "version", registry()["step"].version, "src", "intruder", "seq", 0, "tick", 0)
    head = b"\x86" + b"".join(p(x) for x in fields)
    return head + p("body") + b"\x82" + p("consumed") + b"\x90" + p("out") + b"\x91" * depth + p(1.0)


def test_a_deeply_nested_body_is_dropped_not_fatal(tmp_path):
    with running_toy(tmp_path, "lockstep") as run:
        run.put(run.settings.key("tick", "step"), deeply_nested(1000))
        echo = run.procs[0]

        def counted() -> bool:
            return any(h.body["invalid"] >= 1 for h in run.listener.on("/echo/health"))

        run.listener.wait_for(lambda: counted() or echo.poll() is not None, 5)
        assert echo.poll() is None, run.text("echo")[-600:]
        assert counted()
    assert run.codes == [0, 0]
    assert WARNING.findall(run.text("echo")) == [(run.settings.key("tick", "step"), "schema")]
