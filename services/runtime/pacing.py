"""The three ways a module's ticks are paced, each a loop over the shell's step and the pure rules.

- `LockstepLoop`: the rule of `lockstep.Lockstep`: step t once every producer has promised
  through t - 1 and all it promised has arrived; consume what is stamped before t. The clock
  module ends the run once every module holds its done token.
- `RealtimeClock`: the clock module paces ticks to the wall clock (times LIDA_RATE) and says
  where it is every `CLOCK_EVERY` ticks.
- `RealtimeFollower`: every other module steps its scheduled ticks as the clock's pace brings
  them, never more than `CLOCK_EVERY` ticks past the last clock heard, and consumes whatever
  has arrived: LIDA's true asynchrony. One that falls behind steps only its latest due tick
  (the core sees the elapsed ticks) and counts the steps it skipped in health.

A loop decides when to step and what to consume; the shell steps, publishes and pumps.
"""

from __future__ import annotations

import functools
import time
from typing import TYPE_CHECKING

import zenoh

from .core import Inputs
from .step import STEP
from .wiring import RECORDER

if TYPE_CHECKING:
    from .shell import Shell

__all__ = ["CLOCK_EVERY", "LockstepLoop", "RealtimeClock", "RealtimeFollower", "loop_for"]

CLOCK_EVERY = 50  # ticks between realtime clock messages
END_WAIT_S = 60.0


