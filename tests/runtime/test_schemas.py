"""The wire contract: every schema composes with the envelope, accepts a valid message and explains a bad one."""

from __future__ import annotations

import copy
import importlib.util
import json

import jsonschema_rs
import pytest

from services.runtime.envelope import Message, decode, encode
from services.runtime.paths import SCHEMAS, WIRING
from services.runtime.schemas import Registry, SchemaError, UnknownSchema, registry
from services.runtime.wiring import RUNTIME_CHANNELS, load

NODE = {"id": "object", "activation": 0.5}
LINK = {"source": "hand", "sink": "object", "activation": 0.25}
COALITION = {"codelet": "expect_touch", "nodes": [NODE], "activation": 0.75}
CODELET = {"id": "expectation:grip", "behavior": "grip-0", "base_activation": 1.0, "refractory": 50, "threshold": 0.8}
POINT = {"id": "holding", "looks_for": ["holding"]}

# A minimal valid body of each message type (required fields only), then one with the optional fields too.
MINIMAL = {
    "clock": {"rate": 1.0},
    "watermark": {"through": -1, "seqs": {}, "final": False},
    "manifest": {"consumed": []},
    "step": {"out": [], "consumed": []},
    "health": {
        "pacing": "lockstep", "tick": -1, "steps": 0, "msgs_in": 0, "msgs_out": 0, "invalid": 0, "dropped": 0,
        "tick_lag": 0,
    },
    "motor_commands": {"commands": []},
    "learning": {"plan": "push", "mode": "random", "beta": 0.5, "cued": False, "choices": [], "updates": []},
    "estimate": {"frame_tick": 10, "plan": "lift", "estimation": "none", "eta": 1.0, "estimate": [0.1, 1.6, 1.4],
                 "hand": [0.26, 0.03], "moves": 0, "stopped": False},
    "priming": {"plans": [], "events": []},
    "behavior": {"id": "b1", "scheme": "grip", "action": "grip", "bindings": {}, "activation": 0.0},
    "broadcast": {"coalition": {"codelet": "c", "nodes": [], "activation": 1.0}, "trigger": "threshold"},
    "expectation_codelet": {**CODELET, "points": [], "ends": []},
    "percept": {"nodes": []},
    "situation": {"nodes": []},
    "features": {"features": {}},
    "dorsal": {"values": {}},
    "sensor_frame": {
        "joints": {}, "aperture": 0.0, "wrist_force": [0.0, 0.0, 0.0], "touch": {}, "beam": -1.0, "ir": {},
    },
    "ground_truth": {"tips": [], "hand": [0.0, 0.0, 0.0], "aperture": 0.0},
}

