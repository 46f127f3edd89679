"""The experimenter: stimuli it presents to the agent on a declared schedule.

Kept apart from the world and the robot (dm_control's task/arena split): the world
knows physics, the experimenter knows when a stimulus such as "stop" is shown. A
stimulus appears in the sensor frames whose tick falls in [start, start + duration).

Chapter 5's lift (``LiftTrials``): the experimenter hands the robot an object of a
mass the agent does not know, lets it lift, says "stop" at a chosen time and then
shows it where its hand really is (``LiftProtocol.feedback_on``), trial after trial.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Stimulus:
    """One presentation of a named stimulus."""

    name: str  # what sensory memory's detectors look for, e.g. "stop"
    start: int  # first tick it is shown
    duration: int = 100  # ticks it stays shown

    def check(self) -> None:
        """A stimulus needs a name and a non-empty presentation."""
        if not self.name:
            raise ValueError(f"name: expected a non-empty string, got {self.name!r}")
        if self.start < 0 or self.duration < 1:
            raise ValueError(f"start: expected start >= 0 and duration >= 1, got {self.start}, {self.duration}")

    def shown(self, tick: int) -> bool:
        """True while the stimulus is presented."""
        return self.start <= tick < self.start + self.duration


@dataclass(frozen=True)
class Trials:
    """Consecutive trials: once the object has been held off the floor for `hold_ticks`, it is put back.

    Only the object: the robot is left where it is, its base wherever the last grip's reactions rolled it.
    """

    enabled: bool = False  # true: the experimenter starts a new trial after each successful grip
    hold_ticks: int = 500  # ticks the object must stay lifted and held before it is put back
    placement_jitter: float = 0.0  # m, the experimenter puts it back within this much of its place (x), uniformly

    def check(self) -> None:
        """A trial needs a positive holding time."""
        if self.hold_ticks < 1:
            raise ValueError(f"hold_ticks: expected an integer >= 1, got {self.hold_ticks}")
        if not 0.0 <= self.placement_jitter <= 0.05:
            raise ValueError(f"placement_jitter: expected a number in [0, 0.05] m, got {self.placement_jitter}")


class TrialProtocol:
    """Counts how long the current grip has held; says when to put the object back."""

    def __init__(self, trials: Trials) -> None:
        self.trials = trials
        self.held_for = 0
        self.completed = 0

    def observe_ticks(self, truth: dict, ticks: int) -> bool:
        """Called every `ticks` ticks with ground truth; True when the object should be put back."""
        if not self.trials.enabled:
            return False
        held = bool(truth.get("object_lifted")) and bool(truth.get("object_held"))
        self.held_for = self.held_for + ticks if held else 0
        return self.held_for >= self.trials.hold_ticks

    def next_trial(self) -> None:
        """The object is back: the next trial starts."""
        self.held_for = 0
        self.completed += 1


def stimuli_at(schedule: list[Stimulus], tick: int) -> list[str]:
    """Names of the stimuli shown at `tick`, in declaration order, without repeats."""
    names: list[str] = []
    for stimulus in schedule:
        if stimulus.shown(tick) and stimulus.name not in names:
            names.append(stimulus.name)
    return names


#: The stimulus the lift experimenter shows to stop the lift.
STOP = "stop"


@dataclass(frozen=True)
class LiftTrials:
    """Chapter 5's lift trials: grip, lift, stop on the experimenter's word, see the hand.

    Trial k starts at tick T_k (T_0 = ``first``, T_{k+1} = T_k + stops[k] + tail): the arm
    is put at rest at the start pose (fingertips at ``start``, gripper open to
    ``aperture``, around the object), the object back at its place at rest, its mass
    ``masses[k % len]``. "stop" is shown from T_k + stops[k % len] for ``stop_duration``
    ticks; from then until the trial ends the frames carry the hand's true position.
    Lists cycle independently: lengths without a common factor vary their pairing. Both
    lists are the scenario's to declare (empty by default; enabled needs them).
    """

    enabled: bool = False  # true: the experimenter runs lift trials (and the arm starts at `start`)
    start: tuple[float, float] = (0.26, 0.028)  # fingertips' x, z at a trial's start (world frame, m)
    aperture: float = 0.04  # gripper opening at a trial's start, m
    masses: list[float] = field(default_factory=list)  # kg, trial k: masses[k % len] (scenario content: declare it)
    stops: list[int] = field(default_factory=list)  # ticks from a trial's start to its stop, cycled (declare it)
    stop_duration: int = 300  # ticks the stop stimulus stays shown
    tail: int = 600  # ticks from the stop's showing to the next trial's start
    first: int = 0  # tick the first trial starts

    def check(self) -> None:
        """Reject schedules that would not run, naming the field."""
        if len(self.start) != 2 or not all(math.isfinite(v) for v in self.start):
            raise ValueError(f"start: expected 2 finite numbers (x, z in m), got {self.start!r}")
        if not (math.isfinite(self.aperture) and self.aperture >= 0.0):
            raise ValueError(f"aperture: expected a number >= 0 (m), got {self.aperture!r}")
        if (self.enabled and not self.masses) or not all(math.isfinite(m) and m > 0.0 for m in self.masses):
            raise ValueError(f"masses: expected a non-empty list of numbers > 0 (kg), got {self.masses!r}")
        if (self.enabled and not self.stops) or not all(_is_int(t) and t >= 0 for t in self.stops):
            raise ValueError(f"stops: expected a non-empty list of integers >= 0 (ticks), got {self.stops!r}")
        if not (_is_int(self.stop_duration) and self.stop_duration >= 1):
            raise ValueError(f"stop_duration: expected an integer >= 1 (ticks), got {self.stop_duration!r}")
        if not (_is_int(self.tail) and self.tail >= self.stop_duration):
            raise ValueError(
                f"tail: expected an integer >= stop_duration ({self.stop_duration}): the stop ends within "
                f"its trial, got {self.tail!r}"
            )
        if not (_is_int(self.first) and self.first >= 0):
            raise ValueError(f"first: expected an integer >= 0 (tick), got {self.first!r}")

    def mass(self, k: int) -> float:
        """The object's mass in trial ``k``, kg."""
        return self.masses[k % len(self.masses)]

    def stop_after(self, k: int) -> int:
        """Ticks from trial ``k``'s start to its stop."""
        return self.stops[k % len(self.stops)]

    def trial_start(self, k: int) -> int:
        """T_k, the tick trial ``k`` starts (for schedules and analyses; the protocol counts on)."""
        return self.first + sum(self.stop_after(i) + self.tail for i in range(k))


