"""Declared sensor imperfections: Gaussian noise and delay per sensor group.

The physics (``sim.world``) produces exact readings; what the agent gets is
decided here from a declaration, so experiments change noise or latency by
changing a spec, never the stepping code.  Noise comes from a seeded numpy
Generator (deterministic runs); delay replays readings from ``delay_ticks``
physics steps earlier out of a ring buffer.  Chapter 5 of the dissertation
uses joint angles sampled from N(actual, 0.1 degree): ``CHAPTER5_JOINT_NOISE``.
"""

from __future__ import annotations

import copy
import math
from collections import deque
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

#: Sensor groups, the top-level keys of ``GripWorld.sensors()``.
GROUPS: tuple[str, ...] = ("joints", "aperture", "wrist_force", "touch", "beam", "ir", "vision")
#: The wheeled robot's groups, the top-level keys of ``PushWorld.sensors()`` (chapter 6).
PUSH_GROUPS: tuple[str, ...] = ("distance", "bump")
#: The finger world's groups, the top-level keys of ``FingerWorld.sensors()`` (chapter 7); its
#: places are exact constants ``SimCore`` adds to the frame, outside the pipeline.
FINGER_GROUPS: tuple[str, ...] = ("finger", "display")
#: Every group a world may report.
ALL_GROUPS: tuple[str, ...] = GROUPS + PUSH_GROUPS + FINGER_GROUPS
#: Groups whose readings cannot be negative (noise is clipped at 0).
NON_NEGATIVE: frozenset[str] = frozenset({"aperture", "touch", "beam", "ir", "vision", "distance"})
#: Groups where -1 means "nothing in range" and is passed through untouched.
RANGE_GROUPS: frozenset[str] = frozenset({"beam", "ir", "distance"})
#: Switches (0 or 1): they may be delayed but not made noisy.
SWITCHES: frozenset[str] = frozenset({"bump", "display"})


@dataclass(frozen=True)
class SensorSpec:
    """Imperfection of one sensor group.

    ``noise_std`` is the standard deviation of additive Gaussian noise in the
    group's unit (rad, m, N); ``delay_ticks`` how many physics steps old the
    reported reading is.
    """

    noise_std: float = 0.0  # standard deviation of additive Gaussian noise, in the group's unit
    delay_ticks: int = 0  # how many physics steps old the reading is

    def check(self) -> None:
        """Reject specs that would silently do something else."""
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0.0):
            raise ValueError(f"noise_std: expected a finite number >= 0, got {self.noise_std!r}")
        if int(self.delay_ticks) != self.delay_ticks or self.delay_ticks < 0:
            raise ValueError(f"delay_ticks: expected an integer >= 0, got {self.delay_ticks!r}")


#: Joint angles as in chapter 5: N(actual, 0.1 degree).
CHAPTER5_JOINT_NOISE = SensorSpec(noise_std=math.radians(0.1))


@dataclass(frozen=True)
class SensorSuite:
    """One ``SensorSpec`` per group; the default is exact and immediate."""

    joints: SensorSpec = SensorSpec()  # joint angles, rad
    aperture: SensorSpec = SensorSpec()  # gripper aperture, m
    wrist_force: SensorSpec = SensorSpec()  # wrist force, N
    touch: SensorSpec = SensorSpec()  # fingertip touch, N
    beam: SensorSpec = SensorSpec()  # beam across the gripper, m
    ir: SensorSpec = SensorSpec()  # IR beams ahead, m
    vision: SensorSpec = SensorSpec()  # object size and distance, m
    distance: SensorSpec = SensorSpec()  # the wheeled robot's distance sensors, m
    bump: SensorSpec = SensorSpec()  # the wheeled robot's bump sensor (0/1): delay only
    finger: SensorSpec = SensorSpec()  # the finger's position on the screen (chapter 7), m
    display: SensorSpec = SensorSpec()  # what the screen shows (chapter 7), switches 0/1: delay only

    def spec(self, group: str) -> SensorSpec:
        """The spec of ``group`` (KeyError for an unknown group)."""
        if group not in ALL_GROUPS:
            raise KeyError(f"unknown sensor group {group!r}; known: {list(ALL_GROUPS)}")
        return getattr(self, group)

    def check(self) -> None:
        """Check every group's spec, naming the group."""
        for group in ALL_GROUPS:
            try:
                self.spec(group).check()
                if group in SWITCHES and self.spec(group).noise_std != 0.0:
                    raise ValueError(f"noise_std: expected 0 for a switch (0 or 1), got {self.spec(group).noise_std!r}")
            except ValueError as exc:
                raise ValueError(f"{group}.{exc}") from None

    def max_delay(self, groups: tuple[str, ...] | None = None) -> int:
        """Largest delay of any group (of ``groups``, default all): how much history must be kept."""
        names = groups if groups is not None else tuple(f.name for f in fields(self))
        return max(self.spec(g).delay_ticks for g in names)


