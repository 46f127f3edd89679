"""RecordingWriter and the reader: what goes in comes out, with its schemas, times and counts."""

from __future__ import annotations

from pathlib import Path

import msgpack
import pytest
from mcap.reader import make_reader

from lida.recordings.reader import TruncatedRecording, metadata, read, schemas
from recorder.writer import RecordingWriter
from services.runtime.schemas import registry
from tests.support.envelopes import message, payload

CLOCK = "lida/a1/sim/clock"
HEALTH = "lida/a1/sim/health"
WATERMARK = "lida/a1/perception/watermark"


def _write(path: Path, items: list[tuple[str, bytes]], **kwargs: object) -> RecordingWriter:
    with RecordingWriter(path, {"lida.run": {"agent": "a1"}}, **kwargs) as writer:  # type: ignore[arg-type]
        for index, (key, data) in enumerate(items):
            writer.write(key, data, 1_000 + index)
    return writer


def test_round_trip_keeps_messages_keys_and_times(mcap_path: Path) -> None:
    sent = [
        (CLOCK, message("clock", 0, 0)),
        (HEALTH, message("health", 0, 3)),
        (CLOCK, message("clock", 1, 1)),
        (WATERMARK, message("watermark", 0, 7, src="perception")),
    ]
    _write(mcap_path, [(key, payload(m.schema, m.seq, m.tick, m.body, m.src)) for key, m in sent])
    got = list(read(mcap_path))
    assert [(r.topic, r.message) for r in got] == sent
    assert all(r.message.key == r.topic for r in got)
    assert [r.log_time for r in got] == [1_000, 1_001, 1_002, 1_003]
    assert [r.publish_time for r in got] == [m.tick * 1_000_000 for _, m in sent]


def test_one_jsonschema_record_per_type_and_msgpack_channels(mcap_path: Path) -> None:
    _write(
        mcap_path,
        [
            (CLOCK, payload("clock", 0, 0)),
            (HEALTH, payload("health", 0, 1)),
            ("lida/a1/perception/health", payload("health", 0, 2)),
        ],
    )
    with open(mcap_path, "rb") as file:
        summary = make_reader(file).get_summary()
    assert summary is not None
    by_name = {s.name: s for s in summary.schemas.values()}
    assert sorted(by_name) == ["clock", "health"]
    for name, schema in by_name.items():
        assert schema.encoding == "jsonschema"
        assert schema.data == registry()[name].json_bytes()
    topics = {c.topic: c for c in summary.channels.values()}
    assert sorted(topics) == sorted([CLOCK, HEALTH, "lida/a1/perception/health"])
    assert {c.message_encoding for c in topics.values()} == {"msgpack"}
    assert summary.schemas[topics[HEALTH].schema_id].name == "health"
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert schemas(mcap_path) == {name: registry()[name].json_bytes() for name in by_name}


def test_sequence_field_and_publish_time_come_from_the_envelope(mcap_path: Path) -> None:
    _write(mcap_path, [(CLOCK, payload("clock", 4, 250))])
    with open(mcap_path, "rb") as file:
        [(_, _, record)] = list(make_reader(file).iter_messages())
    assert record.sequence == 4
    assert record.publish_time == 250_000_000
    assert record.log_time == 1_000


def test_gaps_are_counted_per_key(mcap_path: Path) -> None:
    items = [(CLOCK, payload("clock", seq, seq)) for seq in (0, 1, 2, 5)]
    items += [(HEALTH, payload("health", seq, seq)) for seq in (0, 1, 1, 0, 2)]  # a repeat; a stray 0
    writer = _write(mcap_path, items)
    assert writer.stats[CLOCK].missing == 2
    assert writer.stats[HEALTH].missing == 0
    assert writer.stats[HEALTH].reordered == 1
    assert (writer.stats[HEALTH].restarts, writer.stats[HEALTH].unconfirmed) == (0, 1)  # 2 went on from the first run
    meta = metadata(mcap_path)
    assert meta["lida.gaps"] == {CLOCK: "2", HEALTH: "0", "total": "2", "complete": "false"}
    counts = meta["lida.counts"]
    assert counts["messages"] == "9"
    assert counts[f"{CLOCK}.messages"] == "4"
    assert counts[f"{CLOCK}.first_tick"] == "0"
    assert counts[f"{CLOCK}.last_tick"] == "5"
    assert counts["reordered"] == "1"
    assert (counts["restarts"], counts["unconfirmed"]) == ("0", "1")
    assert meta["lida.run"] == {"agent": "a1"}


def test_a_full_run_is_complete(mcap_path: Path) -> None:
    _write(mcap_path, [(CLOCK, payload("clock", seq, seq)) for seq in range(5)])
    assert metadata(mcap_path)["lida.gaps"] == {CLOCK: "0", "total": "0", "complete": "true"}


def test_undecodable_payloads_are_counted_not_written(mcap_path: Path) -> None:
    bad = [b"\xc1 not msgpack", msgpack.packb([1, 2]), msgpack.packb({"schema": "clock"})]
    items = [(CLOCK, payload("clock", 0, 0))] + [(CLOCK, data) for data in bad] + [(CLOCK, payload("clock", 1, 1))]
    writer = _write(mcap_path, items)
    assert [r.message.seq for r in read(mcap_path)] == [0, 1]
    assert writer.stats[CLOCK].undecodable == 3
    assert writer.messages == 2
    meta = metadata(mcap_path)
    assert meta["lida.counts"][f"{CLOCK}.undecodable"] == "3"
    assert meta["lida.gaps"]["complete"] == "false"


def test_only_undecodable_key_gets_no_channel(mcap_path: Path) -> None:
    writer = _write(mcap_path, [("lida/a1/x/y", b"junk"), (CLOCK, payload("clock", 0, 0))])
    assert [r.topic for r in read(mcap_path)] == [CLOCK]
    assert metadata(mcap_path)["lida.counts"]["lida/a1/x/y.undecodable"] == "1"
    assert "lida/a1/x/y" not in writer.gaps()


def test_chunks_reach_the_file_when_full_or_old(mcap_path: Path) -> None:
    writer = RecordingWriter(mcap_path, chunk_size=2048, chunk_age_s=0.5)
    for seq in range(200):
        writer.write(CLOCK, payload("clock", seq, seq), 1_000)
    assert 0 < writer.flushed_messages < 200
    size = mcap_path.stat().st_size
    writer.write(CLOCK, payload("clock", 200, 200), 1_000 + 600_000_000)
    assert writer.flushed_messages == 201
    assert mcap_path.stat().st_size > size
    writer.write(CLOCK, payload("clock", 201, 201), 2_000_000_000)
    writer.flush_if_due(2_100_000_000)
    assert writer.flushed_messages == 201
    writer.flush_if_due(2_600_000_000)
    assert writer.flushed_messages == 202
    writer.close()
    assert len(list(read(mcap_path))) == 202


def test_reading_an_unfinished_file_is_a_clear_error(mcap_path: Path) -> None:
    writer = RecordingWriter(mcap_path, chunk_size=1024)
    for seq in range(100):
        writer.write(CLOCK, payload("clock", seq, seq), 1_000 + seq)
    with pytest.raises(TruncatedRecording, match="tolerate_truncation"):
        next(read(mcap_path))
    assert 0 < len(list(read(mcap_path, tolerate_truncation=True))) <= 100
    writer.close()
    assert len(list(read(mcap_path))) == 100


def test_not_an_mcap_file(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    path.write_bytes(b"hello world, this is not MCAP at all" * 3)
    with pytest.raises(Exception, match="not an MCAP file|not finished"):
        list(read(path, tolerate_truncation=True))
