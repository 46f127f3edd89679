"""The Workspace: merging percepts, linear decay and removal, structure building, the conscious contents queue."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services.workspace import StructureBuildingCodelet, WorkspaceCore, WorkspaceParams

from .harness import message, schema_errors


def percept(tick: int, *nodes: tuple, links=()):
    body = {"nodes": [{"id": n[0], "activation": n[1], **(n[2] if len(n) > 2 else {})} for n in nodes]}
    body["links"] = [{"source": s, "sink": k, "activation": a} for s, k, a in links]
    return message("percept", body, tick=tick)


def broadcast(tick: int, *nodes: tuple, number: int = 0):
    coalition = {"codelet": "c", "nodes": [{"id": i, "activation": a} for i, a in nodes], "activation": 0.9}
    return message("broadcast", {"coalition": coalition, "trigger": "individual", "number": number}, tick=tick)


def situation(out) -> dict[str, dict]:
    return {n["id"]: n for n in out["situation"][0]["nodes"]}


def test_a_percept_is_merged_by_max_and_its_attributes_updated():
    core = WorkspaceCore(WorkspaceParams(decay=0.0), 0)
    core.step(0, {"percept": [percept(0, ("object", 0.8, {"size": "small"}))]})
    out = core.step(1, {"percept": [percept(1, ("object", 0.5, {"size": "large"}), ("stop", 0.9))]})
    assert situation(out) == {
        "object": {"id": "object", "activation": 0.8, "size": "large"},
        "stop": {"id": "stop", "activation": 0.9},
    }
    assert schema_errors("situation", out["situation"][0]) is None


def test_decay_is_linear_and_removal_happens_at_the_threshold():
    core = WorkspaceCore(WorkspaceParams(decay=0.25, removal_threshold=0.25), 0)
    core.step(0, {"percept": [percept(0, ("a", 1.0), ("b", 1.0), links=[("a", "b", 1.0)])]})
    assert situation(core.step(1, {}))["a"]["activation"] == 0.75
    out = core.step(2, {})
    assert situation(out)["a"]["activation"] == 0.5 and out["situation"][0]["links"][0]["activation"] == 0.5
    assert core.step(3, {}) == {"situation": [{"nodes": [], "links": []}]}  # 0.25: gone, said once
    assert core.step(4, {}) == {}


def test_decay_does_not_depend_on_the_period():
    coarse, fine = (WorkspaceCore(WorkspaceParams(), 0) for _ in range(2))
    for core in (coarse, fine):
        core.step(0, {"percept": [percept(0, ("a", 1.0))]})
    coarse.step(100, {})
    for tick in range(1, 101):
        fine.step(tick, {})
    assert coarse.nodes["a"]["activation"] == pytest.approx(0.5) == fine.nodes["a"]["activation"]


def test_a_structure_building_codelet_builds_when_all_it_requires_is_there():
    codelet = StructureBuildingCodelet("grasp", ["object", "touching"], "in_hand", 0.5)
    core = WorkspaceCore(WorkspaceParams(decay=0.0, codelets=[codelet]), 0)
    out = core.step(0, {"percept": [percept(0, ("object", 1.0))]})
    assert "in_hand" not in situation(out)
    out = core.step(1, {"percept": [percept(1, ("touching", 0.6))]})
    built = situation(out)["in_hand"]
    assert built["activation"] == pytest.approx(0.5 * 0.8) and built["built_by"] == "grasp"
    links = {(x["source"], x["sink"]) for x in out["situation"][0]["links"]}
    assert links == {("object", "in_hand"), ("touching", "in_hand")}


def test_broadcasts_fill_the_queue_and_refresh_their_content():
    core = WorkspaceCore(WorkspaceParams(decay=0.01, queue_length=2), 0)
    core.step(0, {"percept": [percept(0, ("object", 1.0))]})
    core.step(50, {})
    assert core.nodes["object"]["activation"] == pytest.approx(0.5)
    out = core.step(51, {"broadcast": [broadcast(50, ("object", 0.9), ("expected", 0.7))]})
    assert situation(out)["object"]["activation"] == 0.9 and situation(out)["expected"]["activation"] == 0.7
    for n in range(1, 4):
        core.step(51 + n, {"broadcast": [broadcast(51 + n, ("x", 0.5), number=n)]})
    assert [b["number"] for b in core.queue] == [2, 3]


st_activation = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.integers(-2, 2)
st_nodes = st.lists(
    st.fixed_dictionaries({"id": st.sampled_from("abcde"), "activation": st_activation}, optional={"k": st.text()}),
    max_size=4,
)
st_links = st.lists(
    st.fixed_dictionaries(
        {"source": st.sampled_from("abcde"), "sink": st.sampled_from("abcde"), "activation": st_activation}
    ),
    max_size=3,
)
st_steps = st.lists(
    st.tuples(st.integers(0, 60), st.lists(st.tuples(st_nodes, st_links), max_size=2), st.lists(st_nodes, max_size=2)),
    max_size=10,
)


@settings(max_examples=60, deadline=None)
@given(st_steps)
def test_activations_stay_in_0_1_whatever_arrives(script):
    codelets = [StructureBuildingCodelet("ab", ["a", "b"], "ab"), StructureBuildingCodelet("cd", ["c", "d"], "e")]
    core = WorkspaceCore(WorkspaceParams(queue_length=3, codelets=codelets), 0)
    tick = 0
    for gap, percepts, broadcasts in script:
        tick += gap
        inputs = {
            "percept": [message("percept", {"nodes": n, "links": k}, tick=tick) for n, k in percepts],
            "broadcast": [
                message("broadcast", {"coalition": {"codelet": "c", "nodes": n, "activation": 0.5}, "trigger": "t"})
                for n in broadcasts
            ],
        }
        out = core.step(tick, inputs)
        assert len(core.queue) <= 3
        for body in out.get("situation", []):
            assert schema_errors("situation", body) is None
            for item in body["nodes"] + body["links"]:
                assert math.isfinite(item["activation"]) and 0.0 <= item["activation"] <= 1.0


# ----- structure building from the workspace's buffers ------------------------------------------
def target_codelet(**kw) -> StructureBuildingCodelet:
    kw.setdefault("conscious", ["object"])
    kw.setdefault("unperceived", ["holding"])
    kw.setdefault("attributes", {"object": "object.id", "size": "object.size", "width": "object.width"})
    return StructureBuildingCodelet("target", ["object"], "grasp_target", 1.0, **kw)


def test_a_codelet_reads_the_conscious_contents_queue_and_binds_attributes_into_its_structure():
    core = WorkspaceCore(WorkspaceParams(decay=0.0, codelets=[target_codelet()]), 0)
    seen = percept(0, ("object", 0.8, {"size": "small", "width": 0.025}))
    assert "grasp_target" not in situation(core.step(0, {"percept": [seen]}))  # not yet attended to
    out = core.step(10, {"broadcast": [broadcast(9, ("object", 0.8))]})  # now in the conscious contents queue
    built = situation(out)["grasp_target"]
    assert built == {
        "id": "grasp_target",
        "activation": pytest.approx(0.8),
        "built_by": "target",
        "object": "object",
        "size": "small",
        "width": 0.025,
    }
    assert schema_errors("situation", out["situation"][0]) is None


def test_a_retracting_codelet_takes_its_structure_down_when_what_it_stands_on_goes():
    for retract in (True, False):
        core = WorkspaceCore(WorkspaceParams(decay=0.001, codelets=[target_codelet(retract=retract)]), 0)
        core.step(0, {"percept": [percept(0, ("object", 0.8))], "broadcast": [broadcast(0, ("object", 0.8))]})
        assert "grasp_target" in core.nodes
        out = core.step(10, {"percept": [percept(10, ("object", 0.8), ("holding", 0.9))]})  # perceived held
        assert ("grasp_target" in situation(out)) is not retract  # without retract it is left to decay
        assert all("grasp_target" not in k for k in core.links) or not retract
    core = WorkspaceCore(WorkspaceParams(decay=0.001, codelets=[target_codelet(retract=True)]), 0)
    core.step(
        0, {"percept": [percept(0, ("object", 0.8), ("holding", 0.9))], "broadcast": [broadcast(0, ("object", 1))]}
    )
    assert "grasp_target" not in core.nodes
    core.step(10, {"percept": [percept(10, ("object", 0.8))]})  # the latest percept: nothing held
    assert "grasp_target" in core.nodes and "holding" in core.nodes  # (the CSM still remembers holding)


def test_a_codelet_s_attributes_must_come_from_what_it_requires():
    with pytest.raises(ValueError, match=r'attributes\.size: expected "node_id\.attribute" of a required node'):
        StructureBuildingCodelet("t", ["object"], "g", attributes={"size": "other.size"}).check()
