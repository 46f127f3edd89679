"""Recordings in forms other tools read: JSON-encoded MCAP and one CSV per topic.

The recorder keeps msgpack (the wire bytes, for exact replay); the MCAP CLI and
Foxglove decode JSON against a ``jsonschema`` schema, and spreadsheets or pandas
want flat columns. Both exports keep every time and sequence number as recorded.
"""

from __future__ import annotations

import base64
import csv
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mcap.records import Channel, Metadata, Schema
from mcap.records import Message as McapMessage
from mcap.writer import CompressionType, Writer

from recorder.writer import CHUNK_SIZE, LIBRARY

from .reader import PathLike, decode_message, read, records

ENVELOPE_COLUMNS = ("tick", "seq", "src")


def _json_default(value: object) -> object:
    """Bytes (msgpack bin) become base64 text; JSON has no binary type."""
    if isinstance(value, bytes | bytearray):
        return base64.b64encode(value).decode("ascii")
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def to_json(message_wire: dict[str, Any]) -> bytes:
    """One envelope as compact JSON (floats keep their shortest exact repr)."""
    return json.dumps(message_wire, separators=(",", ":"), default=_json_default).encode()


def to_json_mcap(src: PathLike, dst: PathLike, *, tolerate_truncation: bool = False) -> None:
    """Rewrite a recording with message_encoding "json"; same schemas, channels, times, metadata.

    With `tolerate_truncation` a crashed recording's complete chunks come out as a
    finished, indexed file.
    """
    _rewrite(src, dst, json_encoded=True, tolerate_truncation=tolerate_truncation)


def recover(src: PathLike, dst: PathLike) -> None:
    """Mend a recording cut short (a killed recorder): its complete chunks as a finished msgpack MCAP file.

    The same job as `mcap recover`, for machines without the MCAP CLI.
    """
    _rewrite(src, dst, json_encoded=False, tolerate_truncation=True)


def _rewrite(src: PathLike, dst: PathLike, *, json_encoded: bool, tolerate_truncation: bool) -> None:
    Path(dst).parent.mkdir(parents=True, exist_ok=True)
    with open(dst, "wb") as out:
        writer = Writer(out, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        writer.start(profile="", library=LIBRARY)
        schema_ids: dict[int, int] = {0: 0}
        channels: dict[int, tuple[int, Channel]] = {}
        for record in records(src, tolerate_truncation=tolerate_truncation):
            if isinstance(record, Schema):
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel):
                encoding = "json" if json_encoded else record.message_encoding
                new_id = writer.register_channel(
                    record.topic, encoding, schema_ids.get(record.schema_id, 0), dict(record.metadata)
                )
                channels[record.id] = (new_id, record)
            elif isinstance(record, McapMessage):
                new_id, channel = channels[record.channel_id]
                data = to_json(decode_message(channel, record.data).to_wire()) if json_encoded else record.data
                writer.add_message(new_id, record.log_time, data, record.publish_time, record.sequence)
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
        writer.finish()


def flatten(value: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(column, scalar) pairs: nested keys joined with '.', list items as key.0, key.1 ..."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield from flatten(item, f"{prefix}.{key}" if prefix else str(key))
    elif isinstance(value, list | tuple):
        for index, item in enumerate(value):
            yield from flatten(item, f"{prefix}.{index}" if prefix else str(index))
    else:
        yield prefix, value


def _cell(value: Any) -> Any:
    """A CSV cell: JSON spellings for booleans and null so columns stay typed."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, bytes | bytearray):
        return base64.b64encode(value).decode("ascii")
    return value


def _rows(src: PathLike, tolerate_truncation: bool) -> Iterator[tuple[str, dict[str, Any]]]:
    """(topic, flat row) for every message; the envelope columns come first."""
    for rec in read(src, tolerate_truncation=tolerate_truncation):
        message = rec.message
        row = {"tick": message.tick, "seq": message.seq, "src": message.src}
        row.update(flatten(message.body))
        yield rec.topic, row


def csv_name(topic: str) -> str:
    """A file name for a topic: its key with '/' as '.' (keys never contain '.')."""
    return topic.strip("/").replace("/", ".") + ".csv"


def to_csv(src: PathLike, folder: PathLike, *, tolerate_truncation: bool = False) -> dict[str, Path]:
    """One CSV per topic (columns tick, seq, src, then the flattened body); topic -> file.

    Two passes: the first finds every column a topic ever uses (optional fields,
    lists whose length varies), so each file has one header and no ragged rows.
    """
    columns: dict[str, dict[str, None]] = {}
    for topic, row in _rows(src, tolerate_truncation):
        columns.setdefault(topic, dict.fromkeys(ENVELOPE_COLUMNS)).update(dict.fromkeys(row))
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {topic: folder / csv_name(topic) for topic in columns}
    files = {topic: open(path, "w", newline="") for topic, path in paths.items()}  # noqa: SIM115
    try:
        writers = {topic: csv.DictWriter(files[topic], fieldnames=list(names)) for topic, names in columns.items()}
        for writer in writers.values():
            writer.writeheader()
        for topic, row in _rows(src, tolerate_truncation):
            writers[topic].writerow({name: _cell(value) for name, value in row.items()})
    finally:
        for file in files.values():
            file.close()
    return paths
