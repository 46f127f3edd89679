"""The behavior network (Maes 1989) as Procedural Memory's second action selection: spreading, selection, choice."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services.procedural import BehaviorNetwork, BehaviorNetworkParams, Module, ProceduralCore, ProceduralParams, Scheme
from services.runtime.declarations import DeclarationError, section
from tests.support.declared import declared

from .harness import schema_errors
from .test_procedural import broadcast, node, run

PHI, GAMMA, DELTA, SPREAD = 0.02, 0.07, 0.05, 0.1  # the defaults, per tick


def network(state=(), activations=None, **kw) -> BehaviorNetwork:
    net = BehaviorNetwork(BehaviorNetworkParams(**kw))
    net.state = frozenset(state)
    net.activation = dict(activations or {})
    return net


def drive(net: BehaviorNetwork, ticks, modules, state_at=lambda t: None, enter=0) -> list[tuple[int, str]]:
    """Step the network; the modules wait from tick `enter` until chosen."""
    pool, chosen = list(modules), []
    for t in ticks:
        choice = net.step(t, pool if t >= enter else [], state_at(t))
        if choice is not None:
            chosen.append((t, choice[0].id))
            pool.remove(choice[0])
    return chosen


def core_with(*schemes: Scheme, selection="behavior_network", **kw) -> ProceduralCore:
    """These schemes with the defaults, or with none given the grip declaration's procedural memory."""
    if not schemes:
        return ProceduralCore(declared("procedural", selection=selection, **kw), 0)
    params = ProceduralParams(schemes=list(schemes), selection=selection, **kw)
    params.check()
    return ProceduralCore(params, 0)


# ----- spreading, by hand ----------------------------------------------------------------
def test_the_state_feeds_true_preconditions_shared_among_the_modules_that_need_them():
    a = Module("a", ("x", "y"))
    b = Module("b", ("x",))
    net = network({"x"}, {"a": 0.0, "b": 0.0}, spread=0.0)
    inc = net.increments([a, b])
    assert inc["a"] == pytest.approx(PHI / 2 / 2)  # x is shared by two modules; a has two preconditions
    assert inc["b"] == pytest.approx(PHI / 2 / 1)


def test_a_goal_pulls_activation_to_the_module_whose_add_list_achieves_it():
    achiever = Module("achiever", ("x",), adds=("g",))
    other = Module("other", ("x",), adds=("h",))
    net = network({"x"}, {"achiever": 0.0, "other": 0.0}, goals=["g"], spread=0.0)
    inc = net.increments([achiever, other])
    assert inc["achiever"] == pytest.approx(PHI / 2 + GAMMA)  # 0.01 + 0.07
    assert inc["other"] == pytest.approx(PHI / 2)
    net.state = frozenset({"x", "g"})  # an achieved goal pulls no more
    assert net.increments([achiever, other])["achiever"] == pytest.approx(PHI / 2)  # g is true: no pull
    # one tick: normalised to the mean pi = 0.2, the achiever ahead
    net = network({"x"}, {"achiever": 0.2, "other": 0.2}, goals=["g"])
    net.spread_once([achiever, other])
    total = 0.2 + 0.08 + 0.2 + 0.01
    assert net.activation["achiever"] == pytest.approx(0.4 * 0.28 / total)
    assert sum(net.activation.values()) / 2 == pytest.approx(0.2)


def test_an_executable_predecessor_gives_its_successor_forward_activation():
    first = Module("first", ("x",), adds=("y",))  # executable when x is true
    then = Module("then", ("y",), adds=("z",))  # needs y, which first achieves
    net = network({"x"}, {"first": 0.5, "then": 0.1})
    inc = net.increments([first, then])
    assert inc["then"] == pytest.approx(SPREAD * 0.5 * (PHI / GAMMA))  # 0.1 x 0.5 x 20/70
    # and then, not executable, passes backward to first, its predecessor: spread x 0.1 / #A(y) / |a(first)|
    assert inc["first"] == pytest.approx(PHI + SPREAD * 0.1)
    # first not executable (x false): no forward activation, then only passes backward
    net.state = frozenset()
    inc = net.increments([first, then])
    assert inc["then"] == 0.0 and inc["first"] == pytest.approx(SPREAD * 0.1)


