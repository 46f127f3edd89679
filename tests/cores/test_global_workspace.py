"""The Global Workspace: coalitions, the four triggers, refractory periods, decay, ties, expectation codelets."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services.global_workspace import AttentionCodelet, GlobalWorkspaceCore, GlobalWorkspaceParams

from .harness import message, schema_errors


def situation(tick: int, **nodes: float):
    return message("situation", {"nodes": [{"id": k, "activation": v} for k, v in nodes.items()]}, tick=tick)


def gw(**kw) -> GlobalWorkspaceCore:
    kw.setdefault("codelets", [])
    params = GlobalWorkspaceParams(**kw)
    params.check()
    return GlobalWorkspaceCore(params, 0)


def coalitions(*named: tuple[str, float], **kw) -> tuple[GlobalWorkspaceCore, dict[str, float]]:
    """A workspace with one codelet per (name, activation), each looking for its own node; and that situation.

    The node is at activation 1, so the codelet's coalition has its base-level activation. Codelets are
    refractory for 10000 ticks: each forms one coalition, when its node first appears.
    """
    codelets = [AttentionCodelet(name, [name], base_activation=a, refractory=10000) for name, a in named]
    return gw(codelets=codelets, **kw), {name: 1.0 for name, _ in named}


def show(tick: int, nodes: dict[str, float], *names: str):
    """The inputs showing the named nodes of `nodes` in the situation."""
    return {"situation": [situation(tick, **{n: nodes[n] for n in names})]}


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
    core, nodes = coalitions(("e", 0.5), ("f", 0.5001))
    assert core.step(0, show(0, nodes, "e")) == {}
    out = core.step(1, show(1, nodes, "e", "f"))
    assert out["broadcast"][0]["trigger"] == "aggregate"  # 0.5 + 0.5001 > 0.8: both hold, aggregate comes first
    core, nodes = coalitions(("e", 0.5001))
    out = core.step(0, show(0, nodes, "e"))
    assert out["broadcast"][0]["trigger"] == "individual"


def test_the_aggregate_threshold_binds():
    core, nodes = coalitions(("a", 0.4), ("b", 0.4), ("c", 0.0001), coalition_decay=0.0)
    assert core.step(0, show(0, nodes, "a", "b")) == {}  # 0.8
    out = core.step(1, show(1, nodes, "a", "b", "c"))
    assert out["broadcast"][0]["trigger"] == "aggregate"
    assert out["broadcast"][0]["coalition"]["codelet"] == "a"  # a tie at 0.4: the smaller codelet id


def test_no_new_coalition_fires_on_its_tick_and_not_before():
    core, nodes = coalitions(("e", 0.3))
    broadcasts = run(core, range(0, 200), lambda t: show(t, nodes, "e") if t == 10 else {})
    assert [(t, b["trigger"]) for t, b in broadcasts] == [(60, "no_new_coalition")]
    assert broadcasts[0][1]["coalition"]["activation"] == pytest.approx(0.3 - 50 * 0.002)


def test_no_broadcast_fires_on_its_tick_and_not_before():
    core = gw(codelets=[AttentionCodelet("e", ["e"], base_activation=0.1, refractory=20)])
    broadcasts = run(core, range(0, 101), lambda t: {"situation": [situation(t, e=1.0)]} if t == 0 else {})
    assert [(t, b["trigger"]) for t, b in broadcasts] == [(100, "no_broadcast")]
    assert broadcasts[0][1]["coalition"]["activation"] == pytest.approx(0.1)  # the newest: the others decayed


def test_the_broadcast_refractory_period_holds():
    core, nodes = coalitions(("a", 0.9), ("b", 0.9))
    steps = {0: show(0, nodes, "a"), 1: show(1, nodes, "a", "b")}
    broadcasts = run(core, range(0, 60), lambda t: steps.get(t, {}))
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
    core, nodes = coalitions(
        ("e", 0.3), coalition_decay=0.01, removal_threshold=0.1, delay_no_broadcast=1000, delay_no_new_coalition=1000
    )
    core.step(0, show(0, nodes, "e"))
    core.step(7, {})
    assert core.coalitions[0].activation == pytest.approx(0.23)
    core.step(19, {})
    assert core.coalitions[0].activation == pytest.approx(0.11)
    core.step(21, {})
    assert core.coalitions == []


def test_the_winner_is_the_most_active_and_leaves_the_workspace():
    core, nodes = coalitions(("weak", 0.2), ("strong", 0.7))
    out = core.step(0, show(0, nodes, "weak", "strong"))
    assert out["broadcast"][0]["coalition"]["codelet"] == "strong"
    assert [c.codelet for c in core.coalitions] == ["weak"]


def test_no_coalition_no_broadcast_and_an_empty_situation_is_forgotten():
    core = gw(codelets=[AttentionCodelet("look", ["a"], refractory=0)])
    assert run(core, range(0, 300)) == []
    core.step(300, {"situation": [situation(299, a=1.0)]})
    core.step(301, {"situation": [message("situation", {"nodes": []}, tick=300)]})
    assert core.situation == {}


def grip_codelet(behavior: str = "grip-0", **kw) -> dict:
    """The grip's expectation codelet as action selection sends it."""
    body = {
        "id": "expectation:grip",
        "behavior": behavior,
        "base_activation": 1.0,
        "refractory": 50,
        "threshold": 0.0,
        "points": [
            {"id": "initial", "looks_for": ["at_home"], "absent": ["holding"], "unseen": ["away"]},
            {"id": "holding", "looks_for": ["holding"]},
            {"id": "stuck", "looks_for": ["stuck"], "absent": ["holding"]},
            {"id": "final", "looks_for": ["at_home"], "seen": ["away"]},
        ],
        "ends": ["final", "stuck"],
    }
    assert schema_errors("expectation_codelet", body) is None
    return {**body, **kw}