FULL = {
    "clock": {"rate": 4},
    "watermark": {"through": 99, "seqs": {"out": 3, "echo": -1}, "final": True},
    "manifest": {"consumed": [{"port": "ticks", "key": "lida/a1/tick/out", "seq": 0, "tick": 0}]},
    "step": {
        "out": [{"channel": "out", "schema": "features", "version": 1, "seq": 3, "body": {"features": {"n": 1.0}}}],
        "consumed": [{"tick": 5, "inputs": [{"port": "ticks", "key": "lida/a1/tick/out", "seq": 0, "tick": 0}]}],
        "promise": {"through": 99, "seqs": {"out": 3}, "final": False},
    },
    "health": {**MINIMAL["health"], "pacing": "realtime", "tick": 10, "tick_lag": -2, "wait_ms": 1.5},
    "motor_commands": {"commands": [{"motor": "joint1", "value": 0.1}], "plan": "grip", "module": "descend"},
    "learning": {
        "plan": "push", "mode": "learned", "beta": "dynamic", "cued": True,
        "choices": [{"fsm": "pusher", "state": "1,0,0,0,0", "command": "forward", "explored": False, "out": True}],
        "updates": [{"fsm": "pusher", "state": "1,0,0,0,0", "command": "forward", "next": "1,1,0,0,0", "r": 1.0,
                     "learned": True, "q_before": 0.0, "q_after": 0.5, "expected": 0.0, "beta": 0.5, "error": 1.0}],
    },
    "estimate": {"frame_tick": 10, "plan": "lift", "estimation": "memory", "eta": 1.2, "sensed": [0.1, 1.6, 1.4],
                 "predicted": [0.1, 1.6, 1.4], "estimate": [0.1, 1.6, 1.4], "gain": [0.05, 0.05, 0.05],
                 "hand": [0.26, 0.03], "moves": 12, "stopped": True,
                 "stop": {"moves": 12, "hand": [0.26, 0.03], "seen": 0.029, "error": 0.001,
                          "memory": {"n": 3, "s": 1, "type": 1}}},
    "priming": {
        "plans": [{"plan": "point_ur", "state": "running", "created": 5, "started": 200, "tension": 39.0,
                   "force": 0.0, "power": 39.0, "own": False}],
        "events": [{"event": "started", "plan": "point_ur", "tick": 200, "tension": 39.0, "force": 0.0, "own": False}],
    },
    "behavior": {
        "id": "b1", "scheme": "grip", "action": "grip", "context": ["object_ahead"], "result": ["object_held"],
        "bindings": {"object": "cube", "width": 0.03, "soft": False}, "activation": 1,
    },
    "broadcast": {"coalition": COALITION, "trigger": "threshold", "number": 7},
    "expectation_codelet": {
        **CODELET, "points": [POINT, {"id": "final", "looks_for": ["at_home"], "absent": ["away"], "seen": ["away"],
                                      "unseen": []}], "ends": ["final"],
    },
    "percept": {"nodes": [NODE, {**NODE, "extra": "allowed"}], "links": [LINK]},
    "situation": {"nodes": [NODE], "links": [LINK]},
    "features": {"features": {"n": 1.0, "count": 3}},
    "dorsal": {"values": {"joint1": 0.2, "touching": True}, "frame_tick": 40},
    "sensor_frame": {
        "joints": {"joint1": 0.2, "joint2": 1.9, "joint3": 1.0}, "aperture": 0.05, "wrist_force": [0.0, 0.0, -1.2],
        "touch": {"left": 0.0, "right": 0.3}, "beam": 0.04, "ir": {"ahead": -1.0}, "stimuli": ["stop"],
    },
    "ground_truth": {
        "tips": [[0.1, 0.0, 0.02], [0.1, 0.01, 0.02]], "hand": [0.1, 0.0, 0.1], "aperture": 0.05,
        "object": None, "object_lifted": False, "anything": "else",
    },
}

# One body per type that breaks it, and the path the reason must name.
BAD = {
    "clock": ({"rate": 0}, "body/rate"),
    "watermark": ({"through": -2, "seqs": {}, "final": False}, "body/through"),
    "manifest": ({"consumed": [{"port": "p", "key": "k", "seq": -1, "tick": 0}]}, "body/consumed/0/seq"),
    "step": ({"out": [{"channel": "", "schema": "features", "version": 1, "seq": 0, "body": {}}], "consumed": []},
             "body/out/0/channel"),
    "health": ({**MINIMAL["health"], "pacing": "sometimes"}, "body/pacing"),
    "motor_commands": ({"commands": [{"motor": "joint1", "value": "fast"}]}, "body/commands/0/value"),
    "learning": ({"plan": "push", "mode": "greedy", "beta": 0.5, "cued": False, "choices": [], "updates": []},
                 "body/mode"),
    "estimate": ({"frame_tick": 10, "plan": "lift", "estimation": "ekf", "eta": 1.0, "estimate": [0.1, 1.6, 1.4],
                  "hand": [0.26, 0.03], "moves": 0, "stopped": False}, "body/estimation"),
    "priming": ({"plans": [], "events": [{"event": "aimed", "plan": "point_ur", "tick": 3}]}, "body/events/0/event"),
    "behavior": ({**MINIMAL["behavior"], "activation": 1.5}, "body/activation"),
    "broadcast": ({"coalition": {"codelet": "c", "nodes": [{"id": "n"}], "activation": 1}, "trigger": "t"},
                  "body/coalition/nodes/0"),
    "expectation_codelet": ({**CODELET, "points": [{"id": "p", "looks_for": []}], "ends": []},
                            "body/points/0/looks_for"),
    "percept": ({"nodes": [{"id": 3, "activation": 0.5}]}, "body/nodes/0/id"),
    "situation": ({"nodes": [], "links": [{"source": "a", "sink": "b"}]}, "body/links/0"),
    "features": ({"features": {"n": "one"}}, "body/features/n"),
    "dorsal": ({"values": {"x": "text"}}, "body/values/x"),
    "sensor_frame": ({**MINIMAL["sensor_frame"], "wrist_force": [0.0, 0.0]}, "body/wrist_force"),
    "ground_truth": ({**MINIMAL["ground_truth"], "hand": [0.0, 0.0, "z"]}, "body/hand/2"),
}