def test_a_conflicting_delete_list_is_inhibited():
    keeper = Module("keeper", ("x",), adds=("g",))  # needs x, which true
    spoiler = Module("spoiler", ("c",), deletes=("x",))  # would make x false
    net = network({"x", "c"}, {"keeper": 0.5, "spoiler": 0.2})
    inc = net.increments([keeper, spoiler])
    assert inc["spoiler"] == pytest.approx(PHI - SPREAD * 0.5 * (DELTA / GAMMA))  # 0.02 - 0.0357
    assert inc["keeper"] == pytest.approx(PHI)
    # a protected goal in its delete list takes delta as well
    net = network({"x", "c"}, {"keeper": 0.5, "spoiler": 0.2}, protected_goals=["x"], spread=0.0)
    assert net.increments([keeper, spoiler])["spoiler"] == pytest.approx(PHI - DELTA)


def test_of_two_mutual_conflictors_only_the_more_active_inhibits():
    a = Module("a", ("x",), deletes=("y",))
    b = Module("b", ("y",), deletes=("x",))
    net = network({"x", "y"}, {"a": 0.5, "b": 0.2})
    inc = net.increments([a, b])
    assert inc["a"] == pytest.approx(PHI)  # b, weaker, does not inhibit a
    assert inc["b"] == pytest.approx(PHI - SPREAD * 0.5 * DELTA / GAMMA)


def test_activations_stay_at_least_0_and_are_normalised_to_the_mean_pi():
    a, b, c = Module("a", ("x",)), Module("b", ("y",), deletes=("x",)), Module("c", ("z",))
    net = network({"x", "y"}, {"a": 1.0, "b": 0.01, "c": 0.0}, protected_goals=["x"])
    net.spread_once([a, b, c])
    assert net.activation["b"] == 0.0 and net.activation["c"] == 0.0  # b was inhibited below 0, c got nothing
    assert net.activation["a"] == pytest.approx(0.6)  # the whole 3 x pi


# ----- selection -------------------------------------------------------------------------
def test_only_an_executable_module_over_theta_is_selected():
    ready, waiting = Module("ready", ("x",)), Module("waiting", ("x", "y"))
    net = network({"x"}, {"ready": 0.1, "waiting": 0.9})
    assert net.candidates([ready, waiting]) == []  # ready is under theta, waiting not executable
    net.activation["ready"] = 0.46
    assert net.candidates([ready, waiting]) == [ready]


def test_theta_is_lowered_each_tick_nothing_is_selected_and_reset_after_a_selection():
    only = Module("only", ("x",))
    net = BehaviorNetwork(BehaviorNetworkParams())
    assert net.step(0, [only], {"x"}) is None  # alone it sits at pi = 0.2 < 0.45
    assert net.theta == pytest.approx(0.45 * 0.99)
    chosen = [t for t, _ in drive(net, range(1, 200), [only])]
    # 0.45 x 0.99^80 = 0.2014 > 0.2 > 0.45 x 0.99^81 = 0.1994: chosen at the 82nd tick (81 lowerings)
    assert chosen == [81] and net.theta == 0.45
    assert net.activation == {}  # it left the network


def test_theta_rests_while_no_module_waits():
    net = BehaviorNetwork(BehaviorNetworkParams())
    only = Module("only", ("x",))
    assert drive(net, range(500), []) == []  # a long quiet spell
    assert net.theta == 0.45 and net.threshold(1000) == 0.45
    chosen = [t for t, _ in drive(net, range(500, 700), [only], lambda t: {"x"} if t == 500 else None)]
    assert chosen == [581]  # as from the start: a quiet spell does not make the choice instant
    with_floor = BehaviorNetwork(BehaviorNetworkParams(theta_minimum=0.3))
    assert drive(with_floor, range(300), [only], lambda t: {"x"}) == []
    assert with_floor.theta == 0.3


