"""A two-module toy mind for testing the shell without the cognitive modules."""

from __future__ import annotations

import time
from dataclasses import dataclass

from services.runtime import Core, Inputs, ModuleParams, Outputs


@dataclass(frozen=True)
class TickParams(ModuleParams):
    """The toy clock: publishes every `every` ticks."""

    every: int = 5


class TickCore(Core):
    """Counts echoes; publishes its tick every `every` ticks."""

    Params = TickParams

    def __init__(self, params: TickParams, seed: int) -> None:
        super().__init__(params, seed)
        self.echoes = 0

    def next_output_tick(self, tick: int) -> int:
        every = self.params.every
        return (tick // every + 1) * every

    def step(self, tick: int, inputs: Inputs) -> Outputs:
        self.echoes += len(inputs.get("echo", []))
        if tick % self.params.every:
            return {}
        noise = float(self.rng.normal())
        return {"out": [{"features": {"n": float(tick), "echoes": float(self.echoes), "noise": noise}}]}


@dataclass(frozen=True)
class EchoParams(ModuleParams):
    """The toy consumer; `busy_ms` makes each step take that long (a module too slow for realtime)."""

    period: int = 2
    phase: int = 1
    busy_ms: float = 0.0


class EchoCore(Core):
    """Echoes every value it got, one message per input."""

    Params = EchoParams

    def step(self, tick: int, inputs: Inputs) -> Outputs:
        if self.params.busy_ms:  # a test double standing for heavy cognition, not a clock read by cognition
            end = time.perf_counter() + self.params.busy_ms / 1000.0
            while time.perf_counter() < end:
                pass
        bodies = [{"values": {"n": m.body["features"]["n"], "at": float(tick)}} for m in inputs.get("ticks", [])]
        return {"echo": bodies} if bodies else {}


TOY_MIND = """
[modules.tick]
core = "tests.support.toy:TickCore"
clock = true
publishes = { out = "features" }
consumes = { echo = "echo/echo" }

[modules.echo]
core = "tests.support.toy:EchoCore"
publishes = { echo = "dorsal" }
consumes = { ticks = "tick/out" }
"""
