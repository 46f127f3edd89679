"""Exports: JSON-encoded MCAP that generic tools decode, and one flat CSV per topic."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from mcap.reader import make_reader

from lida.recordings.export import csv_name, flatten, to_csv, to_json_mcap
from lida.recordings.reader import metadata, read
from recorder.writer import RecordingWriter
from services.runtime.schemas import registry
from tests.support.envelopes import message, payload

CLOCK = "lida/a1/sim/clock"
WATERMARK = "lida/a1/perception/watermark"
MANIFEST = "lida/a1/perception/manifest"


def _recording(path: Path) -> None:
    with RecordingWriter(path, {"lida.run": {"agent": "a1"}}) as writer:
        writer.write(CLOCK, payload("clock", 0, 0), 10)
        writer.write(WATERMARK, payload("watermark", 0, 7), 11)
        writer.write(CLOCK, payload("clock", 1, 1), 12)
        writer.write(MANIFEST, payload("manifest", 0, 8), 13)
        consumed = [{"port": "a", "key": "k", "seq": 1, "tick": 2}, {"port": "b", "key": "k", "seq": 2, "tick": 3}]
        body = {"consumed": consumed}
        writer.write(MANIFEST, payload("manifest", 1, 9, body), 14)


def test_json_mcap_is_readable_by_mcap_and_json(mcap_path: Path, tmp_path: Path) -> None:
    _recording(mcap_path)
    out = tmp_path / "json" / "run.json.mcap"
    to_json_mcap(mcap_path, out)
    with open(out, "rb") as file:
        reader = make_reader(file)
        summary = reader.get_summary()
        rows = [(c.topic, m, json.loads(m.data)) for _, c, m in reader.iter_messages(log_time_order=False)]
    assert summary is not None
    assert {c.message_encoding for c in summary.channels.values()} == {"json"}
    assert {s.name: (s.encoding, s.data) for s in summary.schemas.values()} == {
        name: ("jsonschema", registry()[name].json_bytes()) for name in ("clock", "watermark", "manifest")
    }
    original = list(read(mcap_path))
    assert [topic for topic, _, _ in rows] == [r.topic for r in original]
    assert [m.log_time for _, m, _ in rows] == [r.log_time for r in original]
    assert [m.publish_time for _, m, _ in rows] == [r.publish_time for r in original]
    assert [m.sequence for _, m, _ in rows] == [r.message.seq for r in original]
    assert [doc for _, _, doc in rows] == [r.message.to_wire() for r in original]
    for _, _, doc in rows:
        assert registry()[doc["schema"]].validator.is_valid(doc)
    assert [r.message for r in read(out)] == [r.message for r in original]
    assert metadata(out) == metadata(mcap_path)


def test_csv_has_envelope_columns_then_the_flat_body(mcap_path: Path, tmp_path: Path) -> None:
    _recording(mcap_path)
    files = to_csv(mcap_path, tmp_path / "csv")
    assert sorted(files) == sorted([CLOCK, WATERMARK, MANIFEST])
    assert files[CLOCK].name == "lida.a1.sim.clock.csv"
    with open(files[WATERMARK], newline="") as file:
        rows = list(csv.DictReader(file))
    assert list(rows[0]) == ["tick", "seq", "src", "through", "seqs.sensors", "seqs.truth", "final"]
    assert rows[0] == {
        "tick": "7",
        "seq": "0",
        "src": "sim",
        "through": "7",
        "seqs.sensors": "3",
        "seqs.truth": "2",
        "final": "false",
    }
    with open(files[MANIFEST], newline="") as file:
        reader = csv.DictReader(file)
        manifest = list(reader)
    fields = ["consumed.0.port", "consumed.0.key", "consumed.0.seq", "consumed.0.tick"]
    assert reader.fieldnames == ["tick", "seq", "src", *fields, *[f.replace(".0.", ".1.") for f in fields]]
    assert manifest[0]["consumed.1.port"] == ""
    assert manifest[1]["consumed.1.port"] == "b"
    with open(files[CLOCK], newline="") as file:
        assert [row["rate"] for row in csv.DictReader(file)] == ["1.0", "1.0"]


def test_flatten_joins_keys_and_numbers_list_items() -> None:
    body = message("watermark", 0, 0).body | {"deep": {"a": [1, {"b": 2}]}}
    assert dict(flatten(body)) == {
        "through": 7,
        "seqs.sensors": 3,
        "seqs.truth": 2,
        "final": False,
        "deep.a.0": 1,
        "deep.a.1.b": 2,
    }
    assert csv_name("lida/a1/sim/clock") == "lida.a1.sim.clock.csv"
