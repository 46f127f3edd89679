"""A closed loop in one process: the simulator, sensory memory and the SMS, stepped as lockstep would.

Each core steps at its own schedule (sim every tick, sensory memory at phase 1, the SMS at
phase 2, both with period 10, as scenarios/grip.toml declares them) and consumes the
messages stamped before its tick, so the delays are those of the distributed mind: a frame
of tick t reaches the SMS at t + 2 and its motor commands reach the physics at t + 3.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from services.runtime import Message
from services.sensory_memory.core import SensoryMemoryCore
from services.sms.core import SmsCore, SmsParams
from sim.core import SimCore, SimParams
from sim.world import WORLD_VARIANTS, ObjectOverrides
from tests.support.declared import declared

GRIP = {
    "id": "b1",
    "scheme": "grip",
    "action": "grip",
    "bindings": {"object": "object", "size": "small"},
    "activation": 0.9,
}


@dataclass
class Trace:
    """What one closed-loop run produced."""

    sms: SmsCore
    truths: list[dict[str, Any]] = field(default_factory=list)  # sim ground truth per frame, with "tick"
    dorsal: list[dict[str, Any]] = field(default_factory=list)  # dorsal values per frame, with "tick"
    motor: list[dict[str, Any]] = field(default_factory=list)  # motor bodies, with "tick"
    expectations: list[dict[str, Any]] = field(default_factory=list)  # coalition bodies, with "tick"
    lines: list[dict[str, Any]] = field(default_factory=list)  # per SMS step: tick and each line's module

    def line_ticks(self, line: str, module: str) -> list[int]:
        """Ticks of the SMS steps at which `module`'s command got out on `line`."""
        return [s["tick"] for s in self.lines if s.get(line) == module]

    def aperture_before_close(self) -> float:
        """The sensed aperture at the last step before the grab closed the hand (the opening it approached with)."""
        closing = self.line_ticks("hand", "grab")
        first = closing[0] if closing else 10**12
        before = [d["aperture"] for d in self.dorsal if d["tick"] < first - 1]
        return before[-1]

    def max_aperture_before_hold(self) -> float:
        """The largest real aperture before the object is held (the MGA of Fig. 15)."""
        peak = 0.0
        for truth in self.truths:
            if truth["object_held"]:
                break
            peak = max(peak, truth["aperture"])
        return peak

    def found(self) -> list[str]:
        """The expectation check points reported, in order."""
        return [n["id"] for e in self.expectations for n in e["nodes"]]

    def tick_of(self, point: str) -> int | None:
        for e in self.expectations:
            if any(n["id"] == point for n in e["nodes"]):
                return e["tick"]
        return None

    def modules(self) -> list[str]:
        return [m["module"] for m in self.motor]

    def gripper_targets(self) -> list[float]:
        return [c["value"] for m in self.motor for c in m["commands"] if c["motor"] == "gripper"]


def _msg(schema: str, body: dict[str, Any], tick: int, seq: int, src: str) -> Message:
    return Message(schema, 1, src, tick, tick, body)


def run(
    world: str = "default",
    sms: SmsParams | None = None,
    ticks: int = 6000,
    objects: ObjectOverrides | None = None,
    behaviors: dict[int, dict[str, Any]] | None = None,
    seed: int = 0,
    dorsal_filter: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
    until: Callable[[Trace], bool] | None = None,
) -> Trace:
    """Run the loop; `behaviors` maps a tick to a behavior body delivered to the SMS before it."""
    sim = SimCore(SimParams(world=WORLD_VARIANTS[world], objects=objects or ObjectOverrides()), seed=seed)
    memory = SensoryMemoryCore(declared("sensory_memory"), seed=seed)
    core = SmsCore(sms or declared("sms"), seed=seed)
    trace = Trace(core)
    behaviors = {5: GRIP} if behaviors is None else behaviors
    frames: list[Message] = []
    dorsal: list[Message] = []
    motor: list[Message] = []
    pending_behaviors: list[Message] = []
    for tick in range(ticks):
        if tick in behaviors:
            pending_behaviors.append(_msg("behavior", behaviors[tick], tick - 1, tick, "procedural"))
        out = sim.step(tick, {"motor": [m for m in motor if m.tick < tick]})
        motor = [m for m in motor if m.tick >= tick]
        if "sensors" in out:
            frames.append(_msg("sensor_frame", out["sensors"][0], tick, tick, "sim"))
            trace.truths.append({"tick": tick, **out["truth"][0]})
        if tick % 10 == 1:
            got = memory.step(tick, {"frame": [m for m in frames if m.tick < tick]})
            frames = [m for m in frames if m.tick >= tick]
            for body in got.get("dorsal", []):
                if dorsal_filter is not None:
                    body = {**body, "values": dorsal_filter(dict(body["values"]))}
                dorsal.append(_msg("dorsal", body, tick, tick, "sensory_memory"))
                trace.dorsal.append({"tick": tick, **body["values"]})
        if tick % 10 == 2:
            inputs = {"dorsal": [m for m in dorsal if m.tick < tick]}
            if pending_behaviors:
                inputs["behavior"] = pending_behaviors
                pending_behaviors = []
            dorsal = [m for m in dorsal if m.tick >= tick]
            got = core.step(tick, inputs)
            for body in got.get("motor", []):
                motor.append(_msg("motor_commands", body, tick, tick, "sms"))
                trace.motor.append({"tick": tick, **body})
            for body in got.get("expectation", []):
                trace.expectations.append({"tick": tick, **body})
            running = core.running()
            if running is not None and running.last is not None and running.last_tick == tick:
                out = running.last.out
                trace.lines.append({"tick": tick, **{k: e.module for k, e in out.items() if e is not None}})
            if until is not None and until(trace):
                break
    return trace