def codelet_message(tick: int, body: dict):
    return message("expectation_codelet", body, tick=tick)


def points_broadcast(broadcasts) -> list[tuple[int, str, float]]:
    return [
        (t, n["id"], b["coalition"]["activation"])
        for t, b in broadcasts
        if b["coalition"]["codelet"] == "expectation:grip"
        for n in b["coalition"]["nodes"]
    ]


def test_the_expectation_codelet_recognises_its_check_points_in_the_situation_in_order():
    """initial at home, holding, final back home after being away: each broadcast once, as the situation has it."""
    core = gw(delay_no_broadcast=10000, delay_no_new_coalition=10000)
    story = [  # (from tick, situation)
        (0, {"at_home": 0.9}),
        (100, {"away": 0.8}),
        (200, {"away": 0.8, "holding": 0.7}),
        (300, {"at_home": 0.95, "away": 0.3, "holding": 0.9}),
    ]

    def inputs(t):
        now = [nodes for start, nodes in story if start <= t][-1]
        got = {"situation": [situation(t, **now)]}
        if t == 0:
            got["expectation"] = [codelet_message(0, grip_codelet())]
        return got

    broadcasts = run(core, range(0, 400, 10), inputs)
    assert points_broadcast(broadcasts) == [
        (0, "initial", pytest.approx(0.9)),  # activation: base-level 1.0 x the found node's activation
        (200, "holding", pytest.approx(0.7)),
        (300, "final", pytest.approx(0.95)),
    ]
    node = next(b["coalition"]["nodes"][0] for _, b in broadcasts if b["coalition"]["codelet"] == "expectation:grip")
    assert node == {"id": "initial", "activation": pytest.approx(0.9), "behavior": "grip-0"}
    assert "expectation:grip" not in core.expectations  # final is among its ends: the codelet is gone


def test_a_check_point_s_coalition_competes_like_any_and_is_formed_again_until_broadcast():
    looker = AttentionCodelet("attend_object", ["object"], base_activation=1.0, refractory=1000)
    core = gw(codelets=[looker], coalition_decay=0.01, removal_threshold=0.1)
    body = grip_codelet(base_activation=0.5, refractory=20)
    seen = {"situation": [situation(0, object=1.0, stuck=0.9)]}
    out = core.step(0, {**seen, "expectation": [codelet_message(0, body)]})
    assert out["broadcast"][0]["coalition"]["codelet"] == "attend_object"  # 1.0 beats 0.5 x 0.9
    stuck = [c for c in core.coalitions if c.point == "stuck"]
    assert [round(c.activation, 6) for c in stuck] == [0.45]
    broadcasts = run(core, range(10, 200, 10))
    assert points_broadcast(broadcasts)[0][1] == "stuck"  # an end point: the codelet ends with it
    assert core.expectations == {} and not any(c.point for c in core.coalitions)
    core = gw(coalition_decay=0.05, individual_threshold=0.95, aggregate_threshold=5.0, removal_threshold=0.1)
    core.step(0, {"situation": [situation(0, stuck=0.9)], "expectation": [codelet_message(0, body)]})
    ticks = []
    for t in range(10, 100, 10):
        core.step(t, {})
        ticks += [t for c in core.coalitions if c.point == "stuck" and c.arrived == t]
    assert ticks == [20, 40, 60, 80]  # not broadcast (under every threshold): formed again each refractory period


