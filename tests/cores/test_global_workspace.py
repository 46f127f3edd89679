"""The Global Workspace: coalition activation, the four triggers, refractory periods, decay, ties."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services.global_workspace import AttentionCodelet, GlobalWorkspaceCore, GlobalWorkspaceParams

from .harness import message, schema_errors


def situation(tick: int, **nodes: float):
    return message("situation", {"nodes": [{"id": k, "activation": v} for k, v in nodes.items()]}, tick=tick)


def expectation(tick: int, codelet: str, activation: float, seq: int = 0):
    body = {"codelet": codelet, "nodes": [{"id": codelet, "activation": activation}], "activation": activation}
    return message("coalition", body, tick=tick, seq=seq)


def gw(**kw) -> GlobalWorkspaceCore:
    kw.setdefault("codelets", [])
    params = GlobalWorkspaceParams(**kw)
    params.check()
    return GlobalWorkspaceCore(params, 0)


def run(core, ticks, inputs_at=lambda t: {}) -> list[tuple[int, dict]]:
    """Step every tick; the broadcasts as (tick, body)."""
    out = []
    for t in ticks:
        for body in core.step(t, inputs_at(t)).get("broadcast", []):
            assert schema_errors("broadcast", body) is None
            out.append((t, body))
    return out


def test_coalition_activation_is_base_level_times_mean_content_activation():
    core = gw(codelets=[AttentionCodelet("look", ["a", "b"], base_activation=0.8)])
    out = core.step(0, {"situation": [situation(0, a=0.5, b=1.0, c=0.2)]})
    coalition = out["broadcast"][0]["coalition"]
    assert coalition["activation"] == pytest.approx(0.8 * 0.75)
    assert coalition["codelet"] == "look" and [n["id"] for n in coalition["nodes"]] == ["a", "b"]
    assert out["broadcast"][0]["trigger"] == "individual" and out["broadcast"][0]["number"] == 0


def test_a_codelet_needs_all_its_nodes():
    core = gw(codelets=[AttentionCodelet("look", ["a", "b"])])
    assert core.step(0, {"situation": [situation(0, a=1.0)]}) == {}
    assert core.coalitions == []


def test_the_individual_threshold_binds():
    core = gw()
    assert core.step(0, {"expectation": [expectation(0, "e", 0.5)]}) == {}
    out = core.step(1, {"expectation": [expectation(1, "f", 0.5001)]})
    assert out["broadcast"][0]["trigger"] == "aggregate"  # 0.5 + 0.5001 > 0.8: both hold, aggregate comes first
    core = gw()
    out = core.step(0, {"expectation": [expectation(0, "e", 0.5001)]})
    assert out["broadcast"][0]["trigger"] == "individual"


def test_the_aggregate_threshold_binds():
    core = gw(coalition_decay=0.0)
    assert core.step(0, {"expectation": [expectation(0, "a", 0.4), expectation(0, "b", 0.4, 1)]}) == {}  # 0.8
    out = core.step(1, {"expectation": [expectation(1, "c", 0.0001)]})
    assert out["broadcast"][0]["trigger"] == "aggregate"
    assert out["broadcast"][0]["coalition"]["codelet"] == "a"  # a tie at 0.4: the smaller codelet id


def test_no_new_coalition_fires_on_its_tick_and_not_before():
    core = gw()
    broadcasts = run(core, range(0, 200), lambda t: {"expectation": [expectation(t, "e", 0.3)]} if t == 10 else {})
    assert [(t, b["trigger"]) for t, b in broadcasts] == [(60, "no_new_coalition")]
    assert broadcasts[0][1]["coalition"]["activation"] == pytest.approx(0.3 - 50 * 0.002)


def test_no_broadcast_fires_on_its_tick_and_not_before():
    core = gw()
    broadcasts = run(core, range(0, 101), lambda t: {"expectation": [expectation(t, "e", 0.1)]} if t % 20 == 0 else {})
    assert [(t, b["trigger"]) for t, b in broadcasts] == [(100, "no_broadcast")]
    assert broadcasts[0][1]["coalition"]["activation"] == pytest.approx(0.1)  # the newest: the others decayed


def test_the_broadcast_refractory_period_holds():
    core = gw()
    strong = {0: [expectation(0, "a", 0.9)], 1: [expectation(1, "b", 0.9)]}
    broadcasts = run(core, range(0, 60), lambda t: {"expectation": strong.get(t, [])})
    assert [(t, b["coalition"]["codelet"], b["number"]) for t, b in broadcasts] == [(0, "a", 0), (40, "b", 1)]


def test_the_codelet_refractory_period_holds():
    core = gw(codelets=[AttentionCodelet("look", ["a"], base_activation=0.2, refractory=50)])
    formed = []
    for t in range(0, 120):
        core.step(t, {"situation": [situation(t, a=1.0)]} if t == 0 else {})
        if core.codelet_fired.get("look") == t:
            formed.append(t)
    assert formed == [0, 50, 100]


def test_coalitions_decay_linearly_and_leave_at_the_removal_threshold():
    core = gw(coalition_decay=0.01, removal_threshold=0.1, delay_no_broadcast=1000, delay_no_new_coalition=1000)
    core.step(0, {"expectation": [expectation(0, "e", 0.3)]})
    core.step(7, {})
    assert core.coalitions[0].activation == pytest.approx(0.23)
    core.step(19, {})
    assert core.coalitions[0].activation == pytest.approx(0.11)
    core.step(21, {})
    assert core.coalitions == []


def test_the_winner_is_the_most_active_and_leaves_the_workspace():
    core = gw()
    out = core.step(0, {"expectation": [expectation(0, "weak", 0.2), expectation(0, "strong", 0.7, 1)]})
    assert out["broadcast"][0]["coalition"]["codelet"] == "strong"
    assert [c.codelet for c in core.coalitions] == ["weak"]


def test_no_coalition_no_broadcast_and_an_empty_situation_is_forgotten():
    core = gw(codelets=[AttentionCodelet("look", ["a"], refractory=0)])
    assert run(core, range(0, 300)) == []
    core.step(300, {"situation": [situation(299, a=1.0)]})
    core.step(301, {"situation": [message("situation", {"nodes": []}, tick=300)]})
    assert core.situation == {}


numbers = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.integers(-2, 2)
nodes = st.lists(st.fixed_dictionaries({"id": st.sampled_from("abcd"), "activation": numbers}), max_size=4)
coalitions = st.fixed_dictionaries({"codelet": st.sampled_from(["x", "y"]), "nodes": nodes, "activation": numbers})
script = st.lists(
    st.tuples(st.integers(0, 60), st.lists(nodes, max_size=2), st.lists(coalitions, max_size=3)), max_size=12
)


@settings(max_examples=60, deadline=None)
@given(script)
def test_activations_stay_in_0_1_whatever_arrives(steps):
    codelets = [AttentionCodelet("ab", ["a", "b"], 0.9, 10), AttentionCodelet("c", ["c"], 0.5, 0)]
    core = GlobalWorkspaceCore(GlobalWorkspaceParams(codelets=codelets), 0)
    tick, numbers_seen = 0, []
    for gap, situations, expectations in steps:
        tick += gap
        inputs = {
            "situation": [message("situation", {"nodes": n}, tick=tick) for n in situations],
            "expectation": [message("coalition", c, tick=tick) for c in expectations],
        }
        for body in core.step(tick, inputs).get("broadcast", []):
            assert schema_errors("broadcast", body) is None
            numbers_seen.append(body["number"])
            for x in [body["coalition"], *body["coalition"]["nodes"]]:
                assert math.isfinite(x["activation"]) and 0.0 <= x["activation"] <= 1.0
        assert all(0.0 <= c.activation <= 1.0 for c in core.coalitions)
    assert numbers_seen == list(range(len(numbers_seen)))