#: Where a declared box may stand in push.xml's arena: inside the walls (inner faces at +-0.6 m, a box's
#: half-side 0.04 m), apart from each other (centres 0.12 m apart: they never start touching) and clear
#: of the robot's start (-0.45, 0), by its radius, a box's half-diagonal and 1 cm.
ARENA_HALF = 0.56  # 0.6 - 0.04
BOX_SPACING = 0.12
ROBOT_START = (-0.45, 0.0)
ROBOT_CLEARANCE = 0.045 + 0.0566 + 0.01


def _check_boxes(boxes: object) -> None:
    """A layout of boxes that fits the arena, naming the box that does not."""
    if not isinstance(boxes, list) or not boxes:
        raise ValueError(f"boxes: expected a list of [x, y] centres (m), got {boxes!r}")
    for k, box in enumerate(boxes):
        if not (isinstance(box, list) and len(box) == 2 and all(isinstance(v, int | float) and math.isfinite(v)
                                                                for v in box)):
            raise ValueError(f"boxes[{k}]: expected [x, y] (m), got {box!r}")
        if max(abs(box[0]), abs(box[1])) > ARENA_HALF:
            raise ValueError(f"boxes[{k}]: {box} is not inside the arena (|x|, |y| <= {ARENA_HALF} m)")
        if math.dist(box, ROBOT_START) < ROBOT_CLEARANCE:
            raise ValueError(f"boxes[{k}]: {box} is on the robot's start {list(ROBOT_START)}")
        for j in range(k):
            if math.dist(box, boxes[j]) < BOX_SPACING:
                raise ValueError(f"boxes[{k}]: {box} is within {BOX_SPACING} m of boxes[{j}] {boxes[j]}")


