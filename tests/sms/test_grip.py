"""Closed loop: the SMS's grip plan in the MuJoCo worlds of chapter 4 (Fig. 12-15).

Each run steps sim.core.SimCore, sensory memory's core and the SMS together in one process
(tests/sms/loop.py), with the delays of the lockstep mind; a run stops once the plan's check
points have found the final situation (or at its tick limit).
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from services.runtime.schemas import registry
from tests.cores.harness import schema_errors
from tests.sms.loop import GRIP, Trace, run
from tests.support.declared import declared

WIDTH = 0.025
CONTEXT = {**GRIP, "bindings": {"object": "object", "size": "small", "width": WIDTH}}


def done(trace: Trace) -> bool:
    return "final" in trace.found()


def grip_run(world: str = "default", ticks: int = 3000, **kw) -> Trace:
    kw.setdefault("sms", declared("sms"))
    return run(world, ticks=ticks, until=done, **kw)


@pytest.fixture(scope="module")
def worlds() -> dict[str, Trace]:
    return {w: grip_run(w) for w in ("default", "pedestal", "barrier", "small", "wide")} | {
        "none": grip_run("none", ticks=4000)
    }


def first(trace: Trace, module: str) -> int:
    ticks = trace.line_ticks("arm", module)
    assert ticks, f"{module} never moved the arm; modules: {sorted({s.get('arm') for s in trace.lines})}"
    return ticks[0]


def tip_z_at(trace: Trace, tick: int) -> float:
    return min(t["tips"][0][2] for t in trace.truths if abs(t["tick"] - tick) <= 10)


def lifted_and_home(trace: Trace) -> None:
    end = trace.truths[-1]
    assert end["object_lifted"] and end["object_held"], trace.found()
    assert end["object_rise"] > 0.03
    assert trace.found() == ["initial", "holding", "final"]
    assert math.dist(end["hand"], trace.truths[0]["hand"]) < 0.005  # back home, holding it


def test_default_world_descends_bounces_skims_finds_grabs_and_hoists_home(worlds):
    t = worlds["default"]
    lifted_and_home(t)
    # Fig. 12: descend from home, bounce on the floor, skim forward and slightly down, extend onto the
    # object when the IR beams find it, stop and grab when the beam breaks, hoist, home
    order = [first(t, m) for m in ("descend", "bounce", "surface", "diagonal", "extend", "stop", "hoist", "home")]
    assert order == sorted(order)
    assert tip_z_at(t, first(t, "bounce")) < 0.005  # it bounced on the floor
    assert first(t, "stop") == t.line_ticks("hand", "grab")[0]  # the arm stops as the hand closes
    # every message fits its schema
    assert all(schema_errors("motor_commands", {k: v for k, v in m.items() if k != "tick"}) is None for m in t.motor)
    assert registry()["motor_commands"]  # (the schema exists)


def test_each_step_sends_at_most_one_move_of_004_rad(worlds):
    t = worlds["default"]
    joints = [[c["value"] for c in m["commands"] if c["motor"].startswith("joint")] for m in t.motor]
    joints = [j for j in joints if j]
    for a, b in zip(joints, joints[1:], strict=False):
        assert abs(sum(b) - math.pi) < 1e-9  # Eq. 1: the hand stays vertical
        d1, d2, d3 = (abs(x - y) for x, y in zip(a, b, strict=True))
        # one move: a3 steps 0.04 (Eq. 4-5, a1 and a2 follow), or homing steps a1 and a2 by 0.04 at most
        assert d3 <= 0.04 + 1e-9 or max(d1, d2) <= 0.04 + 1e-9
    assert all(len([c for c in m["commands"] if c["motor"] == "gripper"]) <= 1 for m in t.motor)


def test_pedestal_crash_uncrash_over_then_grip(worlds):
    t = worlds["pedestal"]
    lifted_and_home(t)
    assert first(t, "extend") < first(t, "uncrash") < first(t, "over") < first(t, "stop")
    crash = next(d for d in t.dorsal if d["tick"] < first(t, "uncrash") and d["wrist_force"] > 30)
    assert crash["wrist_fx"] > 10  # the bump came from ahead (the pedestal's side)
    assert t.truths[0]["object"][2] > 0.06  # the object stood on the pedestal


def test_barrier_touches_its_top_skims_it_and_goes_on(worlds):
    t = worlds["barrier"]
    lifted_and_home(t)
    assert 0.012 < tip_z_at(t, first(t, "bounce")) < 0.025  # the first bounce is on the 0.02 m barrier top


def test_small_object_is_gripped_lower_with_less_lifting(worlds):
    small, tall = worlds["small"], worlds["default"]
    lifted_and_home(small)
    assert not small.line_ticks("arm", "over") and tall.line_ticks("arm", "over")  # lifts less
    grab = small.line_ticks("hand", "grab")[0]
    assert tip_z_at(small, grab) < tip_z_at(tall, tall.line_ticks("hand", "grab")[0])


def test_no_object_gets_stuck_then_retracts_home(worlds):
    t = worlds["none"]
    assert t.found() == ["initial", "stuck", "final"]
    stuck = t.tick_of("stuck")
    assert first(t, "egypt") == stuck  # frozen where it got stuck
    assert stuck < first(t, "hoist") < first(t, "home") < t.tick_of("final")  # then hoist retracts it home
    reach = max(tr["tips"][0][0] for tr in t.truths)
    assert reach > 0.3  # it skimmed to the end of its reach first
    assert math.dist(t.truths[-1]["hand"], t.truths[0]["hand"]) < 0.005


def test_the_hand_skims_the_floor_forward_and_slightly_down(worlds):
    """After the bounce, "going forward and slightly downward to skim the surface" (line 916), "the skim is
    achieved by the combination of multiple bounce and surface tasks" (line 941): the fingertips' world
    position in the world with nothing to grip, from the first bounce to the end of the reach."""
    t = worlds["none"]
    start = first(t, "bounce")
    skim = [(s["tick"], s.get("arm")) for s in t.lines if s["tick"] >= start]
    skim = skim[: next(i for i, (tick, _) in enumerate(skim) if t.tips(tick)[0] > 0.30)]
    assert {m for _, m in skim} == {"bounce", "surface"}  # no descend: the surface move itself goes down again
    runs, run = [], []
    for tick, module in skim:
        if module == "bounce":
            runs, run = runs + [run], []
        else:
            run.append(t.tips(tick))
    runs = [r for r in runs + [run] if len(r) >= 4]
    assert len(runs) >= 2  # bounce, skim, bounce, skim, ...
    for r in runs:
        top = max(range(len(r)), key=lambda i: r[i][1])  # the bounce's lift spent
        down = r[top:]
        assert len(down) >= 3
        for (x0, z0), (x1, z1) in zip(down, down[1:], strict=False):
            assert x1 > x0 + 0.002 and z1 < z0, (x0, z0, x1, z1)  # forward and down, every step
        assert r[top][1] < 0.012  # within a centimetre of the floor
        assert r[top][1] - down[-1][1] < 0.5 * (down[-1][0] - r[top][0])  # slightly: more forward than down


def test_the_default_skim_stays_at_the_floor_until_the_object_is_found(worlds):
    """Fig. 12 (line 916): touching the floor, the hand skims it until the beams find the object; it does
    not climb away from the floor on the way."""
    t = worlds["default"]
    found = min(first(t, m) for m in ("diagonal", "extend", "over"))
    zs = [t.tips(s["tick"])[1] for s in t.lines if first(t, "bounce") <= s["tick"] < found]
    assert len(zs) >= 3 and max(zs) < 0.008
    assert zs[-1] <= zs[0] + 0.005


def test_a_wider_object_gets_its_own_aperture(worlds):
    """The grip "opens more than required by the size of the object, but proportionally to it" (line 735)."""
    wide, default = worlds["wide"], worlds["default"]
    lifted_and_home(wide)
    a_wide, a_box = wide.aperture_before_close(), default.aperture_before_close()
    assert a_wide > 0.04 and a_box > WIDTH  # more than required
    assert a_wide / 0.04 == pytest.approx(a_box / WIDTH, rel=0.02)  # and in proportion to the width
    assert wide.aperture_profile()["plateau"] > default.aperture_profile()["plateau"] + 0.01


# ----------------------------------------------------------------------------- the aperture conditions
def holding(trace: Trace) -> bool:
    return "holding" in trace.found()


def condition(spec: dict | None = None, upd: dict | None = None, seed: int = 0, **kw) -> Trace:
    """The grip declaration's SMS with these specification and update fields changed."""
    p = declared("sms")
    specification = dataclasses.replace(p.specification, **(spec or {}))
    p = declared("sms", specification=specification, update=dataclasses.replace(p.update, **(upd or {})))
    return run("default", sms=p, ticks=2000, behaviors={5: CONTEXT}, seed=seed, until=holding, **kw)


