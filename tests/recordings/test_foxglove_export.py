"""The Foxglove export: opens with the mcap reader, every message fits its declared schema, the scene is the truth's.

Foxglove's well-known messages are protobuf; no protobuf library is installed, so `Protobuf` below
decodes them with the FileDescriptorSet the file declares (the wire format and descriptor.proto's
field numbers), failing on any field, wire type or string the schema does not allow.
"""

from __future__ import annotations

import json
import math
import struct
from collections import Counter
from pathlib import Path
from typing import Any

import jsonschema_rs
import pytest
from mcap.reader import make_reader

from lida.recordings.foxglove import SCENE_TOPIC, TF_TOPIC, is_runtime, primitives, scene_update, to_foxglove
from lida.recordings.reader import read
from lida.recordings.scene import Geom
from recorder.writer import NS_PER_TICK, RecordingWriter
from tests.support.envelopes import payload

# --- protobuf, from the declared descriptors -------------------------------------------------

_VARINT, _I64, _LEN, _I32 = 0, 1, 2, 5
_WIRE = {1: _I64, 2: _I32, 6: _I64, 7: _I32, 15: _I32, 16: _I64, 9: _LEN, 11: _LEN, 12: _LEN}  # else varint
_REPEATED = 3
_MESSAGE, _STRING, _BYTES, _DOUBLE, _FLOAT = 11, 9, 12, 1, 2


