"""The mock shell: cores of a mind stepped in one process, by the lockstep rule, without Zenoh.

Each core has the same `Lockstep` the shell gives it over the wire: it steps tick t once
its producers have promised through t - 1, and consumes what is stamped before t. So what
this produces is what the distributed lockstep mind records. Tests of cognition use it (a
test may stand in for a module with `feed` and `promise`), and the benchmark uses it as
the baseline of the distributed mind's speed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .core import Core, module_seed
from .declarations import build
from .envelope import Message, decode, encode
from .lockstep import Lockstep, Port
from .schemas import Registry, registry
from .wiring import Wiring


class Deadlock(RuntimeError):
    """No core can step: the wiring has a loop without delay, or a fed module stopped promising."""


@dataclass
class InProcessMind:
    """Cores wired as mind.toml says; modules without a core here are fed by the caller."""

    mind: Wiring
    cores: dict[str, Core]
    agent: str = "a1"
    schemas: Registry = field(default_factory=registry)
    wire: bool = True
    validate: bool = False  # check every published body against its schema (tests)
    log: list[Message] = field(default_factory=list)

    @classmethod
    def build(
        cls, mind: Wiring, declaration: dict[str, Any], seed: int, path: Path = Path("<declaration>"), **kw: Any
    ) -> InProcessMind:
        """Build every module's core from a declaration, seeded as the processes would be."""
        cores = {}
        for name, module in mind.modules.items():
            core_cls = module.core_class()
            params = build(core_cls.Params, declaration.get(name, {}), path, name)
            cores[name] = core_cls(params, module_seed(seed, name))
        return cls(mind, cores, **kw)

    def __post_init__(self) -> None:
        self._lockstep = {
            name: Lockstep(Port(i.module, i.channel, i.port) for i in self.mind[name].inputs) for name in self.cores
        }
        self._next = {name: core.first_tick() for name, core in self.cores.items()}
        self._seqs: dict[tuple[str, str], int] = {}
        self._consumers: dict[str, list[str]] = {
            module: [name for name in self.cores if module in self.mind[name].producers] for module in self.mind.names
        }
        self._order = {name: index for index, name in enumerate(self.mind.names)}
        for name, core in self.cores.items():
            self.promise(name, core.first_tick() - 1)

    # ----- standing in for a module --------------------------------------------------
    def feed(
        self, module: str, channel: str, tick: int, body: dict[str, Any], validate: bool | None = None
    ) -> Message:
        """Publish one body as `module` would (stamped, seq'd, through the codec), to its consumers."""
        key = f"lida/{self.agent}/{module}/{channel}"
        seq = self._seqs.get((module, channel), -1) + 1
        self._seqs[(module, channel)] = seq
        schema = self.schemas[self.mind.schema_of(module, channel)]
        message = Message(schema.name, schema.version, module, seq, tick, body, key)
        if self.validate if validate is None else validate:
            reason = schema.errors(message)
            if reason is not None:
                raise ValueError(f"{module}/{channel} at tick {tick}: {reason}: {body}")
        # Through the codec as on the wire, so bodies compare exactly with a recording.
        message = decode(encode(message), key) if self.wire else message
        self.log.append(message)
        for consumer in self._consumers[module]:
            self._lockstep[consumer].receive(module, channel, message)
        return message

    def promise(self, module: str, through: int, final: bool = False) -> None:
        """`module` will publish nothing more stamped at or before `through`."""
        seqs = {c: self._seqs.get((module, c), -1) for c in self.mind[module].publishes}
        for consumer in self._consumers[module]:
            self._lockstep[consumer].promise(module, through, seqs, final)

    # ----- stepping ----------------------------------------------------------------------
    def step_until(self, last: int) -> None:
        """Step every core through its ticks up to `last`, as far as the lockstep rule allows."""
        while True:
            stepped = False
            for name, core in self.cores.items():
                tick = self._next[name]
                if tick > last or not self._lockstep[name].ready(tick):
                    continue
                outputs = core.step(tick, self._lockstep[name].take(tick))
                for channel, bodies in outputs.items():
                    if channel not in self.mind[name].publishes:
                        raise KeyError(f"{name} core output {channel!r} is not in mind.toml's publishes")
                    for body in bodies:
                        self.feed(name, channel, tick, body)
                self.promise(name, core.next_output_tick(tick) - 1)
                self._next[name] = core.next_step_tick(tick)
                stepped = True
            if not stepped:
                return

    def run(self, ticks: int, on_tick: Callable[[int], None] | None = None) -> list[Message]:
        """Step every core through ticks 0..ticks; returns every message published, in tick order."""
        done = 0
        while done <= ticks:
            upto = min(ticks, done + 999)
            self.step_until(upto)
            behind = {name: t for name, t in self._next.items() if t <= upto}
            if behind:
                waiting = {name: self._lockstep[name].waiting(t) for name, t in behind.items()}
                raise Deadlock(f"cores cannot step: {waiting}")
            if on_tick is not None:
                for tick in range(done, upto + 1):
                    on_tick(tick)
            done = upto + 1
        for name in self.cores:
            self.promise(name, ticks, final=True)
        self.log.sort(key=lambda m: (m.tick, self._order.get(m.src, len(self._order))))
        return self.log