def message(schema: str, body: dict, version: int | None = None, src: str = "test", seq: int = 0, tick: int = 0):
    version = registry()[schema].version if version is None else version
    return Message(schema, version, src, seq, tick, body)


def test_every_file_composes():
    files = sorted(p.stem for p in SCHEMAS.glob("*.json") if p.stem != "envelope")
    schemas, again = Registry(), Registry()
    assert schemas.names() == files
    for name in files:
        schema = schemas[name]
        assert schema.name == name
        assert schema.version == json.loads((SCHEMAS / f"{name}.json").read_text())["x-version"]
        assert schema.document["$id"] == f"lida:{name}/v{schema.version}"
        assert schema.document["properties"]["schema"] == {"const": name}
        jsonschema_rs.validator_for(schema.document)  # raises on a document that is no valid schema
        assert json.loads(schema.json_bytes()) == schema.document
        assert schema.json_bytes() == again[name].json_bytes()  # stable bytes for recordings


def test_the_test_covers_every_type():
    assert set(MINIMAL) == set(FULL) == set(BAD) == set(registry().names())


@pytest.mark.parametrize("name", sorted(MINIMAL))
def test_a_minimal_message_validates(name):
    assert registry()[name].errors(message(name, MINIMAL[name])) is None


@pytest.mark.parametrize("name", sorted(FULL))
def test_a_full_message_validates_after_the_codec(name):
    sent = message(name, copy.deepcopy(FULL[name]), seq=5, tick=1234)
    assert registry()[name].errors(decode(encode(sent))) is None


@pytest.mark.parametrize("name", sorted(MINIMAL))
def test_a_wrong_version_gives_a_reason(name):
    schema = registry()[name]
    reason = schema.errors(message(name, MINIMAL[name], version=schema.version + 1))
    assert reason == f"schema {name} v{schema.version + 1}, expected {name} v{schema.version}"


@pytest.mark.parametrize("name", sorted(MINIMAL))
def test_a_wrong_schema_name_gives_a_reason(name):
    other = "features" if name != "features" else "dorsal"
    reason = registry()[name].errors(message(other, MINIMAL[name], version=1))
    assert reason.startswith(f"schema {other} v1, expected {name} v")


@pytest.mark.parametrize("name", sorted(BAD))
def test_a_bad_body_gives_a_reason_naming_the_path(name):
    body, path = BAD[name]
    reason = registry()[name].errors(message(name, body))
    assert isinstance(reason, str)
    assert reason.startswith(f"{path}: "), reason
    assert len(reason) <= 300


@pytest.mark.parametrize("name", sorted(MINIMAL))
def test_a_missing_required_field_gives_a_reason(name):
    reason = registry()[name].errors(message(name, {}))
    assert reason.startswith("body: ") and "is a required property" in reason, reason


@pytest.mark.parametrize("name", sorted(MINIMAL))
def test_an_extra_field_is_rejected_unless_the_schema_allows_it(name):
    reason = registry()[name].errors(message(name, {**MINIMAL[name], "surprise": 1}))
    if name == "ground_truth":
        assert reason is None
    else:
        assert reason is not None and "surprise" in reason


