"""Motor priming with tension: the extended SMS of Dong 2016, ch. 7 (lines 1495-1560).

The original SMS creates a motor plan only when a selected behavior arrives, so sensory data
perceived before that (the prime) never reaches action execution. The extension adds three
things, each written here as data the core interprets:

- *expectation*: the instructions make the agent expect an impending movement, which
  pre-selects motor plan templates (``PrimingParams.expected``: Schmidt's up-right and
  down-left). Each such template awaits a target at one place: its network file's
  ``[priming]`` table says which dorsal data is that target (``cue``) and which command
  values the data specifies (``bind``; ``subsumption.PrimingSpec``);
- *priming*: the onset of a pre-selected template's cue in the dorsal stream, before any
  behavior, specifies a *ready* motor plan, which waits to run;
- *tension* (``Tension``): "0 by default" when the plan is created; while it waits it
  "accumulates its desire to run by adding to the value of tension"; once it runs it
  "releases its tension" (lines 1514-1517), both quickly ("even at an interval of 1 ms,
  change in tension is still observable"). The chapter gives the shape, not the numbers.
  They and the function's shape are those of Dong's own priming agent (CognitiveComputing-
  ResearchGroup/priming-sim, branch origLIDA): a waiting plan's n-th tick adds
  ``growth - slowing * n`` (never less than 0; ``pointingMPT.addTesion``, theta2 = 14.5,
  theta1 = -0.1), so the rise is quick at first and slows, and stops after 145 ticks at 1044;
  a running plan loses ``release`` a tick down to 0 (8; ``PrimingSensoryMotorSystem.
  TENSION_REMOVED_PERRUN``). So the difference between two plans' tensions depends on how long
  each waited, not only on how much earlier one was made: the mind's latencies count.

When the selected behavior arrives it starts every ready plan, and gives its own plan a
specified force (``force``) that lasts the whole movement; the tension's force dies away.
A plan's *power* is its tension's force, ``to_force`` per unit of tension (0.02;
``pointingMPT.TENSION_TO_FORCE_RATE``); the behavior's own plan has at least the behavior's
force (``pointingMPT.update``: a selected plan's force below ``MOVING_FORCE_DEF`` = 10 is raised
to it). Its commands on a declared line send their motor maps scaled by its power, and the
forces of all running plans on one motor add up (line 1547: "the total force applied from the
different commands will be combined"). Power is in the agent's units of force; each network's
command maps one unit to newtons on its motor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class TensionParams:
    """How a motor plan's tension rises while it waits and falls once it runs (Dong's priming agent's values)."""

    growth: float = 14.5  # tension the first tick of waiting adds, less `slowing` each further tick (theta2)
    slowing: float = 0.1  # how much less each further tick of waiting adds (-theta1); 0: a linear rise
    release: float = 8.0  # tension a running plan loses per tick, down to 0 (TENSION_REMOVED_PERRUN)
    to_force: float = 0.02  # force per unit of tension (TENSION_TO_FORCE_RATE)

    def check(self) -> None:
        """Reject a tension that cannot rise or fall, naming the key."""
        for name in ("growth", "slowing", "release", "to_force"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: expected a number >= 0, got {value!r}")
        if self.release == 0:
            raise ValueError("release: expected a number > 0 (tension per tick), got 0: a plan would never let go")

    def waited(self, ticks: int) -> float:
        """The tension after `ticks` ticks of waiting: the sum of what each tick added."""
        if ticks <= 0 or self.growth == 0:
            return 0.0
        n = ticks if self.slowing == 0 else min(ticks, math.floor(self.growth / self.slowing))
        return n * self.growth - self.slowing * n * (n + 1) / 2.0


@dataclass(frozen=True)
class PrimingParams:
    """The extended SMS (ch. 7); with no ``expected`` templates it is the original SMS."""

    expected: list[str] = field(default_factory=list)  # templates the instructions' expectation pre-selects
    tension: TensionParams = TensionParams()  # how a plan's tension rises while it waits and falls once it runs
    force: float = 10.0  # the behavior's specified force for its own plan, all the movement (MOVING_FORCE_DEF)
    max_force: float = 8.0  # the movement's maximal total force, in the same units (its template's limit says where)
    speedup: float = 0.0  # how much the limit rises per metre the movement has strayed the wrong way (1/m; 0: fixed)
    wait_limit: int = 2000  # ticks a ready plan waits for a behavior before it is given up
    movement_limit: int = 1500  # ticks a movement may run without its own plan arriving before it is abandoned

    @property
    def enabled(self) -> bool:
        """Whether the SMS primes at all (the original SMS does not)."""
        return bool(self.expected)

    def limit(self, strayed: float) -> float:
        """The movement's maximal total force once it has strayed `strayed` m the wrong way (line 1609).

        The chapter tunes the maximal speed "dynamically": a participant "would correct his or her
        movement with higher maximal speed when the finger was moving further towards the wrong
        direction". Here the limit grows linearly with the farthest the movement has gone the wrong
        way; that distance comes from the movement, never from the blank.
        """
        return self.max_force * (1.0 + self.speedup * max(0.0, strayed))

    def check(self) -> None:
        """Reject a priming declaration that cannot run, naming the key."""
        if not all(isinstance(t, str) and t for t in self.expected):
            raise ValueError(f"expected: expected a list of template names, got {self.expected!r}")
        for name in ("force", "max_force", "speedup"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: expected a number >= 0, got {value!r}")
        for name in ("wait_limit", "movement_limit"):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
                raise ValueError(f"{name}: expected an integer >= 1 (ticks), got {value!r}")
        try:
            self.tension.check()
        except ValueError as exc:
            raise ValueError(f"tension.{exc}") from None


@dataclass
class Tension:
    """One motor plan's tension: a function of how long it waited and how long it has run."""

    params: TensionParams
    created: int  # tick the plan was created (prepared)
    started: int | None = None  # tick it started to run
    at_start: float = 0.0  # its tension when it started

    def start(self, tick: int) -> None:
        """The plan starts to run: from now on its tension falls from what it accumulated."""
        if self.started is None:
            self.at_start = self.waiting(tick)
            self.started = tick

    def waiting(self, tick: int) -> float:
        """The tension of a plan still waiting at `tick`: 0 when created, rising with the wait."""
        return self.params.waited(tick - self.created)

    def value(self, tick: int) -> float:
        """The tension at `tick`: rising while it waits, falling by ``release`` a tick once it runs."""
        if self.started is None:
            return self.waiting(tick)
        return max(0.0, self.at_start - self.params.release * max(0, tick - self.started))

    def force(self, tick: int) -> float:
        """The force its tension gives the plan's commands at `tick`."""
        return self.params.to_force * self.value(tick)