def test_the_network_runs_every_tick_between_steps():
    only = Module("only", ("x",))
    exact = BehaviorNetwork(BehaviorNetworkParams())
    every = drive(exact, range(0, 200), [only], lambda t: {"x"} if t == 0 else None)
    sparse = BehaviorNetwork(BehaviorNetworkParams())
    tens = drive(sparse, range(0, 200, 10), [only], lambda t: {"x"} if t == 0 else None)
    assert every == [(81, "only")] and tens == [(90, "only")]  # rounded up to the next step


def test_the_network_is_deterministic():
    def go():
        core = core_with(
            Scheme("a", ["x"], "a", ["y"]),
            Scheme("b", ["y"], "b", ["g"]),
            Scheme("c", ["x", "z"], "c", deletes=["x"]),
            behavior_network=BehaviorNetworkParams(goals=["g"], protected_goals=["x"]),
            behavior_decay=0.001,
        )
        casts = {0: [broadcast(0, node("x", 0.8), node("y", 0.5), node("z", 0.4))], 50: [broadcast(50, node("x", 1))]}
        return run(core, range(300), lambda t: {"broadcast": casts.get(t, [])})

    assert go() == go() and go()


# ----- through the core --------------------------------------------------------------------
@pytest.mark.parametrize("selection", ["basic", "behavior_network"])
def test_with_the_grip_declaration_the_object_leads_to_grip_and_stop_to_stop(selection):
    core = core_with(selection=selection)
    chosen = run(
        core,
        range(200),
        lambda t: (
            {"broadcast": [broadcast(0, node("grasp_target", 0.9, object="object", size="small"))]} if t == 0 else {}
        ),
    )
    assert [(b["scheme"], b["action"], b["bindings"]) for _, b in chosen] == [
        ("grip", "grip", {"object": "object", "size": "small"})
    ]
    core = core_with(selection=selection)
    chosen = run(core, range(200), lambda t: {"broadcast": [broadcast(0, node("stop", 0.9))]} if t == 0 else {})
    assert [(b["scheme"], b["action"]) for _, b in chosen] == [("stop", "stop")]


def test_with_the_grip_declaration_the_network_chooses_81_ticks_after_the_behavior_arrives():
    core = core_with()
    chosen = run(
        core,
        range(200),
        lambda t: {"broadcast": [broadcast(0, node("grasp_target", 0.9, object="object"))]} if t == 0 else {},
    )
    assert [(t, b["id"], b["activation"]) for t, b in chosen] == [(81, "grip-0", pytest.approx(0.2))]


def test_a_declared_goal_decides_between_behaviors_of_the_same_context():
    schemes = (Scheme("left", ["object"], "left", ["elsewhere"]), Scheme("right", ["object"], "right", ["holding"]))
    for goal, winner in (("holding", "right"), ("elsewhere", "left")):
        core = core_with(*schemes, behavior_network=BehaviorNetworkParams(goals=[goal]))
        chosen = run(core, range(200), lambda t: {"broadcast": [broadcast(0, node("object", 0.9))]} if t == 0 else {})
        assert [b["scheme"] for _, b in chosen][:1] == [winner]
    # without a goal the basic selection and the network alike take the smaller scheme id on a tie
    for selection in ("basic", "behavior_network"):
        core = core_with(*schemes, selection=selection, behavior_decay=0.0)
        chosen = run(core, range(200), lambda t: {"broadcast": [broadcast(0, node("object", 0.9))]} if t == 0 else {})
        assert [b["scheme"] for _, b in chosen][:1] == ["left"]


def test_a_module_not_executable_in_the_current_content_waits():
    core = core_with(behavior_decay=0.0)
    core.step(0, {"broadcast": [broadcast(0, node("grasp_target", 0.9, object="object"))]})
    core.step(1, {"broadcast": [broadcast(1, node("x", 0.9))]})  # the current content no longer has the grasp target
    assert run(core, range(2, 300)) == []
    assert [b.scheme.id for b in core.behaviors] == ["grip"]
    out = core.step(300, {"broadcast": [broadcast(300, node("grasp_target", 0.9, object="object"))]})
    assert out["behavior"][0]["scheme"] == "grip"  # theta fell meanwhile


