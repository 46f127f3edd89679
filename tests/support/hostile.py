"""A hostile peer on a mind's loopback mesh: it learns real messages and sends counted forgeries.

It opens its own Zenoh session in peer mode, connected to every mesh port of the mind but
listening on none of them, and it is in no mind.toml: it declares no liveliness token, so the
mind neither waits for it nor sees it leave. It subscribes to `lida/<agent>/**` to learn the
real messages of each key (the last one, the largest seq), and every forgery it sends is kept in
`sent` (key, kind, the envelope's src, seq and tick) so a test can say how many messages each
module should have dropped (PROTOCOL.md sections 2.1 and 2.3).

A data channel travels inside its module's step messages (protocol 2): the peer learns each
channel's last step message, and a forgery "on" a channel is that step message, altered, sent
on the step key (a body change goes into that channel's output).
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import Counter
from dataclasses import dataclass
from typing import Any

import msgpack
import zenoh

from services.runtime.envelope import DecodeError, Message, decode, encode
from services.runtime.step import Expander


@dataclass(frozen=True)
class Sent:
    """One hostile message: where it went, the rule it should break, and its envelope's stamps."""

    key: str
    kind: str  # the kind the receiver should count it as: clock, seq, tick, src, schema
    what: str  # a few words on the forgery
    src: str
    seq: int
    tick: int
    carried: tuple[tuple[str, str, int, int], ...] = ()  # the signatures of the outputs a step forgery carries

    @property
    def signature(self) -> tuple[str, str, int, int]:
        return self.key, self.src, self.seq, self.tick

    @property
    def signatures(self) -> set[tuple[str, str, int, int]]:
        """Its own and its outputs' (key, src, seq, tick): how the recorder stores it."""
        return {self.signature, *self.carried}


def pack(wire: dict[str, Any]) -> bytes:
    """msgpack the way the mind does (every float a float64), NaN and infinities included."""
    return msgpack.packb(wire, use_bin_type=True, use_single_float=False)


