"""Write the mind's traffic into one MCAP file, one channel per key.

Payloads are stored as received (msgpack envelopes) so a replay feeds modules the
very bytes they saw live; a step message (protocol 2: a module step's outputs, consumed
lists and promise in one message) is stored as the per-channel messages it carries
(`services.runtime.step.Expander`: each output on its channel's key, with the seq and body
it was sent with, manifests and watermarks on theirs), so a recording reads the same
whichever protocol made it. Each key is one channel; each message type is one
``jsonschema`` schema record (the registry's composed schema), so generic MCAP tools
know the shape of every message. Chunks are zstd-compressed and reach the operating
system as soon as they are complete: a recorder killed with SIGKILL loses at most the
chunk in progress (about 0.5 s or 256 KiB), and the rest can be read or recovered.
"""

from __future__ import annotations

import logging
import os
import struct
import time
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

from mcap import __version__ as _MCAP_VERSION
from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import CompressionType, Writer
from msgpack import unpackb

from services.runtime.envelope import ENVELOPE_FIELDS, DecodeError, decode, encode
from services.runtime.schemas import Registry, registry
from services.runtime.step import STEP, Expander

from .stats import KeyStats, tick_text

log = logging.getLogger(__name__)

CHUNK_SIZE = 256 * 1024
CHUNK_AGE_S = 0.5
NS_PER_TICK = 1_000_000
MESSAGE_ENCODING = "msgpack"
SCHEMA_ENCODING = "jsonschema"
LIBRARY = "lida-recorder"
_UINT32 = 2**32
_ENVELOPE_KEYS = frozenset(ENVELOPE_FIELDS)


class _FlushingFile:
    """A file whose every write goes straight to the OS.

    The MCAP writer keeps the chunk in progress in memory and writes only complete
    records (a chunk and its indexes, metadata, the summary), so flushing each write
    costs a few syscalls per chunk and means no complete chunk ever waits in a
    user-space buffer that SIGKILL would throw away.
    """

    def __init__(self, path: Path) -> None:
        self._file: BinaryIO = open(path, "wb")  # noqa: SIM115 - closed by close()
        self.written = 0

    def write(self, data: bytes) -> int:
        count = self._file.write(data)
        self._file.flush()
        self.written += count
        return count

    def tell(self) -> int:
        return self._file.tell()

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        """Flush, fsync (a finished recording should survive a power cut too) and close."""
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()


#: mcap versions whose Writer internals _McapWriter.add_message repeats (checked byte for byte by a test).
_FAST_MCAP_VERSIONS = frozenset({"1.6.0"})
#: A Message record's opcode, length, channel id, sequence, log time and publish time (data follows).
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_OPCODE = int(Opcode.MESSAGE)


class _MessageIndex(MessageIndex):
    """A chunk's index of one channel, written with one struct.pack (the library packs each entry twice)."""

    def write(self, stream: Any) -> None:
        count = len(self.records)
        entries = [value for entry in self.records for value in entry]
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write(struct.pack(f"<HI{2 * count}Q", self.channel_id, 16 * count, *entries))
        stream.finish_record()


