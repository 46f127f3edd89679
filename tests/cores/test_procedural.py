"""Procedural Memory and Action Selection: recruitment, instantiation, the candidate threshold, refractoriness."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services.procedural import CheckPoint, Expectation, ProceduralCore, ProceduralParams, Scheme
from tests.support.declared import declared

from .harness import message, schema_errors


def broadcast(tick: int, *nodes: dict, number: int = 0):
    coalition = {"codelet": "c", "nodes": list(nodes), "activation": 0.9}
    return message("broadcast", {"coalition": coalition, "trigger": "individual", "number": number}, tick=tick)


def node(id_: str, activation: float, **attrs):
    return {"id": id_, "activation": activation, **attrs}


def core_with(*schemes: Scheme, **kw) -> ProceduralCore:
    params = ProceduralParams(schemes=list(schemes), **kw)
    params.check()
    return ProceduralCore(params, 0)


def run(core, ticks, inputs_at=lambda t: {}) -> list[tuple[int, dict]]:
    out = []
    for t in ticks:
        for body in core.step(t, inputs_at(t)).get("behavior", []):
            assert schema_errors("behavior", body) is None
            out.append((t, body))
    return out


def test_scheme_activation_is_present_fraction_times_activation_plus_base():
    core = core_with(Scheme("s", ["a", "b"], "act", base_activation=0.1))
    scheme = core.p.schemes[0]
    assert core.scheme_activation(scheme, {"a": node("a", 0.6)}) == pytest.approx(0.4)
    assert core.scheme_activation(scheme, {"a": node("a", 0.6), "b": node("b", 1.0)}) == pytest.approx(0.9)
    assert core.scheme_activation(scheme, {"a": node("a", 1.0), "b": node("b", 1.0)}) == 1.0  # capped
    assert core.scheme_activation(scheme, {"c": node("c", 1.0)}) is None  # not recruited


def test_the_selection_threshold_binds():
    core = core_with(Scheme("s", ["a", "b"], "act"), selection_threshold=0.3)
    core.step(0, {"broadcast": [broadcast(0, node("a", 0.58))]})
    assert core.behaviors == []  # 0.29
    core.step(1, {"broadcast": [broadcast(1, node("a", 0.6))]})
    assert [b.activation for b in core.behaviors] == [pytest.approx(0.3)]


def test_the_grip_behavior_binds_the_grasp_target_s_object_size_and_width():
    core = ProceduralCore(declared("procedural"), 0)
    target = node("grasp_target", 0.9, object="object", size="small", width=0.025)
    out = core.step(0, {"broadcast": [broadcast(0, target)]})
    assert out["behavior"] == [
        {
            "id": "grip-0",
            "scheme": "grip",
            "action": "grip",
            "context": ["grasp_target"],
            "result": ["holding"],
            "bindings": {"object": "object", "size": "small", "width": 0.025},
            "activation": 1.0,
        }
    ]
    assert out["expectation"][0]["id"] == "expectation:grip"
    assert [p["id"] for p in out["expectation"][0]["points"]] == ["initial", "holding", "stuck", "final"]
    assert core.step(10, {"broadcast": [broadcast(10, node("object", 0.9))]}) == {}  # the object alone: no grip


def test_an_unresolvable_binding_is_left_out():
    core = ProceduralCore(declared("procedural"), 0)
    out = core.step(0, {"broadcast": [broadcast(0, node("grasp_target", 0.9, object="object"))]})
    assert out["behavior"][0]["bindings"] == {"object": "object"}


def test_the_candidate_threshold_lowers_linearly_while_nothing_is_chosen():
    core = core_with(Scheme("s", ["a"], "act"), behavior_decay=0.0)
    broadcasts = {0: [broadcast(0, node("a", 0.555))]}
    chosen = run(core, range(0, 40), lambda t: {"broadcast": broadcasts.get(t, [])})
    assert [t for t, _ in chosen] == [25]  # 0.8 - 0.01 x 25 = 0.55 <= 0.555 < 0.56
    core = core_with(Scheme("s", ["a"], "act"), behavior_decay=0.0, candidate_threshold=1.0)
    core.step(3, {"broadcast": [broadcast(3, node("a", 0.5))]})
    threshold = core.selector.threshold
    assert [threshold(t) for t in (3, 13, 53, 83, 103, 200)] == pytest.approx([1.0, 0.9, 0.5, 0.2, 0.0, 0.0])


def test_the_candidate_threshold_stops_at_its_declared_minimum():
    core = core_with(Scheme("s", ["a"], "act"), behavior_decay=0.0, threshold_minimum=0.6)
    broadcasts = {0: [broadcast(0, node("a", 0.5))]}
    assert run(core, range(0, 300), lambda t: {"broadcast": broadcasts.get(t, [])}) == []
    assert core.selector.threshold(299) == pytest.approx(0.6)
    with pytest.raises(ValueError, match="threshold_minimum"):
        ProceduralParams(threshold_minimum=0.9).check()


def test_the_candidate_threshold_rests_while_no_behavior_waits():
    core = core_with(Scheme("s", ["a"], "act"), behavior_decay=0.0)
    run(core, range(0, 500))  # a long quiet spell
    assert core.selector.threshold(499) == 0.8 and core.selector.threshold(5000) == 0.8
    broadcasts = {500: [broadcast(500, node("a", 0.555))]}
    chosen = run(core, range(500, 540), lambda t: {"broadcast": broadcasts.get(t, [])})
    assert [t for t, _ in chosen] == [525]  # as from the start, not at once


def test_the_candidate_threshold_lowers_only_while_behaviors_wait():
    # a behavior waits from 0 and decays away (0.5 - 0.01 x 40 = 0.1 at 40): the threshold lowers, then rests
    core = core_with(Scheme("s", ["a"], "act"), behavior_decay=0.01, threshold_decay=0.005)
    core.step(0, {"broadcast": [broadcast(0, node("a", 0.5))]})
    run(core, range(1, 40))
    assert core.behaviors and core.selector.threshold(39) == pytest.approx(0.605)
    run(core, range(40, 200))
    assert core.behaviors == [] and core.selector.threshold(199) == 0.8
    # the next one lowers it from its own arrival, not from the first's
    core.step(200, {"broadcast": [broadcast(200, node("a", 0.5))]})
    assert [core.selector.threshold(t) for t in (200, 210)] == pytest.approx([0.8, 0.75])


def test_the_threshold_resets_after_a_choice_and_the_refractory_period_holds():
    core = core_with(Scheme("s", ["a"], "act"), Scheme("t", ["b"], "other"), behavior_decay=0.0)
    broadcasts = {0: [broadcast(0, node("a", 1.0))], 1: [broadcast(1, node("b", 1.0))]}
    chosen = run(core, range(0, 200), lambda t: {"broadcast": broadcasts.get(t, [])})
    assert [(t, b["scheme"]) for t, b in chosen] == [(0, "s"), (80, "t")]  # t (1.0) waited out the refractory period
    assert core.behaviors == [] and core.selector.threshold(199) == 0.8  # nothing waits: it rests


def test_after_a_choice_the_threshold_holds_through_the_refractory_period_then_lowers_again():
    core = core_with(Scheme("s", ["a"], "act"), Scheme("t", ["b"], "other"), behavior_decay=0.0)
    core.step(0, {"broadcast": [broadcast(0, node("a", 1.0), node("b", 0.3))]})  # s chosen, t (0.3) waits
    threshold = core.selector.threshold
    assert [threshold(t) for t in (0, 40, 80, 90, 130)] == pytest.approx([0.8, 0.8, 0.8, 0.7, 0.3])
    chosen = run(core, range(1, 200))
    assert [(t, b["scheme"]) for t, b in chosen] == [(130, "t")]  # 0.8 - 0.01 x 50 = 0.3


def test_the_refractory_period_holds_even_for_a_fully_active_behavior():
    broadcasts = {t: [broadcast(t, node("a", 1.0, k=t))] for t in (0, 5, 29)}
    core = core_with(Scheme("s", ["a"], "act", bindings={"k": "a.k"}), refractory=30, behavior_decay=0.0)
    chosen = run(core, range(0, 100), lambda t: {"broadcast": broadcasts.get(t, [])})
    assert [(t, b["bindings"]["k"]) for t, b in chosen] == [(0, 0), (30, 5), (60, 29)]


def test_the_choice_depends_on_the_period_only_by_rounding_up_to_the_next_step():
    ticks = {}
    for period in (1, 7, 10):
        core = core_with(Scheme("s", ["a"], "act"), behavior_decay=0.0, period=period)
        broadcasts = {0: [broadcast(0, node("a", 0.555))], 300: [broadcast(300, node("a", 0.6))]}
        steps = range(0, 600, period)
        inputs = {t: [m for s, ms in broadcasts.items() if t - period < s <= t for m in ms] for t in steps}
        ticks[period] = [t for t, _ in run(core, steps, lambda t, inputs=inputs: {"broadcast": inputs[t]})]
    assert ticks[1] == [25, 320]  # 0.6: 0.8 - 0.01 x 20
    for period in (7, 10):
        assert all(0 <= late - exact < period for late, exact in zip(ticks[period], ticks[1], strict=True)), ticks


def test_the_most_active_behavior_wins_and_ties_go_to_the_smaller_scheme_id():
    core = core_with(Scheme("b", ["x"], "b"), Scheme("a", ["x"], "a"), Scheme("c", ["y"], "c"))
    out = core.step(0, {"broadcast": [broadcast(0, node("x", 0.9), node("y", 0.95))]})
    assert out["behavior"][0]["scheme"] == "c"
    core = core_with(Scheme("b", ["x"], "b"), Scheme("a", ["x"], "a"))
    out = core.step(0, {"broadcast": [broadcast(0, node("x", 0.9))]})
    assert out["behavior"][0]["scheme"] == "a"


def test_behaviors_decay_linearly_and_are_dropped():
    core = core_with(Scheme("s", ["a"], "act"), candidate_threshold=1.0, threshold_decay=0.0, behavior_decay=0.01)
    core.step(0, {"broadcast": [broadcast(0, node("a", 0.5))]})
    core.step(20, {})
    assert core.behaviors[0].activation == pytest.approx(0.3)
    core.step(39, {})
    assert core.behaviors[0].activation == pytest.approx(0.11)
    core.step(41, {})
    assert core.behaviors == []


def test_a_repeated_instantiation_refreshes_the_waiting_behavior():
    core = core_with(Scheme("s", ["a"], "act", bindings={"v": "a.k"}), candidate_threshold=1.0, threshold_decay=0.0)
    core.step(0, {"broadcast": [broadcast(0, node("a", 0.5, k=1))]})
    core.step(10, {"broadcast": [broadcast(10, node("a", 0.6, k=1)), broadcast(10, node("a", 0.4, k=2))]})
    assert [(b.id, b.bindings, round(b.activation, 6)) for b in core.behaviors] == [
        ("s-0", {"v": 1}, 0.6),
        ("s-1", {"v": 2}, 0.4),
    ]


def test_bad_declarations_name_their_key():
    with pytest.raises(ValueError, match="bindings.v"):
        Scheme("s", ["a"], "act", bindings={"v": "nodot"}).check()
    with pytest.raises(ValueError, match="context"):
        Scheme("s", [], "act").check()
    with pytest.raises(ValueError, match="schemes\\[1\\].id"):
        ProceduralParams(schemes=[Scheme("s", ["a"], "x"), Scheme("s", ["b"], "y")]).check()


numbers = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.integers(-2, 2)
attr = st.one_of(st.text(max_size=3), numbers, st.booleans(), st.lists(st.integers(), max_size=2))
nodes = st.lists(
    st.fixed_dictionaries(
        {"id": st.sampled_from(["object", "stop", "holding", "x"]), "activation": numbers},
        optional={"size": attr},
    ),
    max_size=4,
)
script = st.lists(st.tuples(st.integers(0, 100), st.lists(nodes, max_size=2)), max_size=12)


@settings(max_examples=60, deadline=None)
@given(script)
def test_activations_stay_in_0_1_whatever_is_broadcast(steps):
    core = ProceduralCore(declared("procedural"), 0)
    tick = 0
    for gap, contents in steps:
        tick += gap
        out = core.step(tick, {"broadcast": [broadcast(tick, *c) for c in contents]})
        for body in out.get("behavior", []):
            assert schema_errors("behavior", body) is None
            assert math.isfinite(body["activation"]) and 0.0 <= body["activation"] <= 1.0
        assert all(0.0 <= b.activation <= 1.0 for b in core.behaviors)
        assert 0.0 <= core.selector.threshold(tick) <= 1.0


# ----- recruitment by result, the expectation codelet, the behavior under way -------------------
def test_a_desired_result_in_the_broadcast_recruits_its_scheme_weighted_as_declared():
    """The Framework's adding list: a result node the broadcast marks desirable (a goal) recruits the scheme."""
    scheme = Scheme("fetch", ["seen"], "fetch", result=["held", "near"], base_activation=0.1)
    core = core_with(scheme, result_weight=0.5)
    assert core.scheme_activation(scheme, {"held": node("held", 0.2)}) is None  # no desirability: not a goal
    goal = {"held": node("held", 0.2, desirability=0.8)}
    assert core.scheme_activation(scheme, goal) == pytest.approx(0.5 * 0.8 / 2 + 0.1)
    both = {**goal, "seen": node("seen", 0.6)}
    assert core.scheme_activation(scheme, both) == pytest.approx(0.6 + 0.5 * 0.8 / 2 + 0.1)
    weighted = core_with(scheme, context_weight=0.5, result_weight=0.0)
    assert weighted.scheme_activation(scheme, both) == pytest.approx(0.5 * 0.6 + 0.1)
    out = core_with(scheme, candidate_threshold=0.0).step(0, {"broadcast": [broadcast(0, *goal.values())]})
    assert out["behavior"][0]["scheme"] == "fetch"  # recruited by its result alone


