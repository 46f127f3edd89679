"""The step message (protocol 2): one message per module step, and its per-channel view.

A Zenoh message costs its receiver about the same CPU whatever it carries (the wake-up of a
lone message dominates; see `lida bench`'s floor), so a module says everything one step has
to say in one message on `lida/<agent>/<module>/step`: the data it published, what it
consumed (since its last step message), and in lockstep its promise. Receivers take the
channels they consume out of it; the recorder stores it as the per-channel messages of
protocol 1 (each output on its channel's key, each consumed list as a manifest, the promise
as a watermark), so recordings, replay and every tool read the same files as before.

Pure: building and taking apart; the shell publishes, validates and trusts.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .envelope import Message

STEP = "step"
PROTOCOL = 2  # the wire protocol (PROTOCOL.md); recordings say it in lida.run


@dataclass
class Outbox:
    """What a module will say in its next step message: outputs, consumed lists, its promise."""

    out: list[dict[str, Any]] = field(default_factory=list)
    consumed: list[dict[str, Any]] = field(default_factory=list)
    seqs: dict[str, int] = field(default_factory=dict)  # last seq published per data channel

    def add_output(self, channel: str, schema: str, version: int, body: dict[str, Any]) -> None:
        """One data output; its channel's seq moves on now, as if it had been published alone."""
        seq = self.seqs.get(channel, -1) + 1
        self.seqs[channel] = seq
        self.out.append({"channel": channel, "schema": schema, "version": version, "seq": seq, "body": body})

    def add_consumed(self, tick: int, inputs: Mapping[str, Iterable[Message]], after: int | None = None) -> None:
        """What a step at `tick` consumed, and `after`, the tick of the step before it when the module
        skipped scheduled ticks to get here (realtime, behind): without it a replay could not know
        which ticks the module stepped. A step that consumed nothing and skipped nothing is not noted."""
        listed = [
            {"port": port, "key": m.key, "seq": m.seq, "tick": m.tick}
            for port, messages in inputs.items()
            for m in messages
        ]
        if listed or after is not None:
            entry: dict[str, Any] = {"tick": tick, "inputs": listed}
            if after is not None:
                entry["after"] = after
            self.consumed.append(entry)

    def body(self, promise: dict[str, Any] | None = None) -> dict[str, Any]:
        """The step message's body, and the outbox emptied."""
        body: dict[str, Any] = {"out": self.out, "consumed": self.consumed}
        if promise is not None:
            body["promise"] = promise
        self.out, self.consumed = [], []
        return body


def outputs(step: Message, key_of: Any, module: str) -> list[Message]:
    """The data messages a step message of `module` carries, on the keys protocol 1 published them on."""
    return [
        Message(o["schema"], o["version"], step.src, o["seq"], step.tick, o["body"], key_of(module, o["channel"]))
        for o in step.body["out"]
    ]


class Expander:
    """Turns step messages into the per-channel messages recordings hold (one per process and agent).

    Manifests and watermarks are numbered per key as they come (from 0, in arrival order; a lost
    step message shows as a gap in its data channels' seqs and in the step key's own). The keys are
    the step key's module's, whatever the message's src says (a forged src is recorded where it came).
    Order: manifests of earlier steps, the step's outputs, its own manifest, then its watermark:
    the order protocol 1 published them in.
    """

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self._seqs: dict[str, int] = {}

    def key(self, module: str, channel: str) -> str:
        """The per-channel key of `module`'s `channel`."""
        return f"{self.prefix}/{module}/{channel}"

    def _next(self, key: str) -> int:
        seq = self._seqs.get(key, -1) + 1
        self._seqs[key] = seq
        return seq

    def view(self, message: Message) -> list[Message]:
        """The per-channel messages of any decoded message: a step message's contents; anything else,
        and a step message that does not fit its schema, itself."""
        if message.schema != STEP or not message.key.endswith(f"/{STEP}"):
            return [message]
        from .schemas import registry  # noqa: PLC0415 - a cached registry; this module stays free of files

        schemas = registry()
        if schemas[STEP].errors(message) is not None:
            return [message]
        return self.expand(message, schemas["manifest"].version, schemas["watermark"].version)

    def expand(
        self, step: Message, manifest_version: int | None = None, watermark_version: int | None = None
    ) -> list[Message]:
        """The per-channel messages of one (schema-valid) step message, in protocol 1's order; the
        manifests and watermarks have the schema files' versions unless told others."""
        if manifest_version is None or watermark_version is None:
            from .schemas import registry  # noqa: PLC0415 - as in `view`

            schemas = registry()
            manifest_version = manifest_version or schemas["manifest"].version
            watermark_version = watermark_version or schemas["watermark"].version
        src, body = step.src, step.body
        module = step.key.rsplit("/", 2)[-2] if step.key.endswith(f"/{STEP}") else src
        manifest_key = self.key(module, "manifest")

        def manifest(entry: dict[str, Any]) -> Message:
            seq, consumed = self._next(manifest_key), {"consumed": entry["inputs"]}
            if "after" in entry:
                consumed["after"] = entry["after"]
            return Message("manifest", manifest_version, src, seq, entry["tick"], consumed, manifest_key)

        earlier = [manifest(e) for e in body["consumed"] if e["tick"] < step.tick]
        later = [manifest(e) for e in body["consumed"] if e["tick"] >= step.tick]
        expanded = [*earlier, *outputs(step, self.key, module), *later]
        promise = body.get("promise")
        if promise is not None:
            key = self.key(module, "watermark")
            tick = max(promise["through"], 0)
            expanded.append(Message("watermark", watermark_version, src, self._next(key), tick, promise, key))
        return expanded