class HostilePeer:
    """A Zenoh peer that is not part of the mind, connected to its mesh ports."""

    def __init__(self, prefix: str, ports: list[int]) -> None:
        self.prefix = prefix
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("listen/endpoints", "[]")  # no mesh port: it only connects
        conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{p}" for p in ports]))
        self.session = zenoh.open(conf)
        self._lock = threading.Lock()
        self.last: dict[str, Message] = {}  # key -> the real message with the largest seq heard
        self.heard: Counter[str] = Counter()
        self.health: dict[str, Message] = {}  # module -> its last health heard
        self.carrier: dict[str, Message] = {}  # data channel key -> the last step message that carried it
        self._expander = Expander(prefix)
        self.sent: list[Sent] = []
        self._publishers: dict[str, Any] = {}
        self._sub = self.session.declare_subscriber(
            f"{prefix}/**", self._on, allowed_origin=zenoh.Locality.REMOTE  # never learn from its own forgeries
        )

    def _on(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            message = decode(sample.payload.to_bytes(), key)
        except DecodeError:
            return
        with self._lock:
            self.heard[key] += 1
            held = self.last.get(key)
            if held is None or message.seq > held.seq:
                self.last[key] = message
            module = key.split("/")[-2]
            if key.endswith("/step"):
                for carried in self._expander.view(message):
                    if carried is message or carried.schema in ("manifest", "watermark"):
                        continue
                    self.heard[carried.key] += 1
                    carrier = self.carrier.get(carried.key)
                    if carrier is None or message.seq > carrier.seq:
                        self.carrier[carried.key], self.last[carried.key] = message, carried
            if key.endswith("/health") and (module not in self.health or message.seq > self.health[module].seq):
                self.health[module] = message

    # ----- learning --------------------------------------------------------------
    def key(self, module: str, channel: str) -> str:
        return f"{self.prefix}/{module}/{channel}"

    def latest(self, key: str) -> Message | None:
        with self._lock:
            return self.last.get(key)

    def wait_for(self, predicate, timeout: float) -> bool:  # noqa: ANN001
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            time.sleep(0.02)
        return predicate()

    def next_after(self, key: str, timeout: float = 5.0) -> Message:
        """The next real message on `key` (one with a larger seq than the one held now)."""
        before = self.latest(key)
        seq = before.seq if before is not None else -1
        newer = self.wait_for(lambda: (m := self.latest(key)) is not None and m.seq > seq, timeout)
        assert newer, f"nothing new on {key}"
        message = self.latest(key)
        assert message is not None
        return message

    # ----- sending ---------------------------------------------------------------
    def wire_key(self, key: str) -> str:
        """Where a forgery on `key` goes: a data channel's step key, or `key` itself (the clock)."""
        return f"{key.rsplit('/', 1)[0]}/step" if key in self.carrier else key

    def real(self, key: str) -> Message:
        """The last real message that went on `key`'s wire key: the step message that carried a channel."""
        with self._lock:
            real = self.carrier.get(key) or self.last.get(key)
        assert real is not None, f"nothing heard on {key}"
        return real

    def send(self, key: str, kind: str, what: str, wire: dict[str, Any]) -> None:
        """Put one forged envelope (a map of the six fields) on `key`'s wire key and count it."""
        key = self.wire_key(key)
        self.declare([key])
        self._publishers[key].put(pack(wire))
        carried: tuple[tuple[str, str, int, int], ...] = ()
        outs = wire["body"].get("out") if key.endswith("/step") and isinstance(wire["body"], dict) else None
        if isinstance(outs, list):
            prefix = key.rsplit("/", 1)[0]
            carried = tuple((f"{prefix}/{o['channel']}", wire["src"], o["seq"], wire["tick"]) for o in outs)
        self.sent.append(Sent(key, kind, what, wire["src"], wire["seq"], wire["tick"], carried))

    def send_message(self, key: str, kind: str, what: str, message: Message) -> None:
        self.send(key, kind, what, msgpack.unpackb(encode(message), raw=False))

    def declare(self, keys: list[str]) -> None:
        """Declare the publishers ahead of the attack, so the routes to the mind's subscribers are known."""
        for key in map(self.wire_key, keys):
            if key not in self._publishers:
                self._publishers[key] = self.session.declare_publisher(
                    key, congestion_control=zenoh.CongestionControl.BLOCK
                )

    # ----- the attack's pieces -----------------------------------------------------
    def forge_clock(self, clock_key: str, tick: int = 2**40) -> None:
        """Rule 8: one clock stamped far ahead, with a valid body and the next seq, right after a real one."""
        real = self.next_after(clock_key)
        wire = real.to_wire() | {"seq": real.seq + 1, "tick": tick, "body": {"rate": 1.0, "every": 50}}
        self.send(clock_key, "clock", f"clock stamped {tick}", wire)

    def repeat(self, key: str) -> None:
        """Rule 7: a copy of the last real message, its seq with it."""
        self.send_message(key, "seq", "a copy of a real message", self.real(key))

    def regress(self, key: str) -> None:
        """Rule 7: a real message with seq 0 on a key well past it."""
        real = self.real(key)
        assert real.seq > 0, f"{key} is not past seq 0"
        self.send(key, "seq", "seq 0 again", real.to_wire() | {"seq": 0})

    def restamp(self, key: str, tick: int) -> None:
        """Rule 6: a real message stamped at `tick`, with the next seq (so only the tick betrays it)."""
        real = self.real(key)
        self.send(key, "tick", f"restamped at tick {tick}", real.to_wire() | {"seq": real.seq + 1, "tick": tick})

    def impersonate(self, key: str, src: str) -> None:
        """Rule 5: a real message with another module as its src, the next seq and its own tick."""
        real = self.real(key)
        self.send(key, "src", f"src {src}", real.to_wire() | {"seq": real.seq + 1, "src": src})

    def mutate(self, key: str, what: str, change) -> None:  # noqa: ANN001 - body -> body
        """Section 2.2: a real message, next seq, with its body (a data channel's: its output's) changed by `change`."""
        real = self.real(key)
        body = json.loads(json.dumps(real.body))  # a deep copy
        if key in self.carrier:
            channel = key.rsplit("/", 1)[-1]
            out = next(o for o in body["out"] if o["channel"] == channel)
            out["body"] = change(out["body"])
        else:
            body = change(body)
        self.send(key, "schema", what, real.to_wire() | {"seq": real.seq + 1, "body": body})

    def sent_on(self, keys: set[str]) -> list[Sent]:
        return [s for s in self.sent if s.key in keys]

    def close(self) -> None:
        for publisher in self._publishers.values():
            publisher.undeclare()
        self._sub.undeclare()
        self.session.close()


def nan_in(path: list[Any], value: float = math.nan):  # noqa: ANN201
    """A body change that sets the field at `path` (keys and indexes) to `value`."""

    def change(body: dict[str, Any]) -> dict[str, Any]:
        node: Any = body
        for step in path[:-1]:
            node = node[step]
        node[path[-1]] = value
        return body

    return change


def emptied(_body: dict[str, Any]) -> dict[str, Any]:
    return {}
