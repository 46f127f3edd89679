"""The experimenter: stimuli it presents to the agent on a declared schedule.

Kept apart from the world and the robot (dm_control's task/arena split): the world
knows physics, the experimenter knows when a stimulus such as "stop" is shown. A
stimulus appears in the sensor frames whose tick falls in [start, start + duration).
"""

from __future__ import annotations

from dataclasses import dataclass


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