class _McapWriter(Writer):
    """mcap's Writer with a cheaper add_message that writes the same bytes.

    The library builds a Message record object and writes it field by field
    (a struct.pack, and a seek back for the length, per field): about 17 us a
    message here, most of the recorder's time.  This one packs the record's
    head in one call, keeps the same statistics, chunk times and message
    index as the library does, and writes each chunk's message indexes in one
    call per channel.  It is used only with the mcap versions it was
    checked against; with any other the library's own add_message runs.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.fast = _MCAP_VERSION in _FAST_MCAP_VERSIONS and kwargs.get("use_chunking", True)
        if self.fast:
            self._statistics = self._Writer__statistics  # type: ignore[attr-defined]
            self._chunk = self._Writer__chunk_builder  # type: ignore[attr-defined]
            self._chunk_limit: int = self._Writer__chunk_size  # type: ignore[attr-defined]
            self._finalize_chunk = self._Writer__finalize_chunk  # type: ignore[attr-defined]

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0) -> None:
        """Add one message to the chunk in progress (as Writer.add_message does)."""
        if not self.fast:
            super().add_message(channel_id, log_time, data, publish_time, sequence)
            return
        # Packed first: a value out of range raises before anything changed.
        head = _MESSAGE_HEAD.pack(_MESSAGE_OPCODE, 22 + len(data), channel_id, sequence, log_time, publish_time)
        stats = self._statistics
        if stats.message_count == 0 or log_time < stats.message_start_time:
            stats.message_start_time = log_time
        if log_time > stats.message_end_time:
            stats.message_end_time = log_time
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        chunk = self._chunk
        if chunk.num_messages == 0 or log_time < chunk.message_start_time:
            chunk.message_start_time = log_time
        if log_time > chunk.message_end_time:
            chunk.message_end_time = log_time
        index = chunk.message_indices.get(channel_id)
        if index is None:
            index = chunk.message_indices[channel_id] = _MessageIndex(channel_id=channel_id, records=[])
        buffer = chunk.record_writer._buffer
        index.records.append((log_time, buffer.tell()))
        chunk.num_messages += 1
        buffer.write(head)
        buffer.write(data)
        if buffer.tell() > self._chunk_limit:
            self._finalize_chunk()


class RecordingWriter:
    """One recording: feed it (key, payload, receive time); close writes the summary.

    `metadata` (name -> string map) is written at once, so even a file cut short by
    SIGKILL says which run it belongs to; the counts ("lida.counts") and the gap
    report ("lida.gaps") are written by close(), when they are known.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        metadata: dict[str, dict[str, str]] | None = None,
        *,
        chunk_size: int = CHUNK_SIZE,
        chunk_age_s: float = CHUNK_AGE_S,
        schemas: Registry | None = None,
    ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._schemas = schemas or registry()
        self._chunk_age_ns = int(chunk_age_s * 1e9)
        self._file = _FlushingFile(self.path)
        self._mcap = _McapWriter(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)  # type: ignore[arg-type]
        self._mcap.start(profile="", library=LIBRARY)
        self._schema_ids: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.stats: dict[str, KeyStats] = {}
        self.messages = 0
        self.flushed_messages = 0
        self.dropped = 0
        self._chunk_started: int | None = None
        self._closed = False
        self._expander: Expander | None = None
        for name, data in (metadata or {}).items():
            self._mcap.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def write(self, key: str, payload: bytes, log_time_ns: int) -> bool:
        """Record one payload; False (and counted) if it is not an envelope we can store."""
        if self._closed:
            raise ValueError(f"{self.path}: the recording is closed")
        stats = self.stats.get(key)
        if stats is None:
            stats = self.stats[key] = KeyStats()
        envelope = self._envelope(key, payload, stats)
        if envelope is None:
            stats.undecodable += 1
            return False
        schema, seq, tick = envelope
        if schema == STEP and key.endswith(f"/{STEP}") and self._write_step(key, payload, log_time_ns, stats):
            return True
        self._store(key, payload, log_time_ns, stats, schema, seq, tick)
        return True

    def _store(self, key: str, payload: bytes, log_time_ns: int, stats: KeyStats, schema: str, seq: int,
               tick: int) -> None:
        """Write one storable envelope on its key's channel and count it."""
        channel_id = self._channels.get(key) or self._open_channel(key, schema, stats)
        if schema != stats.schema:
            stats.mismatched += 1
        before = self._file.written
        self._mcap.add_message(
            channel_id,
            log_time=log_time_ns,
            data=payload,
            publish_time=tick * NS_PER_TICK,
            sequence=seq % _UINT32,
        )
        stats.observe(seq, tick)
        self.messages += 1
        if self._file.written != before:
            self._chunk_done()
        elif self._chunk_started is None:
            self._chunk_started = log_time_ns
        elif log_time_ns - self._chunk_started >= self._chunk_age_ns:
            self.flush()

    def _write_step(self, key: str, payload: bytes, log_time_ns: int, stats: KeyStats) -> bool:
        """Store a step message as the messages it carries; False if it does not fit the step schema.

        The step key itself gets no channel: its seqs are counted (a lost step message is a gap there,
        and in its data channels' seqs; a process started again shows as a restart there and on its data
        channels). The manifests and watermarks it carries are numbered on, across incarnations: a forged
        seq 0 must not make them look restarted.
        """
        message = decode(payload, key)
        if self._schemas[STEP].errors(message) is not None:
            return False  # stored as it came, on its own key
        if self._expander is None:
            self._expander = Expander(key.rsplit("/", 2)[0])
        stats.schema = STEP
        stats.observe(message.seq, message.tick)
        versions = self._schemas["manifest"].version, self._schemas["watermark"].version
        for carried in self._expander.expand(message, *versions):
            key_stats = self.stats.get(carried.key) or self.stats.setdefault(carried.key, KeyStats())
            self._store(carried.key, encode(carried), log_time_ns, key_stats, carried.schema, carried.seq, carried.tick)
        return True

    def flush_if_due(self, now_ns: int | None = None) -> None:
        """Write the chunk in progress if it is older than the chunk age (call when idle)."""
        now_ns = time.time_ns() if now_ns is None else now_ns
        if self._chunk_started is not None and now_ns - self._chunk_started >= self._chunk_age_ns:
            self.flush()

    def flush(self) -> None:
        """Write the chunk in progress now (smaller chunks compress less well)."""
        if not self._closed:
            self._mcap.flush()
            self._chunk_done()

    def add_dropped(self, count: int) -> None:
        """Count payloads lost before they reached the writer (a full receive queue)."""
        self.dropped += count

    @property
    def missing(self) -> int:
        """Messages known to be missing, over all keys."""
        return sum(s.missing for s in self.stats.values())

    @property
    def complete(self) -> bool:
        """True when nothing is known to be lost: no seq gaps, drops or undecodable payloads."""
        undecodable = sum(s.undecodable for s in self.stats.values())
        return self.missing == 0 and self.dropped == 0 and undecodable == 0

    def close(self) -> None:
        """Write the gap report and counts, then the summary and footer (idempotent)."""
        if self._closed:
            return
        self._mcap.flush()
        self._mcap.add_metadata("lida.gaps", self.gaps())
        self._mcap.add_metadata("lida.counts", self.counts())
        self._mcap.finish()
        self._file.close()
        self._closed = True
        self.flushed_messages = self.messages

    def gaps(self) -> dict[str, str]:
        """Missing messages per key, their total and whether the recording is complete."""
        report = {key: str(s.missing) for key, s in self.stats.items() if s.messages}
        report["total"] = str(self.missing)
        report["complete"] = "true" if self.complete else "false"
        return report

    def counts(self) -> dict[str, str]:
        """Totals, then per key: messages, reordered, restarts, undecodable, mismatched, tick range."""
        counts = {
            "messages": str(self.messages),
            "channels": str(len(self._channels)),
            "reordered": str(sum(s.reordered for s in self.stats.values())),
            "restarts": str(sum(s.restarts for s in self.stats.values())),
            "unconfirmed": str(sum(s.unconfirmed for s in self.stats.values())),
            "undecodable": str(sum(s.undecodable for s in self.stats.values())),
            "dropped": str(self.dropped),
        }
        for key, s in self.stats.items():
            counts[f"{key}.messages"] = str(s.messages)
            counts[f"{key}.reordered"] = str(s.reordered)
            counts[f"{key}.restarts"] = str(s.restarts)
            counts[f"{key}.unconfirmed"] = str(s.unconfirmed)
            counts[f"{key}.undecodable"] = str(s.undecodable)
            counts[f"{key}.mismatched"] = str(s.mismatched)
            counts[f"{key}.first_tick"] = tick_text(s.first_tick)
            counts[f"{key}.last_tick"] = tick_text(s.last_tick)
        return counts

    def _envelope(self, key: str, payload: bytes, stats: KeyStats) -> tuple[str, int, int] | None:
        """(schema, seq, tick) of a storable envelope, or None (logged once per key).

        Storable means what ``envelope.decode`` accepts, with a tick and seq >= 0
        (MCAP times are unsigned).  The payload is unpacked once, as decode does,
        and the envelope's shape checked in place; only a payload that fails that
        check goes through decode itself, which then decides and gives the reason.
        """
        try:
            raw = unpackb(payload, raw=False, strict_map_key=True)
        except Exception:  # msgpack raises several unrelated types; decode names it below
            raw = None
        if (
            type(raw) is dict
            and raw.keys() == _ENVELOPE_KEYS
            and type(schema := raw["schema"]) is str
            and type(raw["version"]) is int
            and type(raw["src"]) is str
            and type(seq := raw["seq"]) is int
            and type(tick := raw["tick"]) is int
            and type(raw["body"]) is dict
        ):
            if tick >= 0 and seq >= 0:
                return schema, seq, tick
            reason = f"negative tick {tick} or seq {seq}"
        else:
            try:
                message = decode(payload, key)
            except DecodeError as exc:
                reason = str(exc)
            else:
                if message.tick >= 0 and message.seq >= 0:
                    return message.schema, message.seq, message.tick
                reason = f"negative tick {message.tick} or seq {message.seq}"
        if not stats.undecodable:
            log.warning("%s: payload not recorded: %s", key, reason)
        return None

    def _open_channel(self, key: str, schema: str, stats: KeyStats) -> int:
        """A key's channel, typed by the schema of its first message."""
        stats.schema = schema
        schema_id = self._schema_id(schema)
        channel_id = self._mcap.register_channel(key, MESSAGE_ENCODING, schema_id)
        self._channels[key] = channel_id
        return channel_id

    def _schema_id(self, name: str) -> int:
        """The schema record of a message type, written once; 0 (none) if the type is unknown."""
        if name not in self._schema_ids:
            if name in self._schemas:
                data = self._schemas[name].json_bytes()
                self._schema_ids[name] = self._mcap.register_schema(name, SCHEMA_ENCODING, data)
            else:
                log.warning("message type %r has no schema; its channels are recorded without one", name)
                self._schema_ids[name] = 0
        return self._schema_ids[name]

    def _chunk_done(self) -> None:
        """Everything so far has reached the file."""
        self.flushed_messages = self.messages
        self._chunk_started = None