def _copy(value: Any) -> Any:
    """A copy of a JSON-like reading (dicts and lists of numbers, strings, booleans).

    What ``copy.deepcopy`` gives for such values, without its memo and dispatch;
    anything else falls back to deepcopy.
    """
    kind = type(value)
    if kind is float or kind is int or kind is str or kind is bool or value is None:
        return value
    if kind is dict:
        return {k: _copy(v) for k, v in value.items()}
    if kind is list:
        return [_copy(v) for v in value]
    return copy.deepcopy(value)


class SensorPipeline:
    """Turns exact per-tick readings into what the agent senses.

    Call ``observe`` with the exact reading after every physics step (only
    needed while some group is delayed, see ``needs_every_tick``) and
    ``emit`` when a sensor frame is due.
    """

    def __init__(self, suite: SensorSuite, rng: np.random.Generator, groups: tuple[str, ...] = GROUPS) -> None:
        """Keep one ring buffer of ``delay_ticks + 1`` readings per group of the world's ``groups``."""
        suite.check()
        self.suite = suite
        self._rng = rng
        self._buffers = {g: deque(maxlen=suite.spec(g).delay_ticks + 1) for g in groups}
        # The suite is frozen: what it asks for is fixed from here on.
        self._needs_every_tick = suite.max_delay(groups) > 0
        self._noise = tuple((g, self._buffers[g], suite.spec(g).noise_std) for g in groups)
        self._first = groups[0]

    @property
    def needs_every_tick(self) -> bool:
        """True when delays require a reading from every physics step."""
        return self._needs_every_tick

    def observe(self, reading: dict[str, Any]) -> None:
        """Record the exact reading of the tick just simulated.

        The pipeline keeps the reading's values (``emit`` hands out copies):
        pass a fresh reading, as ``GripWorld.sensors()`` builds one per call,
        and do not change it afterwards.
        """
        for g, buffer, _ in self._noise:
            buffer.append(reading[g])

    def emit(self) -> dict[str, Any]:
        """The delayed, noisy frame for the most recently observed tick.

        With fewer ticks observed than a delay, the oldest reading stands in
        (the sensor reports its first value until its latency has elapsed).
        The frame shares nothing mutable with the buffers: exact groups are
        copied, noisy ones are built anew by adding the noise.
        """
        if not self._buffers[self._first]:
            raise RuntimeError("emit() before any observe()")
        frame: dict[str, Any] = {}
        for g, buffer, std in self._noise:
            value = buffer[0]
            frame[g] = _copy(value) if std == 0.0 else self._noisy(g, value, std)
        return frame

    def _noisy(self, group: str, value: Any, std: float) -> Any:
        """Add N(0, std) to every number in ``value`` (dicts and lists recurse)."""
        if std == 0.0:
            return value
        if isinstance(value, dict):
            return {k: self._noisy(group, v, std) for k, v in value.items()}
        if isinstance(value, list):
            return [self._noisy(group, v, std) for v in value]
        if isinstance(value, str | bool):
            return value
        if group in RANGE_GROUPS and value < 0.0:
            return value
        noisy = float(value) + float(self._rng.normal(0.0, std))
        return max(noisy, 0.0) if group in NON_NEGATIVE else noisy