def expecting_scheme(**kw) -> Scheme:
    points = [
        CheckPoint("initial", ["at_home"], absent=["holding"], unseen=["away"]),
        CheckPoint("holding", ["holding"]),
        CheckPoint("stuck", ["stuck"], absent=["holding"]),
        CheckPoint("final", ["at_home"], seen=["away"]),
    ]
    expectation = Expectation(points, ends=["final", "stuck"], **kw)
    return Scheme("grip", ["target"], "grip", result=["holding"], base_activation=0.2, expectation=expectation)


def test_selecting_a_behavior_with_an_expectation_creates_its_expectation_codelet():
    core = core_with(expecting_scheme(refractory=30), candidate_threshold=0.5)
    out = core.step(0, {"broadcast": [broadcast(0, node("target", 0.9))]})
    assert [b["id"] for b in out["behavior"]] == ["grip-0"]
    (codelet,) = out["expectation"]
    assert schema_errors("expectation_codelet", codelet) is None
    assert codelet["id"] == "expectation:grip" and codelet["behavior"] == "grip-0"
    assert codelet["base_activation"] == 1.0 and codelet["refractory"] == 30 and codelet["ends"] == ["final", "stuck"]
    assert codelet["points"][0] == {
        "id": "initial",
        "looks_for": ["at_home"],
        "absent": ["holding"],
        "unseen": ["away"],
    }
    assert core.under_way == {"grip": "grip-0"}
    plain = core_with(Scheme("stop", ["stop"], "stop"), candidate_threshold=0.5)
    assert set(plain.step(0, {"broadcast": [broadcast(0, node("stop", 0.9))]})) == {"behavior"}  # none without one


