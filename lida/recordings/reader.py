"""Read recordings back: messages in file (arrival) order, metadata and schemas.

Reading goes record by record rather than through the summary section, because the
files that matter most after a crash are the ones without one: a recorder killed
with SIGKILL leaves complete chunks and no footer, and `tolerate_truncation=True`
yields everything those chunks hold.
"""

from __future__ import annotations

import io
import json
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from typing import BinaryIO

import msgpack
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, McapRecord, Metadata, Schema
from mcap.records import Message as McapMessage
from mcap.stream_reader import CRCValidationError, breakup_chunk

from services.runtime.envelope import DecodeError, Message, decode

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
_FOOTER_LENGTH = 8 + 8 + 4
_TAIL = 1 + 8 + _FOOTER_LENGTH + len(MAGIC)
_HEAD = struct.Struct("<BQ")
PathLike = str | os.PathLike[str]

__all__ = ["Recorded", "TruncatedRecording", "finished", "metadata", "read", "records", "schemas"]


class TruncatedRecording(McapError):
    """A recording without its footer: the writer never finished it."""


@dataclass(frozen=True, slots=True)
class Recorded:
    """One recorded message: its key, the decoded envelope and both MCAP times (ns)."""

    topic: str
    message: Message
    log_time: int
    publish_time: int


def finished(path: PathLike) -> bool:
    """Whether the file ends with a footer and the closing magic (the writer finished it)."""
    with open(path, "rb") as file:
        size = file.seek(0, io.SEEK_END)
        if size < len(MAGIC) + _TAIL:
            return False
        file.seek(size - _TAIL)
        tail = file.read(_TAIL)
    opcode, length = _HEAD.unpack_from(tail)
    return opcode == Opcode.FOOTER and length == _FOOTER_LENGTH and tail.endswith(MAGIC)


def _truncated(path: PathLike, where: str) -> TruncatedRecording:
    return TruncatedRecording(
        f"{path}: {where}: the recording was not finished (recorder killed?). "
        "Pass tolerate_truncation=True to read its complete chunks, or mend it with `mcap recover`."
    )


def _raw_records(file: BinaryIO, path: PathLike, strict: bool) -> Iterator[tuple[int, bytes]]:
    """(opcode, body) of each whole top-level record; stops quietly at a cut unless strict."""
    if file.read(len(MAGIC)) != MAGIC:
        raise McapError(f"{path}: not an MCAP file (bad magic)")
    while True:
        head = file.read(_HEAD.size)
        if len(head) < _HEAD.size:
            if strict:
                raise _truncated(path, "no footer")
            return
        opcode, length = _HEAD.unpack(head)
        body = file.read(length)
        if len(body) < length:
            if strict:
                raise _truncated(path, f"last record cut short ({len(body)} of {length} bytes)")
            return
        yield opcode, body
        if opcode == Opcode.FOOTER:
            return


def _parse(opcode: int, body: bytes, path: PathLike, strict: bool) -> list[McapRecord] | None:
    """The records of interest in one top-level record (a chunk's contents); None: stop."""
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.CHUNK:
        try:
            return list(breakup_chunk(Chunk.read(stream), validate_crc=True))
        except (CRCValidationError, McapError, struct.error) as exc:
            if strict:
                raise McapError(f"{path}: damaged chunk: {exc}") from None
            return None
    readers = {
        Opcode.MESSAGE: lambda: McapMessage.read(stream, len(body)),
        Opcode.SCHEMA: lambda: Schema.read(stream),
        Opcode.CHANNEL: lambda: Channel.read(stream),
        Opcode.METADATA: lambda: Metadata.read(stream),
        Opcode.FOOTER: lambda: Footer.read(stream),
    }
    reader = readers.get(opcode)
    return [reader()] if reader else []


def records(path: PathLike, *, tolerate_truncation: bool = False) -> Iterator[McapRecord]:
    """Schema, Channel, Message, Metadata and Footer records in file order.

    Strict mode checks the footer first, so a truncated file fails before anything is
    yielded rather than halfway through a consumer's work.
    """
    strict = not tolerate_truncation
    if strict and not finished(path):
        raise _truncated(path, "no footer")
    with open(path, "rb") as file:
        for opcode, body in _raw_records(file, path, strict):
            parsed = _parse(opcode, body, path, strict)
            if parsed is None:
                return
            yield from parsed


def decode_message(channel: Channel, data: bytes) -> Message:
    """An envelope from a message record, msgpack as recorded or JSON as exported."""
    if channel.message_encoding == "msgpack":
        return decode(data, channel.topic)
    if channel.message_encoding == "json":
        raw = json.loads(data)
        return decode_json(raw, channel.topic)
    raise DecodeError(f"{channel.topic}: message encoding {channel.message_encoding!r} is not msgpack or json")


def decode_json(raw: object, topic: str) -> Message:
    """An envelope from its JSON form (exported files), through the same shape checks as the wire."""
    return decode(msgpack.packb(raw, use_bin_type=True), topic)


def read(path: PathLike, *, tolerate_truncation: bool = False) -> Iterator[Recorded]:
    """Every message in arrival order, decoded, with `message.key` set to the topic."""
    channels: dict[int, Channel] = {}
    for record in records(path, tolerate_truncation=tolerate_truncation):
        if isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, McapMessage):
            channel = channels[record.channel_id]
            message = decode_message(channel, record.data)
            yield Recorded(channel.topic, message, record.log_time, record.publish_time)


def in_tick_order(path: PathLike) -> list[Message]:
    """Every message sorted by (tick, key, seq): receive order is not tick order across publishers."""
    return sorted((rec.message for rec in read(path)), key=lambda m: (m.tick, m.key, m.seq))


def metadata(path: PathLike) -> dict[str, dict[str, str]]:
    """Every metadata record by name; from the index when finished, else by scanning."""
    if finished(path):
        with open(path, "rb") as file:
            return {m.name: dict(m.metadata) for m in make_reader(file).iter_metadata()}
    found = {}
    for record in records(path, tolerate_truncation=True):
        if isinstance(record, Metadata):
            found[record.name] = dict(record.metadata)
    return found


def schemas(path: PathLike) -> dict[str, bytes]:
    """Schema name -> schema bytes (the composed JSON Schema of that message type)."""
    if finished(path):
        with open(path, "rb") as file:
            summary = make_reader(file).get_summary()
        if summary is not None and summary.schemas:
            return {s.name: s.data for s in summary.schemas.values()}
    found = {}
    for record in records(path, tolerate_truncation=True):
        if isinstance(record, Schema):
            found[record.name] = record.data
    return found
