"""The arm's moves in the vertical plane, as chapter 4 defines them (Eq. 1-9).

Angles a1, a2, a3 are joint1-3; the hand stays vertical, a1 + a2 + a3 = pi (Eq. 1).
Distance (Eq. 2) and Height (Eq. 6) are the horizontal and vertical distances from
joint1 to joint3. Up-down moves keep Distance (Eq. 3), back-forth moves keep Height
(Eq. 7), each by a step of a3 (Eq. 4, 5); "forward and slightly down" scales Height
by A (Eq. 8, 9); homing moves a1 and a2 by bounded steps and lets a3 follow Eq. 1.

Height is signed (z of joint3 minus z of joint1), so Height' = A x Height with A < 1 takes
joint3, and the vertical hand with it, down only where joint3 is above joint1; the world's
arm has its joint1 below joint3 wherever the hand works (sim/worlds/arm.xml), as "forward
and slightly downward to skim the surface" (line 916) needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

STEP = 0.04  # rad, Eq. 4-5: "so that the movement velocity is moderate"
A_FORWARD_DOWN = 0.95  # Eq. 8


@dataclass(frozen=True)
class Arm:
    """The two lengths the moves depend on (arm1L, arm2L of Eq. 2-9), in metres."""

    arm1: float
    arm2: float

    def distance(self, a1: float, a3: float) -> float:
        """Eq. 2: horizontal distance joint1 -> joint3."""
        return self.arm1 * math.sin(a1) + self.arm2 * math.sin(a3)

    def height(self, a1: float, a3: float) -> float:
        """Eq. 6: vertical distance joint1 -> joint3."""
        return self.arm1 * math.cos(a1) - self.arm2 * math.cos(a3)


Pose = tuple[float, float, float]


def vertical(a1: float, a3: float) -> Pose:
    """The pose with a2 from Eq. 1, so the hand points straight down."""
    return (a1, math.pi - a1 - a3, a3)


def _closest(candidates: list[float], near: float) -> float | None:
    valid = [c for c in candidates if not math.isnan(c)]
    return min(valid, key=lambda c: abs(c - near)) if valid else None


def _solve_sin(arm: Arm, target: float, a1: float) -> float | None:
    """a1' with arm1 * sin(a1') = target, nearest the current a1 (None if unreachable)."""
    s = target / arm.arm1
    if abs(s) > 1:
        return None
    base = math.asin(s)
    return _closest([base, math.pi - base], a1)


def _solve_cos(arm: Arm, target: float, a1: float) -> float | None:
    """a1' with arm1 * cos(a1') = target, nearest the current a1 (None if unreachable)."""
    c = target / arm.arm1
    if abs(c) > 1:
        return None
    base = math.acos(c)
    return _closest([base, -base], a1)


def up_down(arm: Arm, pose: Pose, da3: float) -> Pose | None:
    """Lift (da3 > 0, Eq. 4) or descend (da3 < 0, Eq. 5) keeping Distance (Eq. 3)."""
    a1, _, a3 = pose
    a3n = a3 + da3
    a1n = _solve_sin(arm, arm.distance(a1, a3) - arm.arm2 * math.sin(a3n), a1)
    return None if a1n is None else vertical(a1n, a3n)


def back_forth(arm: Arm, pose: Pose, da3: float, scale: float = 1.0) -> Pose | None:
    """Extend or back keeping Height (Eq. 7); with scale = A, forward and slightly down (Eq. 9)."""
    a1, _, a3 = pose
    a3n = a3 + da3
    a1n = _solve_cos(arm, scale * arm.height(a1, a3) + arm.arm2 * math.cos(a3n), a1)
    return None if a1n is None else vertical(a1n, a3n)


def toward(pose: Pose, home: Pose, step: float = STEP) -> Pose:
    """One homing step: a1 and a2 move at most `step` toward home, a3 follows Eq. 1."""
    a1 = pose[0] + max(-step, min(step, home[0] - pose[0]))
    a2 = pose[1] + max(-step, min(step, home[1] - pose[1]))
    return (a1, a2, math.pi - a1 - a2)


MOVES = ("lift", "descend", "extend", "back", "forward_down", "home", "stay")


def move(arm: Arm, pose: Pose, name: str, home: Pose, step: float = STEP) -> Pose:
    """The pose after one named move; an unreachable move leaves the pose as it is."""
    if name == "lift":
        result = up_down(arm, pose, +step)
    elif name == "descend":
        result = up_down(arm, pose, -step)
    elif name == "extend":
        result = back_forth(arm, pose, +step)
    elif name == "back":
        result = back_forth(arm, pose, -step)
    elif name == "forward_down":
        result = back_forth(arm, pose, +step, A_FORWARD_DOWN)
    elif name == "home":
        result = toward(pose, home, step)
    elif name == "stay":
        result = pose
    else:
        raise KeyError(f"unknown move {name!r}; known: {', '.join(MOVES)}")
    return pose if result is None else result
