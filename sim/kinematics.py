"""Reference kinematics of the hand-down arm (dissertation Eq. 1-7).

World-side ground truth for tests and scripted experiments.  The agent's SMS
does its own kinematics from the geometry the world publishes; it must not
import this module.  All functions take an ``ArmGeometry`` read from the
model, so they follow the MJCF.
"""

from __future__ import annotations

import math

from sim.world import ArmGeometry

Angles = tuple[float, float, float]


def distance_height(geom: ArmGeometry, a1: float, a3: float) -> tuple[float, float]:
    """Eq. 2 and Eq. 6: horizontal and vertical offset of joint3 from joint1."""
    distance = geom.arm1L * math.sin(a1) + geom.arm2L * math.sin(a3)
    height = geom.arm1L * math.cos(a1) - geom.arm2L * math.cos(a3)
    return distance, height


def tip_position(geom: ArmGeometry, a1: float, a3: float) -> tuple[float, float]:
    """World (x, z) of the fingertips when Eq. 1 holds (hand pointing down)."""
    distance, height = distance_height(geom, a1, a3)
    return geom.joint1_pos[0] + distance, geom.joint1_pos[2] + height - geom.hand_length


def ik_hand_down(geom: ArmGeometry, tip_x: float, tip_z: float) -> Angles:
    """Joint angles putting the fingertips at (tip_x, tip_z), hand down (Eq. 1).

    Elbow-forward solution (joint2 > 0), the configuration of Fig. 9.
    """
    d = tip_x - geom.joint1_pos[0]
    h = tip_z + geom.hand_length - geom.joint1_pos[2]
    l1, l2 = geom.arm1L, geom.arm2L
    c = (d * d + h * h - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 <= c <= 1.0:
        raise ValueError(f"tip ({tip_x}, {tip_z}) out of reach")
    a2 = math.acos(c)
    a1 = math.atan2(d, h) - math.atan2(l2 * math.sin(a2), l1 + l2 * math.cos(a2))
    return a1, a2, math.pi - a1 - a2


def step_keep_distance(geom: ArmGeometry, q: Angles, d3: float) -> Angles:
    """Lift (d3 > 0, Eq. 4) or descend (d3 < 0, Eq. 5) keeping Distance (Eq. 3)."""
    distance, _ = distance_height(geom, q[0], q[2])
    a3 = q[2] + d3
    s = math.asin((distance - geom.arm2L * math.sin(a3)) / geom.arm1L)
    a1 = _closest((s, math.pi - s), q[0])
    return a1, math.pi - a1 - a3, a3


def step_keep_height(geom: ArmGeometry, q: Angles, d3: float, ratio: float = 1.0) -> Angles:
    """Extend/back keeping Height (Eq. 7), or scaling it by ``ratio`` (Eq. 8-9).

    With ``ratio`` = A = 0.95 and d3 = +0.04 this is "forward and slightly down": joint3 (and
    the fingertips) drop by (1 - A) x Height, which is down because joint1 is lower than joint3.
    """
    _, height = distance_height(geom, q[0], q[2])
    a3 = q[2] + d3
    c = math.acos((ratio * height + geom.arm2L * math.cos(a3)) / geom.arm1L)
    a1 = _closest((c, -c), q[0])
    return a1, math.pi - a1 - a3, a3


def _closest(candidates: tuple[float, float], ref: float) -> float:
    """The branch of an inverse trig solution nearest the current angle."""
    return min(candidates, key=lambda a: abs(a - ref))
