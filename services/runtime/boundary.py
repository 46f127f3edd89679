"""The boundary of a module: everything that arrives, judged once before it may change anything.

Zenoh's callbacks only queue (`Inbox`); on the main thread the boundary decodes, validates
against the schemas (PROTOCOL.md 2.1, rules 2-4), judges the sender's story (rules 5-8,
`trust.py`), counts and logs once per key and reason what it drops, and routes what it keeps:
a producer's outputs and promise into the pure `Lockstep`, a clock message into the
`ClockWatch`. It also keeps who is alive (rule 9). It publishes nothing: what to do when a
consumer comes back is the shell's (`on_comeback`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import zenoh

from .envelope import DecodeError, Message, decode
from .inbox import Inbox
from .lockstep import Lockstep
from .schemas import Registry
from .settings import Settings
from .step import STEP, outputs
from .trust import ClockWatch, Trust
from .wiring import Wiring

__all__ = ["Boundary", "Counters"]


@dataclass
class Counters:
    """Health figures (cumulative, except wait)."""

    msgs_in: int = 0
    msgs_out: int = 0
    invalid: int = 0
    steps: int = 0
    skipped: int = 0
    wait_s: float = 0.0


class Boundary:
    """Receive, decode, trust, validate, count: the one place input enters a module."""

    def __init__(
        self,
        name: str,
        settings: Settings,
        mind: Wiring,
        schemas: Registry,
        lockstep: Lockstep,
        counters: Counters,
        on_comeback: Callable[[str], None],
    ) -> None:
        self.name = name
        self.settings = settings
        self.mind = mind
        self.schemas = schemas
        self.lockstep = lockstep
        self.counters = counters
        self.on_comeback = on_comeback
        self.log = logging.getLogger(name)
        self.inbox = Inbox()
        self.at = -1  # the tick the module steps next: its own time (lockstep, the realtime clock), set by its loop
        self.started = False  # the start-up barrier has passed: tokens now mean leaving and coming back
        self.alive: set[str] = set()
        self.newest = -1  # the newest tick heard in data or a clock (health's lag)
        self.max_through = -1  # the largest promise accepted from any producer (lockstep)
        wired = mind[name]
        self.steps = {settings.key(m, STEP): m for m in wired.producers}
        self.clock_key = settings.key(mind.clock, "clock")
        self._consumed = {(i.module, i.channel) for i in wired.inputs}
        self._own_time = settings.pacing == "lockstep" or mind.clock == name
        self._alive_prefix = f"{settings.prefix}/alive/"
        self._left: set[str] = set()  # processes whose token went away after the barrier
        self._logged: set[tuple[str, str]] = set()
        self.trust = Trust(self.steps | {self.clock_key: mind.clock})  # rule 5: src is the key's module
        self.clocks = ClockWatch()  # the trusted clock (realtime) and a newcomer's pending one

    # ----- Zenoh callbacks (other threads: only queue) ---------------------------
    def on_sample(self, sample: zenoh.Sample) -> None:
        self.inbox.put(str(sample.key_expr), sample.payload.to_bytes())

    def on_alive(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        module = key.rsplit("/", 1)[-1]
        if sample.kind == zenoh.SampleKind.PUT:
            self.alive.add(module)
            self.inbox.put(key, b"+")  # queued behind the data that came before it
        else:
            self.alive.discard(module)
            self.inbox.put(key, b"-")

    # ----- the main thread -------------------------------------------------------
    def pump(self, timeout: float) -> int:
        """Take everything the callbacks queued, decode, validate, route; how many there were."""
        start = time.monotonic()
        items = self.inbox.drain(max(timeout, 0.0))
        self.counters.wait_s += time.monotonic() - start
        for key, payload in items:
            if key.startswith(self._alive_prefix):
                self._on_token(key[len(self._alive_prefix) :], payload == b"+")
                continue
            self.counters.msgs_in += 1
            self._accept(key, payload)
        return len(items)

    def _on_token(self, module: str, joined: bool) -> None:
        """A process went or came back (rule 9)."""
        if not self.started or module == self.name:
            return
        if not joined:
            self.log.warning("%s: %s left the mind", self.name, module)
            self._left.add(module)
            self.trust.forget(module)
            self.lockstep.forget(module)
            if module == self.mind.clock:
                self.clocks.forget()
            return
        if module not in self._left:  # present since the barrier: not a comeback
            return
        self._left.discard(module)
        self.log.info("%s: %s is back", self.name, module)
        self.on_comeback(module)

    def _invalid(self, key: str, kind: str, reason: str) -> None:
        self.counters.invalid += 1
        if (key, kind) not in self._logged:
            self._logged.add((key, kind))
            self.log.warning("%s: dropped invalid message on %s (%s): %s", self.name, key, kind, reason)

    def _valid(self, key: str, payload: bytes, schema: str) -> Message | None:
        """The decoded message if it fits `schema`; else counted, logged once, None."""
        try:
            message = decode(payload, key)
        except DecodeError as exc:
            self._invalid(key, "decode", str(exc))
            return None
        verdict = self._misfit(message, schema)
        if verdict is not None:
            self._invalid(key, *verdict)
            return None
        return message

    def _misfit(self, message: Message, schema: str) -> tuple[str, str] | None:
        """(kind, reason) when `message` does not fit `schema` (section 2.1, rules 2-3); else None."""
        expected = self.schemas[schema]
        reason = expected.errors(message)
        if reason is None:
            return None
        return "version" if (message.schema, message.version) != (expected.name, expected.version) else "schema", reason

    def reference(self) -> int | None:
        """This module's own time, which no message may be stamped far past (rule 6); None before it has one.

        A process that joins a running mind hears data before it hears the time (a clock, a promise):
        it cannot judge them yet, and takes them; rule 6 applies from its first time on.
        """
        now = max(self.at, self.max_through) if self._own_time else self.clocks.reference(time.monotonic())
        return None if now < 0 else now

    def _accept(self, key: str, payload: bytes) -> None:
        if key in self.steps:
            self._take_step(key, payload)
        elif key == self.clock_key:
            message = self._valid(key, payload, "clock")
            if message is not None:
                self._hear_clock(key, message)
        else:
            self._invalid(key, "key", "not a key this module consumes")

    def _take_step(self, key: str, payload: bytes) -> None:
        """A producer's step message: check every output against its channel's schema, buffer the ones
        this module consumes, then take its promise.

        One message, one verdict for every receiver: an output that fails its channel's schema, or is
        on a channel its module does not publish, makes the whole message invalid, whoever consumes it.
        """
        message = self._valid(key, payload, STEP)
        if message is None:
            return
        module = self.steps[key]
        carried = self._carried(key, message, module)
        if carried is None:
            return
        verdict = self._judge(key, message)
        if verdict is not None:
            self._invalid(key, *verdict)
            return
        self.trust.accept(key, message)
        for channel, data in carried:
            self.newest = max(self.newest, data.tick)
            self.lockstep.receive(module, channel, data)
        promise = message.body.get("promise")
        if promise is not None:
            self.max_through = max(self.max_through, promise["through"])
            self.lockstep.promise(module, promise["through"], promise["seqs"], promise["final"])

    def _carried(self, key: str, message: Message, module: str) -> list[tuple[str, Message]] | None:
        """The outputs of a step message this module consumes, or None (counted) if any output is invalid."""
        publishes = self.mind[module].publishes
        carried = []
        for data in outputs(message, self.settings.key, module):
            channel = data.key.rsplit("/", 1)[-1]
            if channel not in publishes:
                self._invalid(key, "schema", f"body/out: {channel!r} is not a channel of {module}")
                return None
            verdict = self._misfit(data, publishes[channel])
            if verdict is not None:
                self._invalid(key, verdict[0], f"{channel}: {verdict[1]}")
                return None
            if (module, channel) in self._consumed:
                carried.append((channel, data))
        return carried

    def _judge(self, key: str, message: Message) -> tuple[str, str] | None:
        """Rules 5-7: why a valid message cannot be trusted, or None."""
        return self.trust.check(key, message, self.reference())

    def _hear_clock(self, key: str, message: Message) -> None:
        """Rule 8: follow a clock message only if the clock could have sent it (a newcomer: once confirmed)."""
        verdict = self.trust.check(key, message, None)
        if verdict is None:
            kind, reason = self.clocks.hear(message, time.monotonic())
            if kind == "pending":
                return
            verdict = (kind, reason) if kind == "clock" else None
        if verdict is not None:
            self._invalid(key, *verdict)
            return
        self.trust.accept(key, message)
        self.newest = max(self.newest, message.tick)
