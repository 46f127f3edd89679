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
  "releases its tension" (line 1514-1517), both quickly ("even at an interval of 1 ms,
  change in tension is still observable"). The chapter gives the shape, not the numbers:
  here the rise is linear in the waiting time (``rise`` per tick, up to ``limit``) and the
  fall exponential with a half-life (``half_life`` ticks); all three are calibrated, not the
  dissertation's.

When the selected behavior arrives it starts every ready plan, and gives its own plan a
specified force (``force``) that lasts the whole movement; the tension's force dies away.
A plan's *power* is its tension plus that force; its commands on a declared line send their
motor maps scaled by its power, and the forces of all running plans on one motor add up
(line 1547: "the total force applied from the different commands will be combined").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class TensionParams:
    """How a motor plan's tension rises while it waits and falls once it runs (calibrated, ours)."""

    rise: float = 0.2  # tension (N) gained per tick of waiting: linear in the waiting time
    limit: float = 1000.0  # N, the most tension a waiting plan accumulates
    half_life: float = 15.0  # ticks for a running plan's tension to halve

    def check(self) -> None:
        """Reject a tension that cannot rise or fall."""
        if not (math.isfinite(self.rise) and self.rise >= 0):
            raise ValueError(f"rise: expected a number >= 0 (N per tick), got {self.rise!r}")
        if not (math.isfinite(self.limit) and self.limit >= 0):
            raise ValueError(f"limit: expected a number >= 0 (N), got {self.limit!r}")
        if not (math.isfinite(self.half_life) and self.half_life > 0):
            raise ValueError(f"half_life: expected a number > 0 (ticks), got {self.half_life!r}")


@dataclass(frozen=True)
class PrimingParams:
    """The extended SMS (ch. 7); with no ``expected`` templates it is the original SMS."""

    expected: list[str] = field(default_factory=list)  # templates the instructions' expectation pre-selects
    tension: TensionParams = TensionParams()  # how a plan's tension rises while it waits and falls once it runs
    force: float = 1.5  # N, the behavior's specified force for its own plan, lasting the whole movement
    wait_limit: int = 2000  # ticks a ready plan waits for a behavior before it is given up
    movement_limit: int = 1500  # ticks a movement may run without its own plan arriving before it is abandoned

    @property
    def enabled(self) -> bool:
        """Whether the SMS primes at all (the original SMS does not)."""
        return bool(self.expected)

    def check(self) -> None:
        """Reject a priming declaration that cannot run, naming the key."""
        if not all(isinstance(t, str) and t for t in self.expected):
            raise ValueError(f"expected: expected a list of template names, got {self.expected!r}")
        if not (math.isfinite(self.force) and self.force >= 0):
            raise ValueError(f"force: expected a number >= 0 (N), got {self.force!r}")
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
        p = self.params
        return min(p.limit, p.rise * max(0, tick - self.created))

    def value(self, tick: int) -> float:
        """The tension at `tick`: rising while it waits, halving every ``half_life`` ticks once it runs."""
        if self.started is None:
            return self.waiting(tick)
        return self.at_start * 0.5 ** (max(0, tick - self.started) / self.params.half_life)
