"""The one runtime shell every module runs in: Zenoh, pacing, health, signals.

The shell owns everything that is not cognition. It opens the session, declares a
subscriber per consumed key (the callback only queues), decodes and validates at the
boundary (bad input is counted, logged once per key and reason, and dropped), drives the
core by the pacing, publishes one step message per step (its outputs, what it consumed and
its lockstep promise; `step.py`), keeps the liveliness token and the health channel, and
closes cleanly on SIGTERM or SIGINT.

Pacings:
- lockstep: the rule of `lockstep.Lockstep`: step t once every producer has promised
  through t - 1 and all it promised has arrived; consume what is stamped before t.
- realtime: the clock module paces ticks to the wall clock (times LIDA_RATE) and says
  where it is every `CLOCK_EVERY` ticks; the others step their scheduled ticks as the
  clock's pace brings them, never more than `CLOCK_EVERY` ticks past the last clock
  heard, and consume whatever has arrived: LIDA's true asynchrony. A module that falls
  behind steps only its latest due tick (the core sees the elapsed ticks) and counts
  the steps it skipped in health.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from .core import Core, Inputs
from .envelope import DecodeError, Message, decode, encode
from .inbox import Inbox
from .lockstep import Lockstep, Port, Promiser
from .schemas import Registry, registry
from .settings import Settings
from .step import STEP, Outbox, outputs
from .trust import Clock, ClockWatch, Trust
from .wiring import RECORDER, Wiring, wiring
from .zenoh_session import Interrupted, open_session

__all__ = ["Clock", "Counters", "Shell", "subscribed_keys"]

HEALTH_PERIOD_S = 1.0
STALL_WARN_S = 5.0
END_WAIT_S = 60.0
DRAIN_S = 0.5
CLOCK_EVERY = 50  # ticks between realtime clock messages


def subscribed_keys(mind: Wiring, name: str, pacing: str) -> list[str]:
    """The `module/channel` keys `name` subscribes to in `pacing` (PROTOCOL.md section 1), sorted."""
    wired = mind[name]
    keys = {f"{m}/{STEP}" for m in wired.producers}
    if pacing != "lockstep" and mind.clock != name:
        keys.add(f"{mind.clock}/clock")
    return sorted(keys)


@dataclass
class Counters:
    """Health figures (cumulative, except wait)."""

    msgs_in: int = 0
    msgs_out: int = 0
    invalid: int = 0
    steps: int = 0
    skipped: int = 0
    wait_s: float = 0.0


class Shell:
    """Runs one core as one process of the mind."""

    def __init__(
        self,
        name: str,
        core: Core,
        settings: Settings,
        mind: Wiring | None = None,
        schemas: Registry | None = None,
        required: list[str] | None = None,
        session_factory: Callable[[Settings, str, list[str], Callable[[], bool]], zenoh.Session] = open_session,
    ) -> None:
        self.name = name
        self.core = core
        self.settings = settings
        self.mind = mind or wiring(settings.mind_path())
        self.schemas = schemas or registry()
        self.wiring = self.mind[name]
        self.is_clock = self.mind.clock == name
        self.log = logging.getLogger(name)
        self.required = required if required is not None else self.mind.processes
        self.session_factory = session_factory
        self.inbox = Inbox()
        self.counters = Counters()
        self.stopping = False
        self.lockstep = Lockstep(Port(i.module, i.channel, i.port) for i in self.wiring.inputs)
        self._logged: set[tuple[str, str]] = set()
        self._seq: dict[str, int] = {}  # last seq of each runtime channel (step, health, clock)
        self._outbox = Outbox()  # what the next step message says; it holds the data channels' seqs
        self._steps = {settings.key(m, STEP): m for m in self.wiring.producers}
        self._consumed = {(i.module, i.channel) for i in self.wiring.inputs}
        self._done: set[str] = set()
        self._done_token: Any = None
        self._clock_key = settings.key(self.mind.clock, "clock")
        self.trust = Trust(self._owners())
        self._clocks = ClockWatch()  # the trusted clock (realtime) and a newcomer's pending one
        self._alive_prefix = f"{settings.prefix}/alive/"
        self._consumers = {m for m in self.mind.names if any(i.module == name for i in self.mind[m].inputs)}
        self._left: set[str] = set()  # processes whose token went away after the barrier
        self._at = -1  # the tick this module steps next (lockstep, and the clock module's realtime)
        self._max_through = -1  # the largest promise accepted from any producer (lockstep)
        self._newest = -1
        self._alive: set[str] = set()
        self._promiser = Promiser()
        self._last_tick = -1
        self._started = False  # the start-up barrier has passed

    # ----- lifecycle -------------------------------------------------------------
    def run(self) -> int:
        """Open the session, run until the end tick or a signal, close. Returns an exit code."""
        self._install_signals()
        try:
            self.session = self.session_factory(self.settings, self.name, self.mind.processes, lambda: self.stopping)
        except Interrupted:
            self.core.stop()
            return 0
        try:
            self._declare()
            self._wait_for_mind()
            if not self.stopping:
                if self.settings.pacing == "lockstep":
                    self._run_lockstep()
                elif self.is_clock:
                    self._run_realtime_clock()
                else:
                    self._run_realtime()
            if not self.is_clock:
                while not self.stopping:
                    self._pump(0.1)
            return 0
        finally:
            if self._started:
                self._publish_health()
            self.core.stop()
            self._close()

    def _install_signals(self) -> None:
        def stop(signum: int, _frame: Any) -> None:
            self.log.info("%s: stopping on %s", self.name, signal.Signals(signum).name)
            self.stopping = True
            self.inbox.wake()

        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, stop)
            signal.signal(signal.SIGINT, stop)

    def _declare(self) -> None:
        s = self.session
        keys = [f"{self.settings.prefix}/{key}" for key in subscribed_keys(self.mind, self.name, self.settings.pacing)]
        self._subscribers = [s.declare_subscriber(key, self._on_sample) for key in keys]
        channels = [STEP, "health"]
        if self.is_clock:
            channels.append("clock")
        # Block rather than drop under congestion: lockstep needs every promised message, and
        # blocking here is on the main thread, never in a callback. Health may be dropped.
        block, drop = zenoh.CongestionControl.BLOCK, zenoh.CongestionControl.DROP
        self._publishers = {
            c: s.declare_publisher(self.settings.key(self.name, c), congestion_control=drop if c == "health" else block)
            for c in channels
        }
        self._alive_sub = s.liveliness().declare_subscriber(
            f"{self.settings.prefix}/alive/*", self._on_alive, history=True
        )
        self._token = s.liveliness().declare_token(f"{self.settings.prefix}/alive/{self.name}")
        self._next_health = time.monotonic() + HEALTH_PERIOD_S

    def _close(self) -> None:
        entities = [self._done_token, self._token, self._alive_sub, *self._subscribers, *self._publishers.values()]
        for entity in [e for e in entities if e is not None]:
            with contextlib.suppress(Exception):  # closing anyway; nothing to save
                entity.undeclare()
        self.session.close()

    def _owners(self) -> dict[str, str]:
        """Every consumed key and the module that publishes on it (rule 5: src is the key's module)."""
        return self._steps | {self._clock_key: self.mind.clock}

    # ----- receiving -------------------------------------------------------------
    def _on_sample(self, sample: zenoh.Sample) -> None:
        self.inbox.put(str(sample.key_expr), sample.payload.to_bytes())

    def _on_alive(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        module = key.rsplit("/", 1)[-1]
        if sample.kind == zenoh.SampleKind.PUT:
            self._alive.add(module)
            self.inbox.put(key, b"+")  # queued behind the data that came before it
        else:
            self._alive.discard(module)
            self.inbox.put(key, b"-")

    def _on_token(self, module: str, joined: bool) -> None:
        """A process went or came back (rule 9); in lockstep a producer greets a returning consumer with its promise."""
        if not self._started or module == self.name:
            return
        if not joined:
            self.log.warning("%s: %s left the mind", self.name, module)
            self._left.add(module)
            self.trust.forget(module)
            self.lockstep.forget(module)
            if module == self.mind.clock:
                self._clocks.forget()
            return
        if module not in self._left:  # present since the barrier: not a comeback
            return
        self._left.discard(module)
        self.log.info("%s: %s is back", self.name, module)
        if self.settings.pacing == "lockstep" and module in self._consumers:
            made = self._promiser.again(self._data_seqs())
            if made is not None:
                self._send(*made)

    def _invalid(self, key: str, kind: str, reason: str) -> None:
        self.counters.invalid += 1
        if (key, kind) not in self._logged:
            self._logged.add((key, kind))
            self.log.warning("%s: dropped invalid message on %s (%s): %s", self.name, key, kind, reason)

    def _pump(self, timeout: float) -> int:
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
        if self._started and time.monotonic() >= self._next_health:
            self._publish_health()
        return len(items)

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

    def _reference(self) -> int | None:
        """This module's own time, which no message may be stamped far past (rule 6); None before it has one.

        A process that joins a running mind hears data before it hears the time (a clock, a promise):
        it cannot judge them yet, and takes them; rule 6 applies from its first time on.
        """
        if self.settings.pacing == "lockstep" or self.is_clock:
            now = max(self._at, self._max_through)
        else:
            now = self._clocks.reference(time.monotonic())
        return None if now < 0 else now

    def _accept(self, key: str, payload: bytes) -> None:
        if key in self._steps:
            self._take_step(key, payload)
        elif key == self._clock_key:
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
        module = self._steps[key]
        publishes = self.mind[module].publishes
        carried = []
        for data in outputs(message, self.settings.key, module):
            channel = data.key.rsplit("/", 1)[-1]
            if channel not in publishes:
                self._invalid(key, "schema", f"body/out: {channel!r} is not a channel of {module}")
                return
            verdict = self._misfit(data, publishes[channel])
            if verdict is not None:
                self._invalid(key, verdict[0], f"{channel}: {verdict[1]}")
                return
            if (module, channel) in self._consumed:
                carried.append((channel, data))
        verdict = self._judge(key, message)
        if verdict is not None:
            self._invalid(key, *verdict)
            return
        self.trust.accept(key, message)
        for channel, data in carried:
            self._newest = max(self._newest, data.tick)
            self.lockstep.receive(module, channel, data)
        promise = message.body.get("promise")
        if promise is not None:
            self._max_through = max(self._max_through, promise["through"])
            self.lockstep.promise(module, promise["through"], promise["seqs"], promise["final"])

    def _judge(self, key: str, message: Message) -> tuple[str, str] | None:
        """Rules 5-7: why a valid message cannot be trusted, or None."""
        return self.trust.check(key, message, self._reference())

    def _hear_clock(self, key: str, message: Message) -> None:
        """Rule 8: follow a clock message only if the clock could have sent it (a newcomer: once confirmed)."""
        verdict = self.trust.check(key, message, None)
        if verdict is None:
            kind, reason = self._clocks.hear(message, time.monotonic())
            if kind == "pending":
                return
            verdict = (kind, reason) if kind == "clock" else None
        if verdict is not None:
            self._invalid(key, *verdict)
            return
        self.trust.accept(key, message)
        self._newest = max(self._newest, message.tick)

    def _wait(self, condition: Callable[[], bool], what: Callable[[], None] | None = None) -> bool:
        """Pump until condition holds; False if stopping first."""
        warn_at = time.monotonic() + STALL_WARN_S
        while not condition():
            if self.stopping:
                return False
            self._pump(0.1)
            if what is not None and time.monotonic() > warn_at:
                what()
                warn_at = time.monotonic() + STALL_WARN_S
        return not self.stopping

    def _wait_for_mind(self) -> None:
        """Start only when every process of the mind (and the recorder) is there."""

        def missing() -> list[str]:
            return [m for m in self.required if m not in self._alive]

        def say() -> None:
            self.log.info("%s: waiting for %s", self.name, ", ".join(missing()))

        if self._wait(lambda: not missing(), say):
            self.log.info("%s: all of the mind is up (%s pacing)", self.name, self.settings.pacing)
            # Nothing goes out before the barrier, health included: the recorder may not be up yet.
            self._started = True
            self._next_health = time.monotonic() + HEALTH_PERIOD_S

    # ----- stepping --------------------------------------------------------------
    def _step(self, tick: int, inputs: Inputs, after: int | None = None) -> None:
        """Step the core; its outputs and what it consumed (and `after`, the previous step's tick when
        scheduled ticks were skipped) wait in the outbox for the step message."""
        outputs = self.core.step(tick, inputs)
        self.counters.steps += 1
        self._last_tick = tick
        for channel, bodies in outputs.items():
            if channel not in self.wiring.publishes:
                raise KeyError(f"{self.name} core output {channel!r} is not in mind.toml's publishes")
            schema = self.schemas[self.wiring.publishes[channel]]
            for body in bodies:
                self._outbox.add_output(channel, schema.name, schema.version, body)
        self._outbox.add_consumed(tick, inputs, after)

    def _publish(self, channel: str, tick: int, body: dict[str, Any]) -> None:
        seq = self._seq.get(channel, -1) + 1
        self._seq[channel] = seq
        schema = self.schemas[self.mind.schema_of(self.name, channel)]
        message = Message(schema.name, schema.version, self.name, seq, tick, body)
        self._publishers[channel].put(encode(message))
        self.counters.msgs_out += 1

    def _data_seqs(self) -> dict[str, int]:
        """The last seq published on each data channel of mind.toml (-1 before the first)."""
        return {c: self._outbox.seqs.get(c, -1) for c in self.wiring.publishes}

    def _send(self, tick: int, promise: dict[str, Any] | None = None) -> None:
        """Publish the step message, if it has outputs or a promise to carry.

        What a step consumed without publishing waits for the next step message (at most until
        the next health): only the recorder needs it, and a message that moves nothing for its
        consumers would cost each of them a wake-up.
        """
        if self._outbox.out or promise is not None:
            self._publish(STEP, tick, self._outbox.body(promise))

    def _promise(self, through: int, final: bool = False, tick: int | None = None) -> None:
        """Send the step message, with a promise if it moved (or the final one).

        `tick` is the step's tick; a promise made outside a step is stamped max(through, 0).
        """
        made = self._promiser.watermark(through, self._data_seqs(), final)
        if made is not None:
            self._send(made[0] if tick is None else tick, made[1])
        elif tick is not None:
            self._send(tick)

    def _past_end(self, tick: int) -> bool:
        return self.settings.ticks > 0 and tick > self.settings.ticks

    def _run_lockstep(self) -> None:
        tick = self.core.first_tick()
        self._promise(tick - 1)
        tick = self._join_at(tick)
        while not self.stopping:
            self._at = tick
            if self._past_end(tick):
                self._promise(self.settings.ticks, final=True)
                if self.is_clock:
                    self._wait_for_end()
                else:
                    done = f"{self.settings.prefix}/done/{self.name}"
                    self._done_token = self.session.liveliness().declare_token(done)
                return
            ready = functools.partial(self.lockstep.ready, tick)
            if not ready() and not self._wait(ready, functools.partial(self._on_stall, tick)):
                return
            self._step(tick, self.lockstep.take(tick))
            self._promise(self.core.next_output_tick(tick) - 1, tick=tick)
            tick = self.core.next_step_tick(tick)

    def _join_at(self, tick: int) -> int:
        """The tick to start at: `tick`, or (a process started again in a running mind) where its producers are.

        Every producer's first watermark comes at once: at a mind's start it is the producer's
        first promise, announcing nothing; to a process that joins late it is the producer's
        latest promise, published again because this consumer's token came back (`_on_token`).
        """

        def say() -> None:
            self.log.info("%s: waiting for the first promise of %s", self.name, ", ".join(self.lockstep.unheard()))

        if not self._wait(lambda: not self.lockstep.unheard(), say) or not self.lockstep.joined_late():
            return tick
        self.lockstep.adopt()
        start = max(tick, self.lockstep.resume_tick())
        start += (self.core.params.phase - start) % self.core.params.period
        self.log.info("%s: joining a running mind at tick %d", self.name, start)
        self._at = start
        self._promise(start - 1)
        return start

    def _on_stall(self, tick: int) -> None:
        """Lockstep waited long: say for what, so a hung mind explains itself."""
        waiting = ", ".join(self.lockstep.waiting(tick)) or "nothing"
        gone = [m for m in self.lockstep.producers if m not in self._alive]
        if gone:
            waiting += f"; {', '.join(gone)} not running: start it again to go on, or stop the mind"
        self.log.warning("%s: tick %d still waiting for %s", self.name, tick, waiting)

    def _on_done(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self._done.add(str(sample.key_expr).rsplit("/", 1)[-1])
        self.inbox.wake()

    def _wait_for_end(self) -> None:
        """The clock module ends the run: first let every module finish its last tick, then the recorder write it.

        A module that has stepped its last tick holds the token lida/<agent>/done/<module>;
        the clock asks for them (with history) only now, so no watermark of the run is its concern.
        The recorder declares lida/<agent>/done/recorder once it has written everything the
        modules sent before their done tokens: the clock's exit is what makes honcho stop the
        mind, so waiting for it means a recorder far behind under load is never killed mid-run.
        """
        others = [m for m in self.mind.names if m != self.name]
        done_sub = self.session.liveliness().declare_subscriber(
            f"{self.settings.prefix}/done/*", self._on_done, history=True
        )
        self._wait_done(others, "its last tick stepped")
        if RECORDER in self.mind.processes and RECORDER in self._alive:
            self._wait_done([RECORDER], "the run written")
        done_sub.undeclare()
        self._linger()

    def _wait_done(self, modules: list[str], what: str) -> None:
        """Pump until each of `modules` holds its done token (at most END_WAIT_S), saying for whom every few seconds."""
        deadline = time.monotonic() + END_WAIT_S

        def late() -> list[str]:
            return [m for m in modules if m not in self._done]

        def say() -> None:
            self.log.info("%s: waiting for the done token (%s) of %s", self.name, what, ", ".join(late()))

        self._wait(lambda: not late() or time.monotonic() > deadline, say)
        if late() and not self.stopping:
            self.log.warning("%s: ending without the done token (%s) of %s", self.name, what, ", ".join(late()))

    def _linger(self) -> None:
        """Keep the session up a moment so the last messages reach everyone."""
        end = time.monotonic() + DRAIN_S
        while time.monotonic() < end and not self.stopping:
            self._pump(0.05)

    def _run_realtime_clock(self) -> None:
        """Pace the ticks to the wall clock, waking only for what is due or what arrives.

        A tick that publishes (the core's next output, a clock message) is stepped when the
        wall clock reaches it; the ticks between are stepped when something arrives or the
        next publishing tick is due, and what arrived is applied from the tick the wall clock
        had reached on its arrival (or the next tick to step, if that is later). So the physics
        sees each input at the same tick as if it slept tick by tick, with a tenth of the wake-ups.
        """
        start = time.monotonic()
        per_tick = 0.001 / self.settings.rate
        tick = self.core.first_tick()
        arrived = False
        while not self.stopping and not self._past_end(tick):
            reached = int((time.monotonic() - start) / per_tick)
            if reached < tick and not arrived:
                event = min(self.core.next_output_tick(tick - 1), -(-tick // CLOCK_EVERY) * CLOCK_EVERY)
                arrived = self._pump(start + event * per_tick - time.monotonic()) > 0
                continue
            arrived = False
            arrival = max(reached, tick)
            while tick < arrival and not self._past_end(tick):  # nothing new arrived for these ticks
                self._clock_step(tick, {})
                tick += 1
            if self._past_end(tick):
                break
            self._pump(0)
            self._clock_step(tick, self.lockstep.take())
            tick = self.core.next_step_tick(tick)
        self._linger()

    def _clock_step(self, tick: int, inputs: Inputs) -> None:
        self._at = tick
        if tick % CLOCK_EVERY == 0:
            self._publish("clock", tick, {"rate": self.settings.rate, "every": CLOCK_EVERY})
        self._step(tick, inputs)
        self._send(tick)

    def _run_realtime(self) -> None:
        tick = self.core.first_tick()
        warmed = False
        while not self.stopping and not self._past_end(tick):
            if not warmed and (reference := self._clocks.reference(time.monotonic())) >= 0:
                # A first step message, empty, as soon as the module has a time: a Zenoh publisher's first
                # put is slow (tens of ms, measured), and paid here it does not hold up a step with outputs.
                self._publish(STEP, reference, self._outbox.body())
                warmed = True
            clock = self._clocks.trusted
            now = clock.now(time.monotonic())
            if tick > now:
                heard = clock.tick >= 0 and tick <= clock.tick + clock.every
                # Sleep until the pace reaches the tick, or (past the clock's horizon) until the next clock.
                wait = clock.wall_of(tick) - time.monotonic() if heard else 0.05
                self._pump(min(max(wait, 0.0), 0.05))
                continue
            due = max(tick, self._latest_due(min(now, self.settings.ticks) if self.settings.ticks else now))
            if self.counters.steps == 0 and due > tick + CLOCK_EVERY:
                self.log.info("%s: joining a running mind at tick %d", self.name, due)
            self.counters.skipped += (due - tick) // self.core.params.period
            self._pump(0)
            self._step(due, self.lockstep.take(), self._last_tick if due > tick else None)
            self._send(due)
            tick = self.core.next_step_tick(due)

    # ----- health ----------------------------------------------------------------
    def _publish_health(self) -> None:
        self._next_health = time.monotonic() + HEALTH_PERIOD_S
        if self._outbox.consumed:  # what was consumed since the last step message goes out now
            with contextlib.suppress(Exception):  # the session may already be closing
                self._publish(STEP, max(self._last_tick, 0), self._outbox.body())
        c = self.counters
        newest = max(self._newest, self._clocks.trusted.now(time.monotonic()))
        if self.settings.ticks > 0:
            newest = min(newest, self.settings.ticks + 1)  # nothing past the end is due
        body = {
            "pacing": self.settings.pacing,
            "tick": self._last_tick,
            "steps": c.steps,
            "msgs_in": c.msgs_in,
            "msgs_out": c.msgs_out,
            "invalid": c.invalid,
            "dropped": self.inbox.dropped,
            "tick_lag": self._lag(newest),
            "skipped": c.skipped,
            "wait_ms": round(c.wait_s * 1000.0, 3),
        }
        c.wait_s = 0.0
        with contextlib.suppress(Exception):  # the session may already be closing
            self._publish("health", max(self._last_tick, 0), body)

    def _latest_due(self, tick: int) -> int:
        """The module's latest scheduled tick at or before `tick`."""
        period, phase = self.core.params.period, self.core.params.phase
        return tick - (tick - phase) % period

    def _lag(self, newest: int) -> int:
        """How many ticks the last step is behind the latest scheduled tick before the newest one seen.

        A tick that has only just come is not late: a module on time reports 0, one a step behind its period.
        """
        if newest < 1 or self._last_tick < 0:
            return 0
        return max(0, self._latest_due(newest - 1) - self._last_tick)
