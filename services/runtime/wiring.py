"""The mind's wiring (mind.toml): modules, their channels with schemas, their inputs.

Loaded and checked once at start-up: every consumed channel must be published by
some module, every schema must exist. The order of modules in the file also gives
each process its place in the default loopback Zenoh mesh.
"""

from __future__ import annotations

import importlib
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from .paths import WIRING
from .schemas import Registry, registry

MODULE_KEYS = {"core", "clock", "publishes", "consumes"}
# "step" is what goes on the wire (protocol 2); "watermark" and "manifest" are the per-channel views of it
# that recordings hold (services/runtime/step.py), so no data channel may take those names either.
RUNTIME_CHANNELS = {"step": "step", "watermark": "watermark", "manifest": "manifest", "health": "health"}


class WiringError(ValueError):
    """mind.toml names something that does not exist or has the wrong shape."""


@dataclass(frozen=True)
class Input:
    """One consumed channel, seen from the consumer."""

    port: str
    module: str
    channel: str
    schema: str


@dataclass(frozen=True)
class ModuleWiring:
    """What one module publishes and consumes."""

    name: str
    publishes: dict[str, str]
    inputs: tuple[Input, ...]
    clock: bool = False
    core: str = ""

    def core_class(self) -> type:
        """Import the core named in mind.toml (module:Class)."""
        if not self.core:
            raise WiringError(f"module {self.name} names no core in the wiring file")
        module_name, _, class_name = self.core.partition(":")
        return getattr(importlib.import_module(module_name), class_name)

    @property
    def producers(self) -> list[str]:
        """Modules this one consumes from, in a stable order."""
        return sorted({i.module for i in self.inputs})


#: The recorder's process name (its liveliness tokens are alive/recorder and, at a lockstep run's end, done/recorder).
RECORDER = "recorder"


@dataclass(frozen=True)
class Wiring:
    """The whole mind."""

    modules: dict[str, ModuleWiring]
    path: Path
    recorder: bool = True

    @property
    def processes(self) -> list[str]:
        """Every process of the mind: its modules, then the recorder if it has one."""
        return [*self.modules, RECORDER] if self.recorder else list(self.modules)

    def __getitem__(self, name: str) -> ModuleWiring:
        try:
            return self.modules[name]
        except KeyError:
            raise WiringError(f"{self.path}: no module named {name!r}; known: {', '.join(self.modules)}") from None

    @property
    def names(self) -> list[str]:
        """Module names in file order (the recorder is not one)."""
        return list(self.modules)

    @property
    def clock(self) -> str:
        """The module that owns simulated time."""
        return next(m.name for m in self.modules.values() if m.clock)

    def schema_of(self, module: str, channel: str) -> str:
        """The schema of any channel, runtime channels included."""
        if channel in RUNTIME_CHANNELS:
            return RUNTIME_CHANNELS[channel]
        if module == self.clock and channel == "clock":
            return "clock"
        return self[module].publishes[channel]

    def consumers_of(self, module: str) -> list[str]:
        """Modules that consume anything of this one."""
        return [m.name for m in self.modules.values() if module in m.producers]


def _table(raw: object, path: Path, where: str) -> dict:
    if not isinstance(raw, dict):
        raise WiringError(f"{path}: {where}: expected a table")
    return raw


def load(path: Path = WIRING, schemas: Registry | None = None, text: str | None = None) -> Wiring:
    """Read and check a wiring file (or its recorded `text`, which then stands for `path`)."""
    schemas = schemas or registry()
    try:
        raw = tomllib.loads(path.read_text() if text is None else text)
    except FileNotFoundError:
        raise WiringError(f"{path}: no such wiring file") from None
    except tomllib.TOMLDecodeError as exc:
        raise WiringError(f"{path}: not TOML: {exc}") from None
    modules_raw = _table(raw.get("modules"), path, "[modules]")
    published: dict[str, dict[str, str]] = {}
    clocks = []
    for name, spec in modules_raw.items():
        published[name], clock = _module_publishes(path, name, spec, schemas)
        if clock:
            clocks.append(name)
    if len(clocks) != 1:
        raise WiringError(f"{path}: expected exactly one module with clock = true, got {clocks or 'none'}")
    modules = {}
    for name, spec in modules_raw.items():
        inputs = tuple(_consumed(path, name, spec, published))
        modules[name] = ModuleWiring(name, published[name], inputs, name in clocks, str(spec.get("core", "")))
    recorder = _table(raw.get("recorder", {}), path, "[recorder]")
    if recorder:
        raise WiringError(f"{path}: recorder.{sorted(recorder)[0]}: unknown key; [recorder] takes no keys")
    return Wiring(modules, path, recorder="recorder" in raw)


def _module_publishes(path: Path, name: str, spec: Any, schemas: Registry) -> tuple[dict[str, str], bool]:
    """A module's table: its keys checked; what it publishes (channel -> schema) and whether it is the clock."""
    spec = _table(spec, path, f"[modules.{name}]")
    unknown = sorted(set(spec) - MODULE_KEYS)
    if unknown:
        expected = ", ".join(sorted(MODULE_KEYS))
        raise WiringError(f"{path}: modules.{name}.{unknown[0]}: unknown key; expected one of {expected}")
    if not isinstance(spec.get("clock", False), bool):
        raise WiringError(f"{path}: modules.{name}.clock: expected true or false, got {spec['clock']!r}")
    pubs = _table(spec.get("publishes", {}), path, f"modules.{name}.publishes")
    for channel, schema in pubs.items():
        if channel in RUNTIME_CHANNELS or channel == "clock":
            raise WiringError(f"{path}: modules.{name}.publishes.{channel}: {channel!r} is a runtime channel")
        if not isinstance(schema, str) or schema not in schemas:
            raise WiringError(
                f"{path}: modules.{name}.publishes.{channel}: expected a schema name, "
                f"got {schema!r}; known: {', '.join(schemas.names())}"
            )
    return dict(pubs), bool(spec.get("clock", False))


def _consumed(path: Path, name: str, spec: dict[str, Any], published: dict[str, dict[str, str]]) -> list[Input]:
    """A module's inputs, each a channel some module publishes."""
    inputs = []
    for port, source in _table(spec.get("consumes", {}), path, f"modules.{name}.consumes").items():
        module, _, channel = str(source).partition("/")
        if channel not in published.get(module, {}):
            raise WiringError(
                f"{path}: modules.{name}.consumes.{port}: {source!r} is not a published channel "
                f"(expected \"module/channel\" of a module's publishes)"
            )
        inputs.append(Input(port, module, channel, published[module][channel]))
    return inputs


@lru_cache(maxsize=8)
def wiring(path: Path = WIRING) -> Wiring:
    """A wiring file, loaded once per process (mind.toml of this checkout by default)."""
    return load(path)
