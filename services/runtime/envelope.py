"""The one message envelope and its msgpack codec.

Every payload on the wire is one msgpack map: ``schema`` (message type name),
``version`` (its integer version), ``src`` (publishing instance), ``seq`` (per
publisher and key, from 0), ``tick`` (simulated time in 1 ms ticks) and ``body``.
Keeping the envelope tiny and language neutral is what lets a module be replaced by
a program in any language that speaks the same schemas on the same keys.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import msgpack

ENVELOPE_FIELDS = ("schema", "version", "src", "seq", "tick", "body")


class DecodeError(ValueError):
    """A payload that is not a well-formed envelope (the reason is the message)."""


@dataclass(frozen=True, slots=True)
class Message:
    """A decoded envelope; ``key`` is filled in by the receiver, not sent."""

    schema: str
    version: int
    src: str
    seq: int
    tick: int
    body: dict[str, Any]
    key: str = field(default="", compare=False)

    def to_wire(self) -> dict[str, Any]:
        """The map that goes on the wire (everything but the receiver-side key)."""
        return {
            "schema": self.schema,
            "version": self.version,
            "src": self.src,
            "seq": self.seq,
            "tick": self.tick,
            "body": self.body,
        }


def encode(message: Message) -> bytes:
    """Pack a message; floats stay 64-bit so replays compare exactly."""
    return msgpack.packb(message.to_wire(), use_bin_type=True)


_FIELDS = frozenset(ENVELOPE_FIELDS)


def decode(payload: bytes, key: str = "") -> Message:
    """Unpack and check the envelope's shape; the body is checked by its schema.

    A well-formed envelope is checked in place, field by field (every message of a running mind
    takes this path); only one that fails goes through the checks that name what is wrong.
    """
    try:
        raw = msgpack.unpackb(payload, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types
        raise DecodeError(f"not msgpack: {type(exc).__name__}: {exc}") from None
    if (
        type(raw) is dict
        and raw.keys() == _FIELDS
        and type(schema := raw["schema"]) is str
        and type(version := raw["version"]) is int
        and type(src := raw["src"]) is str
        and type(seq := raw["seq"]) is int
        and type(tick := raw["tick"]) is int
        and type(body := raw["body"]) is dict
    ):
        return Message(schema, version, src, seq, tick, body, key)
    return _reject(raw, key)


def _reject(raw: object, key: str) -> Message:
    """Why a decoded payload is not an envelope (raised); or the message, for a dict subclass's sake."""
    if not isinstance(raw, dict):
        raise DecodeError(f"envelope is a {type(raw).__name__}, expected a map")
    extra = sorted(str(name) for name in raw if name not in ENVELOPE_FIELDS)
    if extra:
        raise DecodeError(f"envelope has unknown fields {', '.join(extra)}")
    missing = [name for name in ENVELOPE_FIELDS if name not in raw]
    if missing:
        raise DecodeError(f"envelope lacks {', '.join(missing)}")
    checks = (
        ("schema", str),
        ("version", int),
        ("src", str),
        ("seq", int),
        ("tick", int),
        ("body", dict),
    )
    for name, kind in checks:
        value = raw[name]
        if not isinstance(value, kind) or isinstance(value, bool):
            raise DecodeError(f"envelope field {name} is {type(value).__name__}, expected {kind.__name__}")
    return Message(
        schema=raw["schema"],
        version=raw["version"],
        src=raw["src"],
        seq=raw["seq"],
        tick=raw["tick"],
        body=raw["body"],
        key=key,
    )