def _is_int(value: object) -> bool:
    """An integer that is not a bool (a declaration's true is no tick count)."""
    return isinstance(value, int) and not isinstance(value, bool)


class LiftProtocol:
    """Where the lift trials stand: told every simulated tick, in order, by ``begin``.

    Before ``first`` no trial has started (``index`` -1).
    """

    def __init__(self, lift: LiftTrials) -> None:
        self.lift = lift
        self.index = -1  # the current trial, -1 before the first
        self.start = -1  # T_index
        self.next_start = lift.first if lift.enabled else -1  # T_{index+1}
        self.stop = -1  # the tick the current trial's stop is shown

    def begin(self, tick: int) -> bool:
        """Called at the start of every simulated tick; True when a trial starts at ``tick``.

        Then the caller resets the arm and the object and sets ``mass``.
        """
        if tick != self.next_start:
            return False
        self.index += 1
        self.start = tick
        self.stop = tick + self.lift.stop_after(self.index)
        self.next_start = self.stop + self.lift.tail
        return True

    @property
    def mass(self) -> float:
        """The current trial's object mass, kg."""
        return self.lift.mass(max(self.index, 0))

    def stop_shown(self, tick: int) -> bool:
        """True while the current trial's stop stimulus is shown."""
        return self.index >= 0 and self.stop <= tick < self.stop + self.lift.stop_duration

    def feedback_on(self, tick: int) -> bool:
        """True from the stop's showing until the trial ends: the frames carry the true hand position."""
        return self.index >= 0 and self.stop <= tick < self.next_start


@dataclass(frozen=True)
class PushTrials:
    """Chapter 6's box-pushing trials: ``steps`` agent steps of ``step_ticks`` ticks each.

    Trial k starts at tick k x steps x step_ticks (the chapter: 10 trials of 500 steps of 50
    time units): the robot and the three boxes are put back at their initial configuration,
    at rest, the wheels' targets at 0; the agent's commands of that tick then apply. What the
    agent has learnt is its own to keep. Trial 0 is the run's start (the world starts there).
    """

    enabled: bool = False  # true: the experimenter restarts the push world every steps x step_ticks ticks
    steps: int = 500  # agent steps per trial
    step_ticks: int = 50  # ticks per agent step
    boxes: list[list[float]] | None = None  # the arena's boxes, centres [x, y] (m); none: the world file's three

    def check(self) -> None:
        """Reject schedules that would not run, naming the field."""
        if not isinstance(self.enabled, bool):
            raise ValueError(f"enabled: expected true or false, got {self.enabled!r}")
        for name in ("steps", "step_ticks"):
            value = getattr(self, name)
            if not (_is_int(value) and value >= 1):
                raise ValueError(f"{name}: expected an integer >= 1, got {value!r}")
        if self.boxes is not None:
            _check_boxes(self.boxes)

    @property
    def ticks(self) -> int:
        """Ticks per trial."""
        return self.steps * self.step_ticks

    def trial_at(self, tick: int) -> int:
        """The trial tick ``tick`` belongs to (0 when not enabled: one long trial)."""
        return tick // self.ticks if self.enabled else 0

    def starts_at(self, tick: int) -> bool:
        """True when a new trial (not the first) starts at ``tick``: the world is put back."""
        return self.enabled and tick > 0 and tick % self.ticks == 0