def check_gripped(trace: Trace) -> float:
    assert holding(trace) and trace.truths[-1]["object_held"]
    return trace.aperture_before_close()


MGA = 0.0656  # m, the maximum grip aperture (Fig. 15 a, line 939)


@pytest.mark.parametrize(
    ("spec", "upd"),
    [({}, {}), ({"dorsal_association": False}, {}), ({}, {"enabled": True})],
    ids=["dorsal (b)", "context (c)", "update (d)"],
)
def test_both_mga_peaks_around_the_specified_aperture(spec, upd):
    """Fig. 15 (b)-(d), line 955: "The first MGA peak is modeled by setting a fixed MGA value to the grip
    aperture for a short while when the execution starts"; then "the grip aperture typically reaches the
    specified value ... much closer to the target object width" than the MGA, yet larger than it; "the
    second MGA peak occurs because the grippers touch the surface; the grip aperture is set to become
    maximal". The grippers then squeeze the object: "smaller than the original target object width"
    (line 940). All measured on the real aperture in the closed loop."""
    t = condition(spec, upd)
    check_gripped(t)
    p = t.aperture_profile()
    assert p["first_peak"] > MGA - 0.002  # the fixed MGA, before the hand meets the surface
    assert p["plateau"] > WIDTH and p["plateau"] - WIDTH < 0.25 * (MGA - WIDTH)  # the specified value
    assert p["second_peak"] > p["plateau"] + 0.02  # opened toward the maximum on touching the surface
    assert p["at_grab"] < p["plateau"] + 0.001  # back to the (specified or updated) aperture for the grab
    assert p["squeezed"] < WIDTH  # squeezing the object