def test_a_fading_node_under_the_codelet_s_threshold_does_not_count_as_there():
    """With a threshold the lingering memory of home is not taken for being home again."""
    core = gw(delay_no_broadcast=10000, delay_no_new_coalition=10000)
    story = [
        (0, {"at_home": 1.0}),
        (50, {"at_home": 0.85, "away": 0.9}),
        (100, {"at_home": 0.6, "away": 0.9}),
        (200, {"at_home": 0.9, "away": 0.85}),
        (300, {"at_home": 0.9, "away": 0.7}),
    ]

    def inputs(t):
        got = {"situation": [situation(t, **[nodes for start, nodes in story if start <= t][-1])]}
        if t == 0:
            got["expectation"] = [
                codelet_message(
                    0,
                    grip_codelet(
                        threshold=0.8,
                        points=[
                            {"id": "initial", "looks_for": ["at_home"], "unseen": ["away"]},
                            {"id": "final", "looks_for": ["at_home"], "absent": ["away"], "seen": ["away"]},
                        ],
                    ),
                )
            ]
        return got

    broadcasts = run(core, range(0, 400, 10), inputs)
    assert [(t, p) for t, p, _ in points_broadcast(broadcasts)] == [(0, "initial"), (300, "final")]


def test_a_newer_expectation_codelet_replaces_the_older_and_its_coalitions():
    core = gw(individual_threshold=0.99, aggregate_threshold=5.0)
    core.step(0, {"situation": [situation(0, holding=0.6)], "expectation": [codelet_message(0, grip_codelet())]})
    assert [(c.point, c.nodes[0]["behavior"]) for c in core.coalitions] == [("holding", "grip-0")]
    core.step(10, {"expectation": [codelet_message(10, grip_codelet("grip-1"))]})
    assert [(c.point, c.nodes[0]["behavior"]) for c in core.coalitions] == [("holding", "grip-1")]


def test_a_malformed_expectation_codelet_is_ignored_and_bad_points_left_out():
    core = gw()
    core.step(0, {"expectation": [codelet_message(0, grip_codelet(base_activation=float("nan")))]})
    assert core.expectations == {}
    bad = grip_codelet(points=[{"id": "p", "looks_for": []}, {"id": "q", "looks_for": ["a"], "seen": [3]}])
    core.step(10, {"expectation": [codelet_message(10, bad)]})
    assert core.expectations["expectation:grip"].points == ()


numbers = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.integers(-2, 2)
nodes = st.lists(st.fixed_dictionaries({"id": st.sampled_from("abcd"), "activation": numbers}), max_size=4)
ids = st.lists(st.sampled_from("abcd"), max_size=3)
points = st.lists(
    st.fixed_dictionaries({"id": st.sampled_from(["p", "q"]), "looks_for": ids}, optional={"absent": ids, "seen": ids}),
    max_size=3,
)
codelet_bodies = st.fixed_dictionaries(
    {
        "id": st.sampled_from(["x", "y"]),
        "behavior": st.just("b"),
        "base_activation": numbers,
        "refractory": st.integers(-1, 30),
        "points": points,
        "ends": st.lists(st.sampled_from(["p", "q"]), max_size=2),
    }
)
script = st.lists(
    st.tuples(st.integers(0, 60), st.lists(nodes, max_size=2), st.lists(codelet_bodies, max_size=2)), max_size=12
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
            "expectation": [message("expectation_codelet", c, tick=tick) for c in expectations],
        }
        for body in core.step(tick, inputs).get("broadcast", []):
            assert schema_errors("broadcast", body) is None
            numbers_seen.append(body["number"])
            for x in [body["coalition"], *body["coalition"]["nodes"]]:
                assert math.isfinite(x["activation"]) and 0.0 <= x["activation"] <= 1.0
        assert all(0.0 <= c.activation <= 1.0 for c in core.coalitions)
    assert numbers_seen == list(range(len(numbers_seen)))