#: Where the red target is, trial by trial: alternating ur, dl, ur, ...; always one place; or drawn.
SIDES: tuple[str, ...] = ("alternate", "ur", "dl", "random")
#: The phases of a priming trial, and "tail" between trials (and before the first), "done" after the last.
PHASES: tuple[str, ...] = ("fixation", "prime", "blank", "mask", "tail", "done")


@dataclass(frozen=True)
class PrimingTrials:
    """Chapter 7's finger-pointing trials (Schmidt 2002): fixation, primes, blank, masks.

    Trial k starts at T_k (T_0 = ``first``): the finger is put back at the fixation at rest,
    its forces 0 (the agent's commands of that tick then apply). The fixation point is shown
    throughout; the primes (a red and a green disk, the red at the prime's place) from
    T_k + ``fixation`` for ``prime`` ticks; then ``blank`` ticks of nothing else; the masks (a
    red and a green ring, the red at the target) from M = T_k + fixation + prime + blank until
    the finger, having come within ``arrival`` of the target (its arrival, checked after every
    physics step), rests on it at the end of its arrival period, or until M + ``timeout``.
    Consistent: the red prime is at the target; inconsistent: at the other place. The trial
    ends there; ``tail`` ticks later (T_{k+1}) the next one starts. After the
    last trial's tail the screen shows only the fixation, and nothing more happens.
    """

    enabled: bool = False  # true: the experimenter runs priming trials (robot "finger")
    trials: int = 1  # how many trials in this run
    blank: int = 0  # ticks between the primes' offset and the masks' onset (the chapter: 0-50 in steps of 10)
    consistent: bool = True  # true: the red prime at the target (the red mask's place); false: at the other place
    fixation: int = 200  # ticks a trial starts with, only the fixation point shown
    prime: int = 10  # ticks the primes are shown (the chapter: 10 ms)
    timeout: int = 1500  # ticks from the masks' onset after which a trial ends even without arrival
    tail: int = 200  # ticks from a trial's end to the next one's start, only the fixation shown
    arrival: float = 0.010  # m: the finger has arrived when its distance to the target is at most this (10 mm)
    first: int = 0  # tick the first trial starts
    side: str = "alternate"  # the target's place: "alternate" (ur, dl, ur, ...), "ur", "dl" or "random" (seeded)

    def check(self) -> None:
        """Reject schedules that would not run, naming the field."""
        for name in ("enabled", "consistent"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}: expected true or false, got {getattr(self, name)!r}")
        for name, least in (("trials", 1), ("blank", 0), ("fixation", 0), ("prime", 1), ("timeout", 1),
                            ("tail", 1), ("first", 0)):  # fmt: skip
            value = getattr(self, name)
            if not (_is_int(value) and value >= least):
                raise ValueError(f"{name}: expected an integer >= {least}, got {value!r}")
        if not (isinstance(self.arrival, int | float) and math.isfinite(self.arrival) and self.arrival > 0.0):
            raise ValueError(f"arrival: expected a number > 0 (m), got {self.arrival!r}")
        if self.side not in SIDES:
            raise ValueError(f"side: expected one of {', '.join(SIDES)}, got {self.side!r}")

    def targets(self, rng: np.random.Generator) -> list[str]:
        """The target's place in each trial ("ur" or "dl"); "random" draws them all from ``rng``, once."""
        if self.side == "random":
            return ["ur" if bit else "dl" for bit in rng.integers(0, 2, size=self.trials).tolist()]
        if self.side == "alternate":
            return ["ur" if k % 2 == 0 else "dl" for k in range(self.trials)]
        return [self.side] * self.trials


def _opposite(place: str) -> str:
    """The place across the fixation from ``place``."""
    return "dl" if place == "ur" else "ur"