def test_unmodified_controller_opens_to_the_maximum():
    """Line 939-940: the unmodified controller "almost always reaches 0.0656m (the maximum grip aperture, or
    MGA) before the grip closes around the target object. The grippers squeeze the target object, and thus
    the resulting grip aperture is smaller than the original target object width"."""
    t = condition({"enabled": False})
    assert check_gripped(t) == pytest.approx(MGA, abs=3e-4)
    assert t.aperture_profile()["squeezed"] < WIDTH


def test_context_specification_spreads_over_five_executions():
    """Fig. 15 (c), line 965: "Five executions produced a range of context-specified values rather than a
    precise value", the spread of the approximate rate (Eq. 11); the dorsal association is precise."""
    runs = [condition({"dorsal_association": False}, seed=s) for s in range(5)]
    apertures = [check_gripped(t) for t in runs]
    rates = [t.sms.running().specified.rate for t in runs]
    assert all(WIDTH < a < WIDTH * 1.1 * 1.2 + 3e-4 for a in apertures)
    assert max(apertures) - min(apertures) > 0.001  # a range, not a precise value
    assert sorted(apertures) == [a for _, a in sorted(zip(rates, apertures, strict=True))]  # spread by the rate
    dorsal = [check_gripped(condition(seed=s)) for s in range(5)]
    assert max(dorsal) - min(dorsal) < 0.2 * (max(apertures) - min(apertures))  # the dorsal one: precise


@pytest.mark.parametrize(
    ("spec", "drop_width", "reason"),
    [
        ({"dorsal_association": False}, False, "unfamiliar skill"),
        ({"semantic_analysis": True}, False, "semantic analysis"),
        ({}, True, "dorsal data delayed"),
    ],
)
def test_the_context_takes_over_when_the_dorsal_association_cannot(spec, drop_width, reason):
    def no_width(values):
        return {k: v for k, v in values.items() if k != "object_width"}

    t = condition(spec, dorsal_filter=no_width if drop_width else None)
    specified = t.sms.running().specified
    assert (specified.source, specified.reason) == ("context", reason)
    expected = specified.rate * WIDTH * 1.2  # Eq. 11 into Eq. 10, plus the closed gap the grippers keep
    assert check_gripped(t) == pytest.approx(expected, abs=3e-4)


def test_update_brings_the_aperture_closer_to_the_width():
    """Fig. 15 (d), line 972: "the updated value comes closer to the object width than the specified value"."""
    specified = check_gripped(condition())
    t = condition(upd={"enabled": True})
    updated = check_gripped(t)
    assert WIDTH < updated < specified - 3e-4  # closer to the object's width, still clear of it
    assert updated - WIDTH < 0.7 * (specified - WIDTH)
    assert t.sms.running().plan.values["grip_aperture"] < t.sms.running().specified.values["grip_aperture"]


# ----------------------------------------------------------------------------- stop
def test_stop_holds_the_arm_still_until_a_new_behavior():
    stop = {"id": "b2", "scheme": "stop", "action": "stop", "bindings": {}, "activation": 0.9}
    again = {**GRIP, "id": "b3"}
    t = run("default", ticks=4000, behaviors={5: GRIP, 150: stop, 700: again}, until=done)
    stopped = [m["tick"] for m in t.motor if 150 < m["tick"] < 700]
    assert not stopped  # no further moves after the stop
    still = [tr["joint3"] for tr in t.truths if 250 <= tr["tick"] < 700]
    assert max(math.dist(a, still[0]) for a in still) < 0.001  # the arm holds still
    assert any(m["tick"] > 700 for m in t.motor)  # the new behavior starts a new plan
    assert t.truths[-1]["object_lifted"]


def test_a_behavior_that_binds_release_deposits_the_object_at_home():
    release = {**GRIP, "bindings": {**GRIP["bindings"], "release": True}}
    t = run("default", ticks=3000, behaviors={5: release})
    assert t.found() == ["initial", "holding", "final"]
    assert t.line_ticks("hand", "deposit") and t.line_ticks("hand", "deposit")[0] > t.tick_of("final") - 20
    end = t.truths[-1]
    assert not end["object_held"] and end["object"][2] == pytest.approx(0.04, abs=0.002)  # let go, standing
    assert math.dist(end["hand"], t.truths[0]["hand"]) < 0.005  # and the arm stays home
