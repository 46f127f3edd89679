"""The one runtime shell every module runs in: Zenoh, the start-up barrier, stepping, health, signals.

The shell owns everything that is not cognition. It opens the session, declares a subscriber
per consumed key, waits for the whole mind, and runs the loop of its pacing (`pacing.py`:
lockstep, the realtime clock, or a realtime follower). Input enters through the `Boundary`
(decode, validate, trust, count; bad input is counted, logged once per key and reason, and
dropped). The shell steps the core, publishes one step message per step (its outputs, what
it consumed and its lockstep promise; `step.py`), keeps the liveliness token and the health
channel, and closes cleanly on SIGTERM or SIGINT.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
import time
from collections.abc import Callable
from typing import Any

import zenoh

from .boundary import Boundary, Counters
from .core import Core, Inputs
from .envelope import Message, encode
from .lockstep import Lockstep, Port, Promiser
from .pacing import loop_for
from .schemas import Registry, registry
from .settings import Settings
from .step import STEP, Outbox
from .wiring import Wiring, wiring
from .zenoh_session import Interrupted, open_session

__all__ = ["Shell", "subscribed_keys"]

HEALTH_PERIOD_S = 1.0
STALL_WARN_S = 5.0
DRAIN_S = 0.5


def subscribed_keys(mind: Wiring, name: str, pacing: str) -> list[str]:
    """The `module/channel` keys `name` subscribes to in `pacing` (PROTOCOL.md section 1), sorted."""
    wired = mind[name]
    keys = {f"{m}/{STEP}" for m in wired.producers}
    if pacing != "lockstep" and mind.clock != name:
        keys.add(f"{mind.clock}/clock")
    return sorted(keys)


class Shell:
    """Runs one core as one process of the mind."""

    boundary_class = Boundary  # what judges input; a test program may swap in a faulty one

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
        self.counters = Counters()
        self.stopping = False
        self.lockstep = Lockstep(Port(i.module, i.channel, i.port) for i in self.wiring.inputs)
        self.boundary = self.boundary_class(
            name, settings, self.mind, self.schemas, self.lockstep, self.counters, self.on_comeback
        )
        self.outbox = Outbox()  # what the next step message says; it holds the data channels' seqs
        self.last_tick = -1
        self._seq: dict[str, int] = {}  # last seq of each runtime channel (step, health, clock)
        self._consumers = {m for m in self.mind.names if any(i.module == name for i in self.mind[m].inputs)}
        self._done_token: Any = None
        self._promiser = Promiser()
        self._next_health = 0.0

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
            self.wait_for_mind()
            if not self.stopping:
                loop_for(self).run()
            if not self.is_clock:
                while not self.stopping:
                    self.pump(0.1)
            return 0
        finally:
            if self.boundary.started:
                self.publish_health()
            self.core.stop()
            self._close()

    def _install_signals(self) -> None:
        def stop(signum: int, _frame: Any) -> None:
            self.log.info("%s: stopping on %s", self.name, signal.Signals(signum).name)
            self.stopping = True
            self.boundary.inbox.wake()

        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, stop)
            signal.signal(signal.SIGINT, stop)

    def _declare(self) -> None:
        s, b = self.session, self.boundary
        keys = [f"{self.settings.prefix}/{key}" for key in subscribed_keys(self.mind, self.name, self.settings.pacing)]
        self._subscribers = [s.declare_subscriber(key, b.on_sample) for key in keys]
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
        self._alive_sub = s.liveliness().declare_subscriber(f"{self.settings.prefix}/alive/*", b.on_alive, history=True)
        self._token = s.liveliness().declare_token(f"{self.settings.prefix}/alive/{self.name}")
        self._next_health = time.monotonic() + HEALTH_PERIOD_S

    def declare_done(self) -> None:
        """Hold lida/<agent>/done/<module>: this module has stepped its last tick (the clock waits for it)."""
        self._done_token = self.session.liveliness().declare_token(f"{self.settings.prefix}/done/{self.name}")

    def _close(self) -> None:
        entities = [self._done_token, self._token, self._alive_sub, *self._subscribers, *self._publishers.values()]
        for entity in [e for e in entities if e is not None]:
            with contextlib.suppress(Exception):  # closing anyway; nothing to save
                entity.undeclare()
        self.session.close()

    def on_comeback(self, module: str) -> None:
        """A consumer came back (rule 9): in lockstep, greet it with this module's promise, so it can join."""
        if self.settings.pacing == "lockstep" and module in self._consumers:
            made = self._promiser.again(self._data_seqs())
            if made is not None:
                self.send(*made)

    # ----- waiting ---------------------------------------------------------------
    def pump(self, timeout: float) -> int:
        """Let the boundary take what arrived (waiting up to `timeout`), and publish health when due."""
        count = self.boundary.pump(timeout)
        if self.boundary.started and time.monotonic() >= self._next_health:
            self.publish_health()
        return count

    def wait(self, condition: Callable[[], bool], what: Callable[[], None] | None = None) -> bool:
        """Pump until condition holds; False if stopping first. `what` says why, every few seconds."""
        warn_at = time.monotonic() + STALL_WARN_S
        while not condition():
            if self.stopping:
                return False
            self.pump(0.1)
            if what is not None and time.monotonic() > warn_at:
                what()
                warn_at = time.monotonic() + STALL_WARN_S
        return not self.stopping

    def wait_for_mind(self) -> None:
        """Start only when every process of the mind (and the recorder) is there."""

        def missing() -> list[str]:
            return [m for m in self.required if m not in self.boundary.alive]

        def say() -> None:
            self.log.info("%s: waiting for %s", self.name, ", ".join(missing()))

        if self.wait(lambda: not missing(), say):
            self.log.info("%s: all of the mind is up (%s pacing)", self.name, self.settings.pacing)
            # Nothing goes out before the barrier, health included: the recorder may not be up yet.
            self.boundary.started = True
            self._next_health = time.monotonic() + HEALTH_PERIOD_S

    def linger(self) -> None:
        """Keep the session up a moment so the last messages reach everyone."""
        end = time.monotonic() + DRAIN_S
        while time.monotonic() < end and not self.stopping:
            self.pump(0.05)

    # ----- stepping --------------------------------------------------------------
    def step(self, tick: int, inputs: Inputs, after: int | None = None) -> None:
        """Step the core; its outputs and what it consumed (and `after`, the previous step's tick when
        scheduled ticks were skipped) wait in the outbox for the step message."""
        outputs = self.core.step(tick, inputs)
        self.counters.steps += 1
        self.last_tick = tick
        for channel, bodies in outputs.items():
            if channel not in self.wiring.publishes:
                raise KeyError(f"{self.name} core output {channel!r} is not in mind.toml's publishes")
            schema = self.schemas[self.wiring.publishes[channel]]
            for body in bodies:
                self.outbox.add_output(channel, schema.name, schema.version, body)
        self.outbox.add_consumed(tick, inputs, after)

    def past_end(self, tick: int) -> bool:
        return self.settings.ticks > 0 and tick > self.settings.ticks

    def latest_due(self, tick: int) -> int:
        """The module's latest scheduled tick at or before `tick`."""
        period, phase = self.core.params.period, self.core.params.phase
        return tick - (tick - phase) % period

    # ----- publishing ------------------------------------------------------------
    def publish(self, channel: str, tick: int, body: dict[str, Any]) -> None:
        seq = self._seq.get(channel, -1) + 1
        self._seq[channel] = seq
        schema = self.schemas[self.mind.schema_of(self.name, channel)]
        message = Message(schema.name, schema.version, self.name, seq, tick, body)
        self._publishers[channel].put(encode(message))
        self.counters.msgs_out += 1

    def _data_seqs(self) -> dict[str, int]:
        """The last seq published on each data channel of mind.toml (-1 before the first)."""
        return {c: self.outbox.seqs.get(c, -1) for c in self.wiring.publishes}

    def send(self, tick: int, promise: dict[str, Any] | None = None) -> None:
        """Publish the step message, if it has outputs or a promise to carry.

        What a step consumed without publishing waits for the next step message (at most until
        the next health): only the recorder needs it, and a message that moves nothing for its
        consumers would cost each of them a wake-up.
        """
        if self.outbox.out or promise is not None:
            self.publish(STEP, tick, self.outbox.body(promise))

    def promise(self, through: int, final: bool = False, tick: int | None = None) -> None:
        """Send the step message, with a promise if it moved (or the final one).

        `tick` is the step's tick; a promise made outside a step is stamped max(through, 0).
        """
        made = self._promiser.watermark(through, self._data_seqs(), final)
        if made is not None:
            self.send(made[0] if tick is None else tick, made[1])
        elif tick is not None:
            self.send(tick)

    # ----- health ----------------------------------------------------------------
    def publish_health(self) -> None:
        self._next_health = time.monotonic() + HEALTH_PERIOD_S
        if self.outbox.consumed:  # what was consumed since the last step message goes out now
            with contextlib.suppress(Exception):  # the session may already be closing
                self.publish(STEP, max(self.last_tick, 0), self.outbox.body())
        c = self.counters
        newest = max(self.boundary.newest, self.boundary.clocks.trusted.now(time.monotonic()))
        if self.settings.ticks > 0:
            newest = min(newest, self.settings.ticks + 1)  # nothing past the end is due
        body = {
            "pacing": self.settings.pacing,
            "tick": self.last_tick,
            "steps": c.steps,
            "msgs_in": c.msgs_in,
            "msgs_out": c.msgs_out,
            "invalid": c.invalid,
            "dropped": self.boundary.inbox.dropped,
            "tick_lag": self._lag(newest),
            "skipped": c.skipped,
            "wait_ms": round(c.wait_s * 1000.0, 3),
        }
        c.wait_s = 0.0
        with contextlib.suppress(Exception):  # the session may already be closing
            self.publish("health", max(self.last_tick, 0), body)

    def _lag(self, newest: int) -> int:
        """How many ticks the last step is behind the latest scheduled tick before the newest one seen.

        A tick that has only just come is not late: a module on time reports 0, one a step behind its period.
        """
        if newest < 1 or self.last_tick < 0:
            return 0
        return max(0, self.latest_due(newest - 1) - self.last_tick)