def point(id_: str, behavior: str, activation: float = 0.9):
    return node(id_, activation, behavior=behavior)


@pytest.mark.parametrize("end", ["final", "stuck"])
def test_the_behavior_is_under_way_until_an_end_point_of_it_is_broadcast(end):
    """While under way its scheme is not instantiated again; its final or stuck result ends it."""
    core = core_with(expecting_scheme(), candidate_threshold=0.5, refractory=0)
    target = broadcast(0, node("target", 0.9))
    assert [b["id"] for b in core.step(0, {"broadcast": [target]})["behavior"]] == ["grip-0"]
    assert core.step(10, {"broadcast": [broadcast(10, node("target", 0.9), number=1)]}) == {}  # under way
    assert core.behaviors == []
    for tick, content in (
        (20, point("initial", "grip-0")),
        (30, point("holding", "grip-0")),
        (40, point(end, "grip-9")),
    ):  # another behavior's end ends nothing
        assert core.step(tick, {"broadcast": [broadcast(tick, content)]}) == {}
        assert core.under_way == {"grip": "grip-0"}
    assert core.step(50, {"broadcast": [broadcast(50, point(end, "grip-0"))]}) == {}
    assert core.under_way == {}  # ended
    out = core.step(60, {"broadcast": [broadcast(60, node("target", 0.9))]})
    assert [b["id"] for b in out["behavior"]] == ["grip-1"] and out["expectation"][0]["behavior"] == "grip-1"


def test_an_expectation_s_ends_must_be_its_points():
    with pytest.raises(ValueError, match=r"expectation\.ends\[0\]: expected one of the points"):
        Scheme("s", ["a"], "x", expectation=Expectation([CheckPoint("p", ["a"])], ends=["q"])).check()
    with pytest.raises(ValueError, match=r"expectation\.points\[0\]\.looks_for"):
        Scheme("s", ["a"], "x", expectation=Expectation([CheckPoint("p", [])])).check()
