"""A closed loop in one process: the simulator, sensory memory and the SMS, stepped by the lockstep rule.

The three cores run in the in-process mind (the lockstep rule of the shell) at their declared
schedules (sim every tick, sensory memory at phase 1, the SMS at phase 2, both with period 10),
so the delays are those of the distributed mind: a frame of tick t reaches the SMS at t + 2 and
its motor commands reach the physics at t + 3. The test stands in for procedural memory (the
behaviors) and the global workspace (silent).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from services.runtime import Inputs, Outputs
from services.runtime.inprocess import InProcessMind
from services.runtime.wiring import wiring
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
    expectations: list[dict[str, Any]] = field(default_factory=list)  # the plan's check points found: tick, point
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

    def touches(self) -> list[int]:
        """Ticks of the frames in which a fingertip pad presses on something (the network's `touching`)."""
        return [d["tick"] - 1 for d in self.dorsal if max(d.get("touch_left", 0.0), d.get("touch_right", 0.0)) > 0.1]

    def tips(self, tick: int) -> tuple[float, float]:
        """The fingertips' world (x, z), between the two tips, in the last frame at or before `tick`."""
        truth = [t for t in self.truths if t["tick"] <= tick][-1]
        (lx, _, lz), (rx, _, rz) = truth["tips"]
        return (lx + rx) / 2, (lz + rz) / 2

    def aperture_profile(self) -> dict[str, float]:
        """The real aperture's phases of Fig. 15 (b)-(d) (line 955), cut at the first touch and at the grab.

        ``first_peak``: the largest aperture before the first touch; ``plateau``: the aperture at it;
        ``second_peak``: the largest from it until the grab closes; ``at_grab``: when the grab starts;
        ``squeezed``: the last aperture while the object is held.
        """
        touch = self.touches()[0]
        grab = self.line_ticks("hand", "grab")[0]
        before = [t["aperture"] for t in self.truths if t["tick"] < touch]
        between = [t["aperture"] for t in self.truths if touch <= t["tick"] <= grab]
        held = [t["aperture"] for t in self.truths if t["object_held"]]
        return {
            "first_peak": max(before),
            "plateau": before[-1],
            "second_peak": max(between),
            "at_grab": between[-1],
            "squeezed": held[-1],
        }

    def found(self) -> list[str]:
        """The plan's check points found, in order."""
        return [e["point"] for e in self.expectations]

    def tick_of(self, point: str) -> int | None:
        for e in self.expectations:
            if e["point"] == point:
                return e["tick"]
        return None

    def modules(self) -> list[str]:
        return [m["module"] for m in self.motor]

    def gripper_targets(self) -> list[float]:
        return [c["value"] for m in self.motor for c in m["commands"] if c["motor"] == "gripper"]


class _Until(Exception):
    """Raised inside the SMS's step when the caller's `until` holds: the loop ends there."""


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
    _observe(sim, memory, core, trace, dorsal_filter, until)
    mind = InProcessMind(wiring(), {"sim": sim, "sensory_memory": memory, "sms": core}, wire=False)
    fed = [name for name in wiring().names if name not in mind.cores]
    try:
        for tick in range(ticks):
            if tick in behaviors:
                mind.feed("procedural", "behavior", tick - 1, behaviors[tick])
            for name in fed:
                mind.promise(name, tick - 1)
            mind.step_until(tick)
    except _Until:
        pass
    return trace


def _observe(sim: SimCore, memory: SensoryMemoryCore, core: SmsCore, trace: Trace,
             dorsal_filter: Callable[[dict[str, Any]], dict[str, Any]] | None,
             until: Callable[[Trace], bool] | None) -> None:
    """Wrap the three cores' steps so the trace sees (and the filter changes) what they publish."""
    sim_step, memory_step, sms_step = sim.step, memory.step, core.step

    def on_sim(tick: int, inputs: Inputs) -> Outputs:
        out = sim_step(tick, inputs)
        for body in out.get("truth", []):
            trace.truths.append({"tick": tick, **body})
        return out

    def on_memory(tick: int, inputs: Inputs) -> Outputs:
        out = memory_step(tick, inputs)
        if "dorsal" in out:
            if dorsal_filter is not None:
                out["dorsal"] = [{**b, "values": dorsal_filter(dict(b["values"]))} for b in out["dorsal"]]
            trace.dorsal += [{"tick": tick, **b["values"]} for b in out["dorsal"]]
        return out

    def on_sms(tick: int, inputs: Inputs) -> Outputs:
        out = sms_step(tick, inputs)
        trace.motor += [{"tick": tick, **b} for b in out.get("motor", [])]
        running = core.running()
        if running is not None and running.last is not None and running.last_tick == tick:
            trace.expectations += [{"tick": tick, "point": p} for p in running.last.found]
            lines = running.last.out
            trace.lines.append({"tick": tick, **{k: e.module for k, e in lines.items() if e is not None}})
        if until is not None and until(trace):
            raise _Until
        return out

    sim.step, memory.step, core.step = on_sim, on_memory, on_sms  # type: ignore[method-assign]
