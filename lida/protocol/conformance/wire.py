"""The harness's side of the wire: one Zenoh session standing in for every other process of the mind.

It joins the candidate's default loopback mesh as one of the other processes, captures
everything the candidate publishes, holds the liveliness tokens of the processes the candidate
waits for, and publishes the recorded inputs.
Callbacks only append and note the candidate's promise; everything is checked afterwards.
"""

from __future__ import annotations

import contextlib
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import msgpack
import zenoh

from services.runtime.envelope import Message, encode
from services.runtime.schemas import registry
from services.runtime.settings import from_env
from services.runtime.step import STEP
from services.runtime.wiring import RECORDER
from services.runtime.zenoh_session import one_runtime, open_session

from .plan import Plan


@dataclass(frozen=True)
class Captured:
    """One message the candidate published, as it came off the wire."""

    at: float  # monotonic seconds when it arrived
    key: str
    payload: bytes


@dataclass
class Liveliness:
    """When (monotonic s) tokens appeared and went."""

    put: dict[str, float] = field(default_factory=dict)
    deleted: dict[str, float] = field(default_factory=dict)


class Wire:
    """The harness's Zenoh session for one candidate run."""

    def __init__(self, plan: Plan, port_base: int, conf: zenoh.Config | None = None) -> None:
        self.plan = plan
        names = plan.mind.processes
        others = [n for n in names if n != plan.module]
        self.others = others
        if conf is not None:  # the secure profile: a client of the run's router (lida.protocol.conformance.secure)
            one_runtime()
            self.session = zenoh.open(conf)
        else:
            # The mesh's own session, as the last of the others' processes: it listens on that
            # process's port and connects to every other, the candidate's among them.
            settings = from_env({"LIDA_ZENOH_PORT": str(port_base), "LIDA_AGENT": plan.run["agent"]})
            self.session = open_session(settings, others[-1], names)
        self.captured: list[Captured] = []
        self.alive = Liveliness()
        self.done = Liveliness()
        self.through = -2  # the candidate's latest promise (lockstep)
        self.final = False
        self.clock: tuple[int, float, float, int] | None = None  # the candidate's clock: tick, at, rate, every
        self.changed = threading.Event()
        self._lock = threading.Lock()
        self._tokens: list[Any] = []
        self._publishers: dict[str, Any] = {}
        self._seqs: dict[str, int] = {}
        prefix = plan.prefix
        self._entities = [
            self.session.declare_subscriber(f"{prefix}/{plan.module}/**", self._on_sample),
            self.session.liveliness().declare_subscriber(f"{prefix}/alive/*", self._on_alive, history=True),
            self.session.liveliness().declare_subscriber(f"{prefix}/done/*", self._on_done, history=True),
        ]

    # ----- receiving ----------------------------------------------------------------
    def _on_sample(self, sample: zenoh.Sample) -> None:
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        with self._lock:
            self.captured.append(Captured(time.monotonic(), key, payload))
        channel = key.rsplit("/", 1)[-1]
        if channel in (STEP, "clock"):
            with contextlib.suppress(Exception):  # a broken candidate's message is judged later, not here
                raw = msgpack.unpackb(payload, raw=False)
                body = raw["body"]
                if channel == STEP:
                    promise = body.get("promise")
                    if promise is not None:
                        self.through = max(self.through, int(promise["through"]))
                        self.final = self.final or bool(promise["final"])
                else:
                    self.clock = (int(raw["tick"]), time.monotonic(), float(body["rate"]), int(body.get("every", 1)))
        self.changed.set()

    def _on_alive(self, sample: zenoh.Sample) -> None:
        self._note(self.alive, sample)

    def _on_done(self, sample: zenoh.Sample) -> None:
        self._note(self.done, sample)

    def _note(self, where: Liveliness, sample: zenoh.Sample) -> None:
        module = str(sample.key_expr).rsplit("/", 1)[-1]
        book = where.put if sample.kind == zenoh.SampleKind.PUT else where.deleted
        book.setdefault(module, time.monotonic())
        self.changed.set()

    def snapshot(self) -> list[Captured]:
        """Everything captured so far."""
        with self._lock:
            return list(self.captured)

    def wait(self, timeout: float) -> None:
        """Sleep until something arrives or `timeout` passes."""
        self.changed.wait(timeout)
        self.changed.clear()

    # ----- standing in for the others ---------------------------------------------
    def open_barrier(self) -> None:
        """Declare every other process's liveliness token: the candidate may start."""
        for name in self.others:
            self._tokens.append(self.session.liveliness().declare_token(f"{self.plan.prefix}/alive/{name}"))

    def declare_done(self) -> None:
        """Every other module has stepped its last tick and the recorder written the run (what the clock waits for)."""
        recorder = [RECORDER] if RECORDER in self.plan.mind.processes else []
        for name in [*self.plan.mind.names, *recorder]:
            if name != self.plan.module:
                self._tokens.append(self.session.liveliness().declare_token(f"{self.plan.prefix}/done/{name}"))

    def put(self, key: str, payload: bytes) -> None:
        """Publish one payload on `key` (blocking under congestion, as the modules do)."""
        publisher = self._publishers.get(key)
        if publisher is None:
            publisher = self.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
            self._publishers[key] = publisher
        publisher.put(payload)

    def publish(self, module: str, channel: str, tick: int, body: dict[str, Any]) -> Message:
        """Publish a body as `module` would (the realtime clock, when the candidate is not the clock)."""
        key = self.plan.key(module, channel)
        seq = self._seqs.get(key, -1) + 1
        self._seqs[key] = seq
        schema = registry()[self.plan.mind.schema_of(module, channel)]
        message = Message(schema.name, schema.version, module, seq, tick, body, key)
        self.put(key, encode(message))
        return message

    def forge(self, module: str, channel: str, tick: int, body: dict[str, Any]) -> Message:
        """Publish a body as `module` would, with the seq its next real message will have (a hostile one)."""
        key = self.plan.key(module, channel)
        schema = registry()[self.plan.mind.schema_of(module, channel)]
        message = Message(schema.name, schema.version, module, self._seqs.get(key, -1) + 1, tick, body, key)
        self.put(key, encode(message))
        return message

    def close(self) -> None:
        """Undeclare everything and close the session."""
        for entity in [*self._tokens, *self._entities, *self._publishers.values()]:
            with contextlib.suppress(Exception):
                entity.undeclare()
        with contextlib.suppress(Exception):
            self.session.close()
