"""Valid envelopes of schemas that exist, for the recorder tests."""

from __future__ import annotations

import socket
from typing import Any

from services.runtime.envelope import Message, encode
from services.runtime.schemas import registry

BODIES: dict[str, dict[str, Any]] = {
    "clock": {"rate": 1.0},
    "health": {
        "pacing": "realtime",
        "tick": 3,
        "steps": 4,
        "msgs_in": 10,
        "msgs_out": 5,
        "invalid": 0,
        "dropped": 0,
        "tick_lag": 1,
    },
    "watermark": {"through": 7, "seqs": {"sensors": 3, "truth": 2}, "final": False},
    "manifest": {"consumed": [{"port": "frame", "key": "lida/a1/sim/sensors", "seq": 0, "tick": 0}]},
}


def message(schema: str, seq: int, tick: int, body: dict[str, Any] | None = None, src: str = "sim") -> Message:
    """A well-formed envelope with a body valid for its schema."""
    return Message(schema, registry()[schema].version, src, seq, tick, BODIES[schema] if body is None else body)


def payload(schema: str, seq: int, tick: int, body: dict[str, Any] | None = None, src: str = "sim") -> bytes:
    """The wire bytes of `message(...)`."""
    return encode(message(schema, seq, tick, body, src))


def free_port() -> int:
    """A TCP port nobody listens on now (the OS picks it; each test process gets its own)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]
