"""JSON Schemas of the wire contract: loading, composing with the envelope, validating.

Each file ``schemas/<name>.json`` describes one message type's body and carries its
version in ``x-version``. The registry composes it with ``schemas/envelope.json`` into
one self-contained schema of the whole message, which is what receivers validate and
what the recorder writes into MCAP as a ``jsonschema`` record.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import jsonschema_rs

from .envelope import Message
from .paths import SCHEMAS


class UnknownSchema(KeyError):
    """A message type with no schema file."""


class SchemaError(ValueError):
    """A schema file that is not a valid JSON Schema 2020-12 document (or lacks x-version)."""


@dataclass(frozen=True)
class Schema:
    """One message type: its name, version and the composed schema of the whole message."""

    name: str
    version: int
    document: dict[str, Any]
    validator: jsonschema_rs.Draft202012Validator

    def json_bytes(self) -> bytes:
        """The composed schema as written into recordings."""
        return json.dumps(self.document, sort_keys=True).encode()

    def errors(self, message: Message) -> str | None:
        """None if the message fits, else a one-line reason naming the first bad path."""
        if message.schema != self.name or message.version != self.version:
            return f"schema {message.schema} v{message.version}, expected {self.name} v{self.version}"
        wire = message.to_wire()
        try:
            if self.validator.is_valid(wire):
                return None
            error = next(iter(self.validator.iter_errors(wire)))
        except (RecursionError, ValueError, TypeError) as exc:  # non-string keys, bytes: never crash on input
            return f"(root): cannot validate: {exc}"[:300]
        where = "/".join(str(part) for part in error.instance_path) or "(root)"
        if error.instance is None and "null is not of type" in error.message:
            # jsonschema-rs sees NaN and infinities as null: say what they are.
            return f"{where}: not a finite number"
        return f"{where}: {error.message}"[:300]


def _compose(name: str, body: dict[str, Any], envelope: dict[str, Any]) -> dict[str, Any]:
    version = body.get("x-version")
    if not isinstance(version, int):
        raise SchemaError(f"schemas/{name}.json: x-version must be an integer")
    document = copy.deepcopy(envelope)
    document["$id"] = f"lida:{name}/v{version}"
    document["title"] = name
    document["description"] = body.get("description", "")
    props = document["properties"]
    props["schema"] = {"const": name}
    props["version"] = {"const": version}
    props["body"] = {k: v for k, v in body.items() if k not in ("$schema", "x-version", "$id")}
    try:
        jsonschema_rs.validator_for(document)
    except jsonschema_rs.ValidationError as exc:
        raise SchemaError(f"schemas/{name}.json: not a valid JSON Schema: {exc.message}") from None
    return document


class Registry:
    """All message types in one folder; built once per process."""

    def __init__(self, folder: Path = SCHEMAS) -> None:
        envelope = json.loads((folder / "envelope.json").read_text())
        self._schemas: dict[str, Schema] = {}
        for path in sorted(folder.glob("*.json")):
            if path.stem == "envelope":
                continue
            try:
                body = json.loads(path.read_text())
            except json.JSONDecodeError as exc:
                raise SchemaError(f"{path}: not JSON: {exc}") from None
            document = _compose(path.stem, body, envelope)
            self._schemas[path.stem] = Schema(
                name=path.stem,
                version=body["x-version"],
                document=document,
                validator=jsonschema_rs.Draft202012Validator(document),
            )

    def __getitem__(self, name: str) -> Schema:
        try:
            return self._schemas[name]
        except KeyError:
            known = ", ".join(sorted(self._schemas))
            raise UnknownSchema(f"no schema named {name!r}; known: {known}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._schemas

    def names(self) -> list[str]:
        """Every message type, sorted."""
        return sorted(self._schemas)


@lru_cache(maxsize=1)
def registry() -> Registry:
    """The project's registry (schemas/ of this checkout)."""
    return Registry()