def _varint(buf: bytes, at: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = buf[at]
        at += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if not byte & 0x80:
            return value, at


def fields(buf: bytes) -> list[tuple[int, int, Any]]:
    """(number, wire type, raw value) of every field of one message; raises on a malformed buffer."""
    out, at = [], 0
    while at < len(buf):
        key, at = _varint(buf, at)
        number, wire = key >> 3, key & 7
        if wire == _VARINT:
            value, at = _varint(buf, at)
        elif wire == _I64:
            value, at = buf[at : at + 8], at + 8
        elif wire == _I32:
            value, at = buf[at : at + 4], at + 4
        elif wire == _LEN:
            length, at = _varint(buf, at)
            value, at = buf[at : at + length], at + length
        else:
            raise ValueError(f"wire type {wire}")
        if at > len(buf) or number == 0:
            raise ValueError("cut short")
        out.append((number, wire, value))
    return out


class Protobuf:
    """Message types of a FileDescriptorSet: full name -> {number: (name, type, label, type name)}."""

    def __init__(self, descriptor_set: bytes) -> None:
        self.types: dict[str, dict[int, tuple[str, int, int, str]]] = {}
        for number, _, file in fields(descriptor_set):
            assert number == 1
            parts = {n: v for n, _, v in fields(file) if n == 2}
            package = parts.get(2, b"").decode()
            for n, _, message in fields(file):
                if n == 4:
                    self._message(message, f".{package}" if package else "")

    def _message(self, raw: bytes, scope: str) -> None:
        parsed = fields(raw)
        name = f"{scope}.{next(v for n, _, v in parsed if n == 1).decode()}"
        table = self.types.setdefault(name, {})
        for n, _, value in parsed:
            if n == 2:
                f = {k: v for k, _, v in fields(value)}
                table[f[3]] = (f[1].decode(), f[5], f.get(4, 1), f.get(6, b"").decode())
            elif n == 3:
                self._message(value, name)

    def decode(self, type_name: str, buf: bytes) -> dict[str, Any]:
        """The message as a dict (repeated fields as lists); raises AssertionError if it breaks the schema."""
        table = self.types[type_name if type_name.startswith(".") else f".{type_name}"]
        out: dict[str, Any] = {}
        for number, wire, raw in fields(buf):
            assert number in table, f"{type_name}: field {number} is not in the schema"
            name, kind, label, sub = table[number]
            values = self._values(kind, wire, raw, sub, label == _REPEATED, name)
            if label == _REPEATED:
                out.setdefault(name, []).extend(values)
            else:
                out[name] = values[-1]
        return out

    def _values(self, kind: int, wire: int, raw: Any, sub: str, repeated: bool, name: str) -> list[Any]:
        expected = _WIRE.get(kind, _VARINT)
        if repeated and wire == _LEN and expected != _LEN:  # packed scalars
            size = {_I64: 8, _I32: 4}.get(expected)
            if size:
                return [self._scalar(kind, raw[i : i + size]) for i in range(0, len(raw), size)]
            values, at = [], 0
            while at < len(raw):
                value, at = _varint(raw, at)
                values.append(value)
            return values
        assert wire == expected, f"{name}: wire type {wire}, the schema says {expected}"
        if kind == _MESSAGE:
            return [self.decode(sub, raw)]
        if kind == _STRING:
            return [raw.decode("utf-8")]
        return [raw if kind == _BYTES else self._scalar(kind, raw)]

    @staticmethod
    def _scalar(kind: int, raw: Any) -> Any:
        if kind == _DOUBLE:
            return struct.unpack("<d", raw)[0]
        if kind == _FLOAT:
            return struct.unpack("<f", raw)[0]
        return raw if isinstance(raw, int) else int.from_bytes(raw, "little")


# --- reading an export -----------------------------------------------------------------------


def read_export(path: Path) -> tuple[Any, list[tuple[Any, Any, Any]]]:
    """The summary and every (schema, channel, message) in log-time order, through the mcap reader."""
    with open(path, "rb") as file:
        reader = make_reader(file)
        summary = reader.get_summary()
        rows = list(reader.iter_messages(log_time_order=True))
    return summary, rows


def decoded(rows: list[tuple[Any, Any, Any]]) -> list[tuple[str, int, Any]]:
    """(topic, log time, message as a dict) of every row, each checked against its declared schema."""
    validators: dict[int, Any] = {}
    protobufs: dict[int, Protobuf] = {}
    out = []
    for schema, channel, message in rows:
        assert schema is not None, f"{channel.topic}: no schema"
        if channel.message_encoding == "json":
            assert schema.encoding == "jsonschema"
            if schema.id not in validators:
                validators[schema.id] = jsonschema_rs.validator_for(json.loads(schema.data))
            value = json.loads(message.data)
            errors = [e.message for e in validators[schema.id].iter_errors(value)]
            assert not errors, f"{channel.topic} at {message.log_time}: {errors[:3]}"
        else:
            assert (channel.message_encoding, schema.encoding) == ("protobuf", "protobuf"), channel.topic
            if schema.id not in protobufs:
                protobufs[schema.id] = Protobuf(schema.data)
            value = protobufs[schema.id].decode(schema.name, message.data)
        out.append((channel.topic, message.log_time, value))
    return out


def _ns(stamp: dict[str, Any]) -> int:
    return stamp.get("seconds", 0) * 1_000_000_000 + stamp.get("nanos", 0)


def _position(primitive: dict[str, Any]) -> list[float]:
    p = primitive["pose"].get("position", {})
    return [p.get("x", 0.0), p.get("y", 0.0), p.get("z", 0.0)]


# --- without a mind: the geometry ------------------------------------------------------------


def test_a_capsule_is_a_cylinder_with_a_sphere_at_each_end() -> None:
    quarter = (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0)  # z turned onto x
    geom = Geom("link", "arm1", "capsule", (0.03, 0.1, 0.0), (1, 0, 0, 1), (1.0, 2.0, 3.0), quarter)
    assert sorted(primitives(geom)) == ["cylinders", "spheres"]
    update = scene_update([geom], 0)
    schema = type(update).get_schema()
    (entity,) = Protobuf(schema.data).decode(schema.name, update.encode())["entities"]
    assert len(entity["cylinders"]) == 1 and len(entity["spheres"]) == 2
    assert sorted(round(_position(s)[0], 6) for s in entity["spheres"]) == [0.9, 1.1]
    assert [round(v, 6) for v in _position(entity["cylinders"][0])] == [1.0, 2.0, 3.0]


def test_scene_update_decodes_with_the_schema_it_declares() -> None:
    geom = Geom("box", "world", "box", (0.1, 0.2, 0.3), (0.5, 0.5, 0.5, 1.0), (1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0))
    update = scene_update([geom], 1234)
    schema = type(update).get_schema()
    value = Protobuf(schema.data).decode(schema.name, update.encode())
    (entity,) = value["entities"]
    assert entity["id"] == "box" and entity["frame_id"] == "world"
    assert _ns(entity["timestamp"]) == 1234 * NS_PER_TICK
    (cube,) = entity["cubes"]
    assert _position(cube) == [1.0, 2.0, 3.0]
    assert [cube["size"].get(k, 0.0) for k in "xyz"] == pytest.approx([0.2, 0.4, 0.6])


def test_a_recording_without_a_declaration_exports_without_a_scene(mcap_path: Path, tmp_path: Path) -> None:
    truth = {"tips": [[0, 0.01, 0.1], [0, -0.01, 0.1]], "hand": [0, 0, 0.2], "aperture": 0.02, "object": [0.3, 0, 0.04]}
    with RecordingWriter(mcap_path, {"lida.run": {"agent": "a1"}}) as writer:
        writer.write("lida/a1/sim/truth", payload("ground_truth", 0, 7, truth), 10)
        writer.write("lida/a1/sim/clock", payload("clock", 0, 9), 11)
    counts = to_foxglove(mcap_path, tmp_path / "fox.mcap")
    assert counts == {"lida/a1/sim/truth": 1, "lida/a1/sim/clock": 1, "/tf": 1, "/plots/arm": 1}
    rows = decoded(read_export(tmp_path / "fox.mcap")[1])
    assert {(topic, log_time) for topic, log_time, _ in rows} == {
        ("lida/a1/sim/truth", 7 * NS_PER_TICK),
        ("lida/a1/sim/clock", 9 * NS_PER_TICK),
        ("/tf", 7 * NS_PER_TICK),
        ("/plots/arm", 7 * NS_PER_TICK),
    }
    plot = next(value for topic, _, value in rows if topic == "/plots/arm")
    assert plot == {"tick": 7, "aperture": 0.02, "object_z": 0.04, "hand_z": 0.2}


# --- a real recording --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict[str, int]]:
    """A 1500-tick lockstep run of the grip mind, and its Foxglove export."""
    from tests.e2e.conftest import run_mind  # noqa: PLC0415 - only this fixture starts a mind

    folder = tmp_path_factory.mktemp("foxglove")
    run = run_mind(folder, LIDA_STORE=str(folder / "store"))
    assert run.returncode == 0, run.output[-3000:]
    out = folder / "foxglove.mcap"
    counts = to_foxglove(run.recording, out)
    return run.recording, out, counts


@pytest.mark.e2e
def test_every_message_fits_its_schema_and_is_on_the_simulated_clock(exported) -> None:
    recording, out, counts = exported
    summary, rows = read_export(out)
    assert summary is not None and summary.statistics.message_count == len(rows) == sum(counts.values())
    topics = Counter(channel.topic for _, channel, _ in rows)
    recorded = Counter(rec.topic for rec in read(recording) if not is_runtime(rec.topic))
    assert {t: topics[t] for t in recorded} == dict(recorded)  # every recorded message, as JSON
    assert not any(is_runtime(t) for t in topics)  # but the runtime's manifests, watermarks and health
    assert {"/scene", "/tf", "/plots/arm", "/plots/broadcast", "/plots/behavior"} <= set(topics)
    for topic, log_time, value in decoded(rows):
        if topic in recorded or topic.startswith("/plots/"):
            assert log_time == value["tick"] * NS_PER_TICK, topic
        elif topic == SCENE_TOPIC:
            assert {_ns(e["timestamp"]) for e in value["entities"]} == {log_time}
        elif topic == TF_TOPIC:
            assert {_ns(t["timestamp"]) for t in value["transforms"]} == {log_time}


@pytest.mark.e2e
def test_the_scene_puts_the_arm_and_the_object_where_the_truth_has_them(exported) -> None:
    recording, out, _ = exported
    truths = {r.message.tick * NS_PER_TICK: r.message.body for r in read(recording) if r.topic.endswith("/sim/truth")}
    scenes = [(t, v) for topic, t, v in decoded(read_export(out)[1]) if topic == SCENE_TOPIC]
    assert len(scenes) >= 1500 // 20 - 1
    moved = set()
    for log_time, value in scenes:
        truth = truths[log_time]
        entities = {e["id"]: e for e in value["entities"]}
        assert {"object_geom", "palm", "finger_left_pad", "finger_right_pad", "floor"} <= set(entities)
        assert _position(entities["object_geom"]["cubes"][0]) == pytest.approx(truth["object"], abs=2e-3)
        for pad, tip in zip(("finger_left_pad", "finger_right_pad"), truth["tips"], strict=True):
            assert _position(entities[pad]["cubes"][0]) == pytest.approx(tip, abs=3e-3)
        moved.add(tuple(round(v, 3) for v in _position(entities["palm"]["cubes"][0])))
    assert len(moved) > 5  # the arm moves during the grip


@pytest.mark.e2e
def test_plots_carry_the_aperture_and_the_activations(exported) -> None:
    recording, out, _ = exported
    plots = [(topic, v) for topic, _, v in decoded(read_export(out)[1]) if topic.startswith("/plots/")]
    arm = [v for topic, v in plots if topic == "/plots/arm"]
    truths = [r.message.body for r in read(recording) if r.topic.endswith("/sim/truth")]
    assert [v["aperture"] for v in arm] == [t["aperture"] for t in truths]
    assert [v["object_z"] for v in arm] == [t["object"][2] for t in truths]
    broadcasts = [v for topic, v in plots if topic == "/plots/broadcast"]
    assert broadcasts and all(0 <= v["activation"] <= 1 for v in broadcasts)
    assert [v["activation"] for topic, v in plots if topic == "/plots/behavior"]


@pytest.mark.e2e
def test_with_all_the_runtime_channels_come_too(exported, tmp_path) -> None:
    recording = exported[0]
    counts = to_foxglove(recording, tmp_path / "all.mcap", scene=False, runtime=True)
    recorded = Counter(rec.topic for rec in read(recording))
    runtime = {t for t in recorded if is_runtime(t)}
    assert {t.rsplit("/", 1)[-1] for t in runtime} == {"manifest", "watermark", "health"}
    assert {t: counts[t] for t in recorded} == dict(recorded)
