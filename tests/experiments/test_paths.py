"""Fig. 12-14's scenery and points: read from the world and from a trial's events, not placed by hand."""

from __future__ import annotations

import pytest

from lida.experiments.measures import GripTrace
from lida.experiments.paths import Truths, points, pushed, scenery, spread, tip_at, trial_ranges


def test_the_scenery_is_what_the_world_builds() -> None:
    fixed, thing = scenery({"sim": {"world": "grip_pedestal.xml"}})
    (pedestal,) = fixed
    assert pedestal.name == "pedestal"
    assert (pedestal.x, pedestal.z, pedestal.half_x, pedestal.half_z) == pytest.approx((0.26, 0.02, 0.04, 0.02))
    assert thing is not None and (thing.x, thing.z, thing.half_z) == pytest.approx((0.26, 0.08, 0.04))  # on top
    fixed, thing = scenery({"sim": {"objects": {"pos": [0.25, 0.0, 0.04], "width": 0.03}}})
    assert fixed == [] and thing is not None and (thing.x, thing.z) == pytest.approx((0.25, 0.04))
    fixed, thing = scenery({"sim": {"world": "grip_none.xml"}})
    assert fixed == [] and thing is None


def _trace(modules: list[tuple[int, str]], held_from: int, ticks: range) -> GripTrace:
    n = len(ticks)
    return GripTrace(list(ticks), [t / 1000 for t in ticks], [0.1] * n, [0.03] * n, [False] * n,
                     [t >= held_from for t in ticks], [], modules, [], [], [])


def test_points_a_to_e_come_from_the_trials_events() -> None:
    modules = [(10, "engarde"), (30, "descend"), (60, "descend"), (90, "bounce"), (100, "surface"),
               (120, "bounce"), (140, "diagonal"), (150, "over"), (170, "extend"), (190, "stop"), (200, "hoist")]
    trace = _trace(modules, held_from=200, ticks=range(0, 400, 10))
    assert points(trace, 0, 390) == {"a": 30, "b": 90, "c": 140, "d": 170, "e": 200}
    assert tip_at(trace, 145) == (0.14, 0.1)  # the last frame at or before the event
    assert points(trace, 95, 390) == {}  # no descend in that window: no a, and nothing after it
    # a trial that has not reached the object yet has no d or e
    assert points(_trace(modules[:7], held_from=10**6, ticks=range(0, 400, 10)), 0, 390) == {"a": 30, "b": 90, "c": 140}
    assert trial_ranges([0, 0, 1, 1, 1], [0, 10, 20, 30, 40]) == {0: (0, 10), 1: (20, 40)}
    assert spread([0.25]) is None and spread([0.25, 0.26]) == pytest.approx(0.00707, abs=1e-5)


def test_a_box_shoved_before_the_grip_is_told_apart_from_one_met_in_place() -> None:
    ticks = [0, 10, 20, 30, 40]
    truths = Truths([0] * 5, [0.0] * 5, [0.26, 0.26, 0.2605, 0.27, 0.27])
    assert pushed(truths, ticks, 0, 20) is None  # 0.5 mm: met in place
    assert pushed(truths, ticks, 0, 30) == pytest.approx(0.01)
    assert pushed(Truths([0] * 5, [0.0] * 5, [None] * 5), ticks, 0, 30) is None  # no object