class PrimingProtocol:
    """Where the priming trials stand: told every simulated tick, in order, by ``begin``, and ``arrive``.

    ``begin(tick)`` before the tick's commands (a trial may start, a mask time out);
    ``awaits_arrival(tick)``, ``arrive(tick)`` and ``rest(tick)`` after its physics step (the masks
    are shown and the finger came within the arrival radius; then it rests on the target, and the
    trial ends at that tick). Before ``first`` no trial
    has started (``index`` -1, phase "tail", no target).
    """

    def __init__(self, priming: PrimingTrials, rng: np.random.Generator) -> None:
        """The schedule of ``priming``; with side "random" the targets are drawn from ``rng`` here, once."""
        self.priming = priming
        self._targets = priming.targets(rng) if priming.enabled else []
        self.index = -1  # the current trial, -1 before the first
        self.start = -1  # T_index
        self.prime_onset = -1
        self.mask_onset = -1
        self.arrived = -1  # the tick the finger arrived in the current trial, -1 if it has not
        self.ended = -1  # the tick the current trial ended, -1 while it runs
        self.next_start = priming.first if priming.enabled else -1  # T_{index+1}
        self.target: str | None = None  # the red mask's place in the current trial
        self.prime_place: str | None = None  # the red prime's place in the current trial

    def begin(self, tick: int) -> bool:
        """Called at the start of every simulated tick; True when a trial starts at ``tick``.

        Then the caller puts the finger back at the fixation at rest, its forces 0. A mask
        shown for ``timeout`` ticks ends its trial at this tick.
        """
        p = self.priming
        if self.index >= 0 and self.ended < 0 and tick >= self.mask_onset + p.timeout:
            self._end(tick)
        if tick != self.next_start or self.index + 1 >= p.trials:
            return False
        self.index += 1
        self.start = tick
        self.prime_onset = tick + p.fixation
        self.mask_onset = self.prime_onset + p.prime + p.blank
        self.arrived = self.ended = self.next_start = -1
        self.target = self._targets[self.index]
        self.prime_place = self.target if p.consistent else _opposite(self.target)
        return True

    def awaits_arrival(self, tick: int) -> bool:
        """True while the masks are shown at ``tick``: the finger's arrival, then its rest, is awaited."""
        return self.index >= 0 and self.ended < 0 and tick >= self.mask_onset

    def arrive(self, tick: int) -> None:
        """The finger is within ``arrival`` of the target after ``tick``'s physics step (the running time's end)."""
        self.arrived = tick

    def rest(self, tick: int) -> None:
        """After its arrival period the finger rests on the target after ``tick``'s physics step: the trial ends."""
        self._end(tick)

    def _end(self, tick: int) -> None:
        self.ended = tick
        self.next_start = tick + self.priming.tail

    def phase(self, tick: int) -> str:
        """The phase at ``tick`` (one of ``PHASES``), after the tick's physics step."""
        if self.index < 0:
            return "tail"
        if tick < self.prime_onset:
            return "fixation"
        if tick < self.prime_onset + self.priming.prime:
            return "prime"
        if tick < self.mask_onset:
            return "blank"
        if self.ended < 0 or tick < self.ended:
            return "mask"
        if tick < self.next_start or self.index + 1 < self.priming.trials:
            return "tail"
        return "done"

    def shown(self, tick: int) -> list[str]:
        """What the screen shows at ``tick``: the fixation point, and the primes or the masks in their phases."""
        phase = self.phase(tick)
        if phase == "prime" and self.prime_place is not None:
            return ["fixation", f"red_disk_{self.prime_place}", f"green_disk_{_opposite(self.prime_place)}"]
        if phase == "mask" and self.target is not None:
            return ["fixation", f"red_ring_{self.target}", f"green_ring_{_opposite(self.target)}"]
        return ["fixation"]

    def truth(self, tick: int) -> dict[str, Any]:
        """The trial's part of the ground truth at ``tick``."""
        return {
            "trial": self.index,
            "phase": self.phase(tick),
            "blank": self.priming.blank,
            "consistent": self.priming.consistent,
            "target": self.target,
            "prime_place": self.prime_place,
            "trial_start": self.start,
            "prime_onset": self.prime_onset,
            "mask_onset": self.mask_onset,
            "arrived": self.arrived,
            "ended": self.ended,
        }
