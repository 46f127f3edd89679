"""PAM: excitation, propagation with upscale, linear decay, the percept threshold, semantic attributes."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services.perception import (
    BaseLevelLearningParams,
    FeatureBinding,
    PamLink,
    PamNode,
    PerceptionCore,
    PerceptionParams,
    SemanticAttribute,
)
from tests.support.declared import declared

from .harness import message, schema_errors


def features(tick: int, seq: int = 0, **values: float):
    return message("features", {"features": values}, tick=tick, seq=seq)


def nodes(out) -> dict[str, dict]:
    return {n["id"]: n for n in out["percept"][0]["nodes"]} if out else {}


def saturating(core: PerceptionCore, tick: int, **values: float) -> list:
    """Enough features messages at `tick` to take a node its bindings excite from 0 to 1."""
    repeats = math.ceil(1.0 / min(b.weight for b in core.p.bindings if b.weight > 0)) + 1
    return [features(tick, i, **values) for i in range(repeats)]


def simple(**kw) -> PerceptionCore:
    params = PerceptionParams(
        nodes=[PamNode("a", **kw), PamNode("b")],
        links=[PamLink("a", "b")],
        bindings=[FeatureBinding("fa", "a")],
        semantics=[],
    )
    params.check()
    return PerceptionCore(params, 0)


def test_a_detector_excites_its_node_by_value_times_weight():
    core = PerceptionCore(
        PerceptionParams(nodes=[PamNode("a")], links=[], bindings=[FeatureBinding("f", "a", 0.5)], semantics=[]), 0
    )
    core.step(0, {"features": [features(0, f=0.8)]})
    assert core.total("a") == pytest.approx(0.4)
    core.step(0, {"features": [features(0, f=0.8)]})
    assert core.total("a") == pytest.approx(0.8)


def test_activation_propagates_to_parents_scaled_by_the_upscale_factor():
    core = simple()
    assert core.p.upscale == 0.6  # the LIDA Framework's default
    core.step(0, {"features": [features(0, fa=1.0)]})
    assert core.total("a") == 1.0 and core.total("b") == pytest.approx(0.6)
    out = core.step(0, {"features": [features(0, fa=1.0)]})
    assert core.total("b") == 1.0
    assert set(nodes(out)) == {"a", "b"}
    assert out["percept"][0]["links"] == [{"source": "a", "sink": "b", "activation": 1.0}]


def test_decay_is_linear_per_tick_and_does_not_depend_on_the_period():
    coarse, fine = simple(decay=0.01), simple(decay=0.01)
    for core in (coarse, fine):
        core.step(0, {"features": [features(0, fa=1.0)]})
    coarse.step(25, {})
    for tick in range(1, 26):
        fine.step(tick, {})
    assert coarse.total("a") == pytest.approx(0.75) and fine.total("a") == pytest.approx(0.75)
    coarse.step(200, {})
    assert coarse.total("a") == 0.0  # floor at zero


def test_the_percept_threshold_binds():
    core = simple(decay=0.0)
    assert core.step(0, {"features": [features(0, fa=0.69)]}) == {}
    out = core.step(1, {"features": [features(1, fa=0.01)]})
    assert nodes(out)["a"]["activation"] == pytest.approx(0.7)


def test_a_node_decays_out_of_the_percept_on_the_right_tick():
    core = simple(decay=0.01)
    core.step(0, {"features": [features(0, fa=0.8)]})
    assert "a" in nodes(core.step(9, {}))  # 0.71
    assert core.step(11, {}) == {"percept": [{"nodes": [], "links": []}]}  # 0.69: gone, said once
    assert core.step(12, {}) == {}


def test_total_is_base_plus_current_capped_at_one():
    core = simple(base_activation=0.5, decay=0.0)
    out = core.step(0, {"features": [features(0, fa=0.1)]})  # 0.5 + 0.1
    assert out == {}
    out = core.step(1, {"features": [features(1, fa=0.9)]})
    assert nodes(out)["a"]["activation"] == 1.0


def test_holding_needs_the_beam_squeezed_and_the_fingers_apart():
    core = PerceptionCore(declared("perception"), 0)
    out = core.step(0, {"features": saturating(core, 0, beam_squeezed=1.0, fingers_apart=0.0)})
    assert core.total("holding") == 0.0 and out == {}
    out = core.step(1, {"features": saturating(core, 1, beam_squeezed=1.0, fingers_apart=1.0, touching=1.0)})
    assert set(nodes(out)) == {"holding", "touching"}


def test_stuck_is_the_arm_still_while_away_and_nothing_between_the_grippers():
    core = PerceptionCore(declared("perception"), 0)
    out = core.step(0, {"features": saturating(core, 0, arm_still=1.0, arm_home=1.0)})
    assert set(nodes(out)) == {"at_home"}  # still at home: resting, not stuck
    out = core.step(1, {"features": saturating(core, 1, arm_still=1.0, arm_away=1.0)})
    assert {"away", "stuck"} <= set(nodes(out))
    out = core.step(2, {"features": saturating(core, 2, arm_still=1.0, arm_away=1.0, beam_broken=1.0)})
    assert core.current["stuck"] == 0.0 and "stuck" not in nodes(out)  # something between the grippers: the grab


def test_the_object_gets_a_semantic_size_from_its_width():
    core = PerceptionCore(declared("perception"), 0)
    out = core.step(0, {"features": saturating(core, 0, object_seen=1.0, object_width=0.025)})
    assert nodes(out)["object"] == {"id": "object", "activation": 1.0, "size": "small", "width": 0.025}
    out = core.step(1, {"features": saturating(core, 1, object_seen=1.0, object_width=0.03)})
    assert nodes(out)["object"]["size"] == "large"  # a value on a boundary takes the upper label
    out = core.step(2, {"features": saturating(core, 2, object_seen=1.0)})
    assert nodes(out)["object"]["size"] == "large"  # the last sensed width stays
    out = core.step(3, {"features": saturating(core, 3, object_seen=1.0)})
    assert nodes(out)["graspable"] == {"id": "graspable", "activation": 1.0, "kind": "category"}


def test_declaration_checks_name_the_bad_key():
    cases = [
        (dict(nodes=[PamNode("object")], links=[PamLink("object", "nowhere")]), "links\\[0\\].sink"),
        (dict(bindings=[FeatureBinding("f", "nowhere")]), "bindings\\[0\\].node"),
        (dict(nodes=[PamNode("a"), PamNode("a")], links=[], bindings=[], semantics=[]), "nodes\\[1\\].id"),
        (dict(percept_threshold=1.5), "percept_threshold"),
    ]
    for kwargs, key in cases:
        with pytest.raises(ValueError, match=key):
            PerceptionParams(**kwargs).check()
    with pytest.raises(ValueError, match="labels"):
        SemanticAttribute("object", "size", "w", [0.03], ["small"]).check()
    with pytest.raises(ValueError, match="bounds"):
        SemanticAttribute("object", "size", "w", [0.03, 0.01], ["a", "b", "c"]).check()


values = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.integers(-3, 3)
feature_names = st.sampled_from(["object_seen", "object_width", "touching", "beam_broken", "stop", "other"])
steps = st.lists(
    st.tuples(st.integers(0, 40), st.lists(st.dictionaries(feature_names, values, max_size=6), max_size=3)),
    max_size=12,
)


@settings(max_examples=60, deadline=None)
@given(steps)
def test_activations_stay_in_0_1_whatever_the_features(script):
    core = PerceptionCore(declared("perception"), 0)
    tick = 0
    for gap, bodies in script:
        tick += gap
        out = core.step(tick, {"features": [features(tick - 1, i, **b) for i, b in enumerate(bodies)]})
        assert all(0.0 <= core.total(n) <= 1.0 for n in core.nodes)
        for body in out.get("percept", []):
            assert schema_errors("percept", body) is None
            for item in body["nodes"] + body["links"]:
                assert math.isfinite(item["activation"]) and 0.0 <= item["activation"] <= 1.0


# ----- the broadcast reaches PAM: base-level learning -------------------------------------------
def broadcast(tick: int, *content: tuple[str, float]):
    coalition = {"codelet": "c", "nodes": [{"id": i, "activation": a} for i, a in content], "activation": 0.9}
    return message("broadcast", {"coalition": coalition, "trigger": "individual"}, tick=tick)


def learner(learning: str = "base_level", **base_level) -> PerceptionCore:
    params = PerceptionParams(
        nodes=[PamNode("a", decay=0.0), PamNode("b", base_activation=0.1, decay=0.0)],
        bindings=[FeatureBinding("fa", "a", 0.1), FeatureBinding("fb", "b", 0.1)],
        learning=learning,
        base_level=BaseLevelLearningParams(**base_level),
    )
    params.check()
    return PerceptionCore(params, 0)


def test_without_learning_the_broadcast_changes_nothing():
    core = learner("none")
    core.step(0, {"broadcast": [broadcast(0, ("a", 1.0))]})
    assert core.base == {"a": 0.0, "b": 0.1}


def test_broadcast_nodes_base_levels_are_reinforced_up_to_the_maximum_and_decay_to_the_declared():
    core = learner(rate=0.2, decay=0.001, maximum=0.5)
    core.step(0, {"broadcast": [broadcast(0, ("a", 0.5), ("b", 1.0), ("unknown", 1.0))]})
    assert core.base == {"a": pytest.approx(0.1), "b": pytest.approx(0.3)}
    for t in range(1, 4):
        core.step(t, {"broadcast": [broadcast(t, ("b", 1.0))]})
    assert core.base["b"] == pytest.approx(0.5)  # capped (0.1 + 4 x 0.2, less 3 ticks of decay)
    core.step(1000, {})
    assert core.base == {"a": 0.0, "b": pytest.approx(0.1)}  # the learnt part is gone; the declared one stays


def test_a_learnt_node_is_recognised_sooner_but_never_without_its_features():
    fresh, learnt = learner(rate=0.3, maximum=0.6), learner(rate=0.3, maximum=0.6)
    learnt.step(0, {"broadcast": [broadcast(0, ("a", 1.0)), broadcast(0, ("a", 1.0))]})
    assert learnt.step(1, {}) == {}  # base 0.6 alone: under the percept threshold

    def frames_to_recognise(core, start):
        for k in range(20):
            if "a" in nodes(core.step(start + k, {"features": [features(start + k, fa=1.0)]})):
                return k + 1
        return None

    assert frames_to_recognise(fresh, 10) == 7 and frames_to_recognise(learnt, 10) == 1


def test_the_learnt_maximum_must_stay_under_the_percept_threshold():
    with pytest.raises(ValueError, match=r"base_level\.maximum: expected a number under percept_threshold"):
        PerceptionParams(learning="base_level", base_level=BaseLevelLearningParams(maximum=0.7)).check()
    PerceptionParams(learning="none", base_level=BaseLevelLearningParams(maximum=0.7)).check()