class LockstepLoop:
    """Step each scheduled tick once the promises allow it (PROTOCOL.md section 3)."""

    def __init__(self, shell: Shell) -> None:
        self.shell = shell
        self._done: set[str] = set()

    def run(self) -> None:
        shell, core = self.shell, self.shell.core
        tick = core.first_tick()
        shell.promise(tick - 1)
        tick = self._join_at(tick)
        while not shell.stopping:
            shell.boundary.at = tick
            if shell.past_end(tick):
                shell.promise(shell.settings.ticks, final=True)
                if shell.is_clock:
                    self._wait_for_end()
                else:
                    shell.declare_done()
                return
            ready = functools.partial(shell.lockstep.ready, tick)
            if not ready() and not shell.wait(ready, functools.partial(self._on_stall, tick)):
                return
            shell.step(tick, shell.lockstep.take(tick))
            shell.promise(core.next_output_tick(tick) - 1, tick=tick)
            tick = core.next_step_tick(tick)

    def _join_at(self, tick: int) -> int:
        """The tick to start at: `tick`, or (a process started again in a running mind) where its producers are.

        Every producer's first watermark comes at once: at a mind's start it is the producer's
        first promise, announcing nothing; to a process that joins late it is the producer's
        latest promise, published again because this consumer's token came back (`Shell.on_comeback`).
        """
        shell, lockstep = self.shell, self.shell.lockstep

        def say() -> None:
            shell.log.info("%s: waiting for the first promise of %s", shell.name, ", ".join(lockstep.unheard()))

        if not shell.wait(lambda: not lockstep.unheard(), say) or not lockstep.joined_late():
            return tick
        lockstep.adopt()
        start = max(tick, lockstep.resume_tick())
        start += (shell.core.params.phase - start) % shell.core.params.period
        shell.log.info("%s: joining a running mind at tick %d", shell.name, start)
        shell.boundary.at = start
        shell.promise(start - 1)
        return start

    def _on_stall(self, tick: int) -> None:
        """Lockstep waited long: say for what, so a hung mind explains itself."""
        shell = self.shell
        waiting = ", ".join(shell.lockstep.waiting(tick)) or "nothing"
        gone = [m for m in shell.lockstep.producers if m not in shell.boundary.alive]
        if gone:
            waiting += f"; {', '.join(gone)} not running: start it again to go on, or stop the mind"
        shell.log.warning("%s: tick %d still waiting for %s", shell.name, tick, waiting)

    def _on_done(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self._done.add(str(sample.key_expr).rsplit("/", 1)[-1])
        self.shell.boundary.inbox.wake()

    def _wait_for_end(self) -> None:
        """The clock module ends the run: first let every module finish its last tick, then the recorder write it.

        A module that has stepped its last tick holds the token lida/<agent>/done/<module>;
        the clock asks for them (with history) only now, so no watermark of the run is its concern.
        The recorder declares lida/<agent>/done/recorder once it has written everything the
        modules sent before their done tokens: the clock's exit is what makes honcho stop the
        mind, so waiting for it means a recorder far behind under load is never killed mid-run.
        """
        shell = self.shell
        others = [m for m in shell.mind.names if m != shell.name]
        done_sub = shell.session.liveliness().declare_subscriber(
            f"{shell.settings.prefix}/done/*", self._on_done, history=True
        )
        self._wait_done(others, "its last tick stepped")
        if RECORDER in shell.mind.processes and RECORDER in shell.boundary.alive:
            self._wait_done([RECORDER], "the run written")
        done_sub.undeclare()
        shell.linger()

    def _wait_done(self, modules: list[str], what: str) -> None:
        """Pump until each of `modules` holds its done token (at most END_WAIT_S), saying for whom every few seconds."""
        shell = self.shell
        deadline = time.monotonic() + END_WAIT_S

        def late() -> list[str]:
            return [m for m in modules if m not in self._done]

        def say() -> None:
            shell.log.info("%s: waiting for the done token (%s) of %s", shell.name, what, ", ".join(late()))

        shell.wait(lambda: not late() or time.monotonic() > deadline, say)
        if late() and not shell.stopping:
            shell.log.warning("%s: ending without the done token (%s) of %s", shell.name, what, ", ".join(late()))


class RealtimeClock:
    """The clock module in realtime: its ticks paced to the wall clock, a clock message every CLOCK_EVERY."""

    def __init__(self, shell: Shell) -> None:
        self.shell = shell

    def run(self) -> None:
        """Pace the ticks to the wall clock, waking only for what is due or what arrives.

        A tick that publishes (the core's next output, a clock message) is stepped when the
        wall clock reaches it; the ticks between are stepped when something arrives or the
        next publishing tick is due, and what arrived is applied from the tick the wall clock
        had reached on its arrival (or the next tick to step, if that is later). So the physics
        sees each input at the same tick as if it slept tick by tick, with a tenth of the wake-ups.
        """
        shell = self.shell
        start = time.monotonic()
        per_tick = 0.001 / shell.settings.rate
        tick = shell.core.first_tick()
        arrived = False
        while not shell.stopping and not shell.past_end(tick):
            reached = int((time.monotonic() - start) / per_tick)
            if reached < tick and not arrived:
                event = min(shell.core.next_output_tick(tick - 1), -(-tick // CLOCK_EVERY) * CLOCK_EVERY)
                arrived = shell.pump(start + event * per_tick - time.monotonic()) > 0
                continue
            arrived = False
            arrival = max(reached, tick)
            while tick < arrival and not shell.past_end(tick):  # nothing new arrived for these ticks
                self.step(tick, {})
                tick += 1
            if shell.past_end(tick):
                break
            shell.pump(0)
            self.step(tick, shell.lockstep.take())
            tick = shell.core.next_step_tick(tick)
        shell.linger()

    def step(self, tick: int, inputs: Inputs) -> None:
        """One tick of the clock: its clock message when due, the core's step, the step message."""
        shell = self.shell
        shell.boundary.at = tick
        if tick % CLOCK_EVERY == 0:
            shell.publish("clock", tick, {"rate": shell.settings.rate, "every": CLOCK_EVERY})
        shell.step(tick, inputs)
        shell.send(tick)


class RealtimeFollower:
    """A module other than the clock in realtime: it steps what the clock's pace has made due."""

    def __init__(self, shell: Shell) -> None:
        self.shell = shell

    def run(self) -> None:
        shell, core = self.shell, self.shell.core
        clocks = shell.boundary.clocks
        tick = core.first_tick()
        warmed = False
        while not shell.stopping and not shell.past_end(tick):
            if not warmed and (reference := clocks.reference(time.monotonic())) >= 0:
                # A first step message, empty, as soon as the module has a time: a Zenoh publisher's first
                # put is slow (tens of ms, measured), and paid here it does not hold up a step with outputs.
                shell.publish(STEP, reference, shell.outbox.body())
                warmed = True
            clock = clocks.trusted
            now = clock.now(time.monotonic())
            if tick > now:
                heard = clock.tick >= 0 and tick <= clock.tick + clock.every
                # Sleep until the pace reaches the tick, or (past the clock's horizon) until the next clock.
                wait = clock.wall_of(tick) - time.monotonic() if heard else 0.05
                shell.pump(min(max(wait, 0.0), 0.05))
                continue
            due = max(tick, shell.latest_due(min(now, shell.settings.ticks) if shell.settings.ticks else now))
            if shell.counters.steps == 0 and due > tick + CLOCK_EVERY:
                shell.log.info("%s: joining a running mind at tick %d", shell.name, due)
            shell.counters.skipped += (due - tick) // core.params.period
            shell.pump(0)
            shell.step(due, shell.lockstep.take(), shell.last_tick if due > tick else None)
            shell.send(due)
            tick = core.next_step_tick(due)


def loop_for(shell: Shell) -> LockstepLoop | RealtimeClock | RealtimeFollower:
    """The loop this module runs, by the mind's pacing and whether it is the clock."""
    if shell.settings.pacing == "lockstep":
        return LockstepLoop(shell)
    return RealtimeClock(shell) if shell.is_clock else RealtimeFollower(shell)
