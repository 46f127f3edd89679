"""Acceptance: a controller moving in 0.04 rad steps of joint3 grips and lifts the box.

The script talks to ``SimCore`` only through motor messages and sensor
frames, as the agent will: one command message per 10 ms sensor frame,
targets computed from Eq. 1-7 (extend keeping Height, descend and lift
keeping Distance), no feedback beyond the frame clock.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import pytest

from sim.core import HomePose, SimCore, SimParams
from sim.kinematics import Angles, ik_hand_down, step_keep_distance, step_keep_height, tip_position

STEP = 0.04  # rad of joint3 per command (Eq. 4, 5)
OBJECT_X = 0.26


@dataclass
class Msg:
    """Stand-in for a bus message: only ``.body`` is used by the core."""

    body: dict[str, Any]


def command(q: Angles | None = None, aperture: float | None = None) -> Msg:
    """One motor message with joint targets and/or a gripper target."""
    cmds: list[dict[str, Any]] = []
    if q is not None:
        cmds += [{"motor": f"joint{i + 1}", "value": float(v)} for i, v in enumerate(q)]
    if aperture is not None:
        cmds.append({"motor": "gripper", "value": aperture})
    return Msg({"commands": cmds})


def grip_script(core: SimCore) -> Iterator[Msg | None]:
    """Yield one message (or None) per sensor frame: open, extend, descend, close, lift."""
    g = core.world.geometry
    home = core.params.home
    q: Angles = (home.joint1, home.joint2, home.joint3)
    yield command(aperture=g.max_aperture)
    for _ in range(5):
        yield None
    # extend over the object keeping Height (Eq. 7 with Eq. 4)
    while tip_position(g, *step_keep_height(g, q, STEP)[::2])[0] <= OBJECT_X:
        q = step_keep_height(g, q, STEP)
        yield command(q)
    q = ik_hand_down(g, OBJECT_X, tip_position(g, q[0], q[2])[1])  # final centring
    yield command(q)
    # descend around the object keeping Distance (Eq. 3 with Eq. 5)
    while tip_position(g, *step_keep_distance(g, q, -STEP)[::2])[1] >= 0.008:
        q = step_keep_distance(g, q, -STEP)
        yield command(q)
    for _ in range(5):
        yield None
    yield command(aperture=0.0)
    for _ in range(15):
        yield None
    # lift keeping Distance (Eq. 3 with Eq. 4)
    while tip_position(g, q[0], q[2])[1] < 0.09:
        q = step_keep_distance(g, q, STEP)
        yield command(q)
    for _ in range(20):
        yield None


def run_script(core: SimCore) -> list[dict[str, Any]]:
    """Drive ``core`` tick by tick; return the truth bodies of every frame (with its tick)."""
    truths: list[dict[str, Any]] = []
    pending: list[Msg] = []
    script = grip_script(core)
    tick = 0
    while True:
        out = core.step(tick, {"motor": pending})
        pending = []
        if "truth" in out:
            truths.append({"tick": tick, **out["truth"][0]})
            try:
                msg = next(script)
            except StopIteration:
                return truths
            if msg is not None:
                pending = [msg]
        tick += 1


def test_scripted_grip_lifts_object() -> None:
    core = SimCore(SimParams(), seed=1)
    truths = run_script(core)
    start, end = truths[0], truths[-1]
    apertures = [t["aperture"] for t in truths]
    assert max(apertures) > 0.065  # opened to the maximum
    rise = end["object_rise"]
    hand_rise = end["hand"][2] - min(t["hand"][2] for t in truths)
    assert rise > 0.03
    assert end["object_held"] and end["object_lifted"]
    assert abs(rise - hand_rise) < 0.01  # rose with the hand, no slipping out
    assert abs(end["object"][0] - start["object"][0]) < 0.01
    assert 0.02 < end["aperture"] < 0.026  # squeezing the 0.025 m box
    assert end["tick"] < 2000  # the whole grip within 2 s of simulated time


# ----------------------------------------------------------------------------- forward and slightly down
A = 0.95  # Eq. 8: Height' = A x Height


def settle(core: SimCore, tick: int, q: Angles | None, ticks: int = 60) -> tuple[int, tuple[float, float]]:
    """Send joint targets `q` (if any) at `tick`, run `ticks` physics steps; the tips' world (x, z) then."""
    truth: dict[str, Any] = {}
    for t in range(tick, tick + ticks):
        out = core.step(t, {"motor": [command(q)] if q is not None and t == tick else []})
        truth = out["truth"][0] if "truth" in out else truth
    (lx, _, lz), (rx, _, rz) = truth["tips"]
    return tick + ticks, ((lx + rx) / 2, (lz + rz) / 2)


def test_forward_and_slightly_down_lowers_the_tips_near_the_floor() -> None:
    """Eq. 9 steps (line 857) move the fingertips forward and down in the world, near the floor too.

    "going forward and slightly downward to skim the surface" (line 916): measured in the physics
    (nothing to grip in the world), each step settled before the next, from tips 5-30 mm up.
    """
    g = SimCore(SimParams()).world.geometry
    for x, z in ((0.19, 0.005), (0.22, 0.01), (0.25, 0.02), (0.21, 0.03)):
        a1, a2, a3 = ik_hand_down(g, x, z)
        core = SimCore(SimParams(world="grip_none.xml", home=HomePose(joint1=a1, joint2=a2, joint3=a3)))
        q: Angles = (a1, a2, a3)
        tick, before = settle(core, 0, None)
        for _ in range(3):
            height = g.arm1L * math.cos(q[0]) - g.arm2L * math.cos(q[2])  # Eq. 6
            assert height > 0  # joint3 above joint1: scaling Height by A lowers the hand
            q = step_keep_height(g, q, STEP, A)
            tick, after = settle(core, tick, q)
            assert after[0] > before[0] + 0.003, (x, z)  # forward
            assert after[1] < before[1] - 0.0005, (x, z)  # and down
            assert after[1] - before[1] == pytest.approx((A - 1) * height, abs=1e-3)  # by (1 - A) x Height
            before = after