# ----- declarations --------------------------------------------------------------------------
def test_selection_is_declared_and_an_unknown_one_names_the_key_and_the_choices(tmp_path: Path):
    path = tmp_path / "agent.toml"
    path.write_text(
        '[procedural]\nselection = "behavior_network"\n'
        '[procedural.behavior_network]\ngoals = ["holding"]\nphi = 0.03\n'
        '[[procedural.schemes]]\nid = "grip"\ncontext = ["object"]\naction = "grip"\ndeletes = ["free"]\n'
    )
    params = section(path, "procedural", ProceduralParams)
    assert params.selection == "behavior_network" and params.behavior_network.goals == ["holding"]
    assert params.behavior_network.phi == 0.03 and params.behavior_network.gamma == GAMMA
    assert params.schemes[0].deletes == ["free"]
    (tmp_path / "empty.toml").write_text("")
    assert section(tmp_path / "empty.toml", "procedural", ProceduralParams).selection == "basic"
    path.write_text('[procedural]\nselection = "maes"\n')
    with pytest.raises(DeclarationError, match=r"procedural\.selection: expected one of 'basic', 'behavior_network'"):
        section(path, "procedural", ProceduralParams)
    path.write_text("[procedural.behavior_network]\ngamma = 0\n")
    with pytest.raises(DeclarationError, match=r"procedural\.behavior_network\.gamma"):
        section(path, "procedural", ProceduralParams)
    with pytest.raises(ValueError, match="selection: expected one of 'basic', 'behavior_network', got 'maes'"):
        ProceduralParams(selection="maes").check()  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="behavior_network.theta_minimum"):
        ProceduralParams(behavior_network=BehaviorNetworkParams(theta_minimum=0.5)).check()


# ----- whatever is broadcast ---------------------------------------------------------------
numbers = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.integers(-2, 2)
ids = st.sampled_from(["object", "stop", "holding", "x", "y"])
nodes = st.lists(
    st.fixed_dictionaries({"id": ids, "activation": numbers}, optional={"size": st.text(max_size=2)}), max_size=4
)
script = st.lists(st.tuples(st.integers(0, 60), st.lists(nodes, max_size=2)), max_size=10)
RICH = [
    Scheme("grip", ["object"], "grip", ["holding"], 0.2, {"object": "object.id", "size": "object.size"}),
    Scheme("stop", ["stop"], "stop", [], 0.2, deletes=["holding"]),
    Scheme("lift", ["holding", "x"], "lift", ["y"], 0.1, deletes=["x"]),
    Scheme("drop", ["y"], "drop", ["x"], 0.0, deletes=["holding", "y"]),
]


@settings(max_examples=40, deadline=None)
@given(script, st.sampled_from(["basic", "behavior_network"]), st.booleans())
def test_activations_stay_in_0_1_and_nothing_crashes_whatever_is_broadcast(steps, selection, rich):
    kw = {}
    if rich:
        kw = {"schemes": RICH, "behavior_network": BehaviorNetworkParams(goals=["y", "holding"], protected_goals=["x"])}
    params = ProceduralParams(selection=selection, **kw)
    params.check()
    core = ProceduralCore(params, 0)
    tick = 0
    for gap, contents in steps:
        tick += gap
        out = core.step(tick, {"broadcast": [broadcast(tick, *c) for c in contents]})
        for body in out.get("behavior", []):
            assert schema_errors("behavior", body) is None
            assert math.isfinite(body["activation"]) and 0.0 <= body["activation"] <= 1.0
        assert all(0.0 <= b.activation <= 1.0 for b in core.behaviors)
        assert 0.0 <= core.selector.threshold(tick) <= 1.0
        if selection == "behavior_network":
            assert all(0.0 <= a <= 1.0 for a in core.selector.network.activation.values())
            assert set(core.selector.network.activation) <= {b.id for b in core.behaviors}