@pytest.mark.parametrize(
    ("name", "field"),
    [("health", "steps"), ("watermark", "through"), ("manifest", None), ("watermark", "final")],
)
def test_bool_is_not_an_integer_and_int_is_not_a_bool(name, field):
    if field is None:
        body = {"consumed": [{"port": "p", "key": "k", "seq": True, "tick": 0}]}
    else:
        body = {**MINIMAL[name], field: True if field != "final" else 1}
    assert registry()[name].errors(message(name, body)) is not None


@pytest.mark.parametrize(("field", "value"), [("src", ""), ("seq", -1), ("tick", -1)])
def test_envelope_constraints_apply(field, value):
    reason = registry()["clock"].errors(message("clock", {"rate": 1.0}, **{field: value}))
    assert reason is not None and reason.startswith(f"{field}: "), reason


def test_every_schema_is_used_by_the_mind_or_the_runtime():
    mind = load(WIRING)
    used = {schema for module in mind.modules.values() for schema in module.publishes.values()}
    runtime = {*RUNTIME_CHANNELS.values(), "clock"}
    assert runtime == {"step", "watermark", "manifest", "health", "clock"}
    assert set(registry().names()) == used | runtime
    assert not used & runtime


def test_unknown_schema_names_the_known_ones():
    with pytest.raises(UnknownSchema, match=r"no schema named 'nope'; known: behavior, broadcast, "):
        registry()["nope"]
    assert "nope" not in registry()


def _folder(tmp_path, name: str, body: str):
    (tmp_path / "envelope.json").write_text((SCHEMAS / "envelope.json").read_text())
    (tmp_path / f"{name}.json").write_text(body)
    return tmp_path


def test_a_schema_without_an_integer_version_does_not_compose(tmp_path):
    with pytest.raises(SchemaError, match=r"schemas/thing.json: x-version must be an integer"):
        Registry(_folder(tmp_path, "thing", json.dumps({"type": "object", "x-version": "1"})))


def test_a_schema_that_is_not_json_names_its_file(tmp_path):
    with pytest.raises(SchemaError, match=r"thing.json: not JSON"):
        Registry(_folder(tmp_path, "thing", "{"))


def test_an_invalid_json_schema_does_not_compose(tmp_path):
    with pytest.raises(SchemaError):
        Registry(_folder(tmp_path, "thing", json.dumps({"type": "objekt", "x-version": 1})))


def _sim_core():
    pytest.importorskip("mujoco")
    if importlib.util.find_spec("sim.core") is None:
        pytest.skip("sim.core does not exist yet")
    from sim.core import SimCore

    return SimCore


def test_the_simulators_sensor_frames_fit_their_schema():
    core = _sim_core()(None, 0)
    body = core.step(0, {})["sensors"][0]
    assert registry()["sensor_frame"].errors(message("sensor_frame", body)) is None


def test_the_simulators_ground_truth_fits_its_schema():
    core = _sim_core()(None, 0)
    body = core.step(0, {})["truth"][0]
    assert registry()["ground_truth"].errors(message("ground_truth", body)) is None


def test_errors_explains_a_deeply_nested_body_rather_than_raising():
    value = 1.0
    for _ in range(1000):  # msgpack decodes up to 1024 levels, so this can arrive off the wire
        value = [value]
    reason = registry()["features"].errors(message("features", {"features": {"n": value}}))
    assert isinstance(reason, str) and ("cannot validate" in reason or reason.startswith("body/features/n"))


@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_numbers_are_invalid_and_named(value):
    body = {**MINIMAL["sensor_frame"], "aperture": value}
    assert registry()["sensor_frame"].errors(message("sensor_frame", body)) == "body/aperture: not a finite number"


def test_a_body_with_a_non_string_key_is_invalid_not_a_crash():
    body = {**MINIMAL["features"], "features": {1: 2.0}}
    assert "cannot validate" in registry()["features"].errors(message("features", body))
