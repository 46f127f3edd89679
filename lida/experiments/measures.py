"""What the grip figures plot, read from a recording: tip trajectories, apertures, outcomes."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lida.recordings.reader import in_tick_order

TOUCHING = 0.1  # N on a fingertip pad: the grip network's `touching` signal


@dataclass
class GripTrace:
    """One run's ground truth and SMS output over time (ticks in ms)."""

    ticks: list[int]
    tip_x: list[float]  # the midpoint between the gripper tips, m
    tip_z: list[float]
    aperture: list[float]  # the real aperture, m
    lifted: list[bool]
    held: list[bool]
    commanded: list[tuple[int, float]]  # (tick, gripper command) as the SMS sent them
    modules: list[tuple[int, str]]  # (tick, the module whose arm command got out)
    hand: list[tuple[int, str]]  # (tick, the module whose hand command got out)
    expectations: list[tuple[int, str]]  # (tick, the expectation codelet's finding, broadcast)
    behaviors: list[tuple[int, str]]  # (tick, the selected behavior's action)
    touches: list[tuple[int, bool]] = field(default_factory=list)  # (tick, a fingertip pad presses on something)

    @property
    def succeeded(self) -> bool:
        """The object was off the floor and held at the end of the run."""
        return bool(self.lifted and self.lifted[-1] and self.held[-1])

    @property
    def first_motor_tick(self) -> int | None:
        """When the SMS started acting."""
        return self.commanded[0][0] if self.commanded else None


def grip_trace(path: Path) -> GripTrace:
    """Extract a GripTrace from a recording."""
    trace = GripTrace([], [], [], [], [], [], [], [], [], [], [])
    messages = in_tick_order(path)
    for m in messages:
        channel = m.key.split("/", 2)[2]
        if channel == "sim/truth":
            (lx, _, lz), (rx, _, rz) = m.body["tips"]
            trace.ticks.append(m.tick)
            trace.tip_x.append((lx + rx) / 2)
            trace.tip_z.append((lz + rz) / 2)
            trace.aperture.append(m.body["aperture"])
            trace.lifted.append(bool(m.body.get("object_lifted", False)))
            trace.held.append(bool(m.body.get("object_held", False)))
        elif channel == "sms/motor":
            for command in m.body["commands"]:
                if command["motor"] == "gripper":
                    trace.commanded.append((m.tick, command["value"]))
            trace.modules.append((m.tick, m.body.get("module", "")))
            hand = m.body.get("modules", {}).get("hand")
            if hand:
                trace.hand.append((m.tick, hand))
        elif channel == "global_workspace/broadcast":  # a check point the agent became aware of
            trace.expectations.extend((m.tick, n["id"]) for n in m.body["coalition"]["nodes"] if "behavior" in n)
        elif channel == "procedural/behavior":
            trace.behaviors.append((m.tick, m.body["action"]))
        elif channel == "sim/sensors":
            trace.touches.append((m.tick, max(m.body["touch"].values(), default=0.0) > TOUCHING))
    return trace


def max_aperture_before_close(trace: GripTrace) -> float:
    """The largest real aperture before the grip closes on the object (the MGA of Fig. 15)."""
    peak = 0.0
    for aperture, held in zip(trace.aperture, trace.held, strict=True):
        if held:
            break
        peak = max(peak, aperture)
    return peak


def aperture_at_close(trace: GripTrace) -> float | None:
    """The real aperture when the hand system's grab first acts: what the update process brought it to."""
    grab = next((tick for tick, module in trace.hand if module == "grab"), None)
    if grab is None:
        return None
    before = [a for tick, a in zip(trace.ticks, trace.aperture, strict=True) if tick <= grab]
    return before[-1] if before else None


@dataclass(frozen=True)
class ApertureProfile:
    """The phases of Fig. 15 (b)-(d) in one run's real aperture (m), line 955.

    ``first_peak``: the largest aperture before the grippers first touch the surface (the fixed
    MGA held a short while when execution starts); ``plateau``: the aperture when they first
    touch it (the specified value the hand had settled at); ``second_peak``: the largest
    aperture from that touch until the grab closes (the hand set maximal on the touch);
    ``at_grab``: the aperture when the grab starts closing (what the update process brought it
    to); ``squeezed``: the median aperture while the object is held (line 940: smaller than
    the object's width). None where the run has no such phase.
    """

    first_peak: float | None
    plateau: float | None
    second_peak: float | None
    at_grab: float | None
    squeezed: float | None

    def rounded(self, digits: int = 5) -> dict[str, float | None]:
        """The five values, rounded, by name (for the summary)."""
        return {k: None if v is None else round(v, digits) for k, v in self.__dict__.items()}


def aperture_profile(trace: GripTrace) -> ApertureProfile:
    """Cut the run's aperture at its first touch after the plan started and at the grab."""
    start = trace.first_motor_tick
    if start is None:
        return ApertureProfile(None, None, None, None, None)
    touch = next((tick for tick, on in trace.touches if on and tick >= start), None)
    grab = next((tick for tick, module in trace.hand if module == "grab"), None)
    frames = list(zip(trace.ticks, trace.aperture, trace.held, strict=True))
    before_touch = [a for tick, a, _ in frames if start <= tick < (touch if touch is not None else 10**12)]
    first_peak = max(before_touch) if before_touch else None
    plateau = before_touch[-1] if before_touch and touch is not None else None
    second = [a for tick, a, _ in frames if touch is not None and touch <= tick <= (grab if grab is not None else -1)]
    held = sorted(a for _, a, h in frames if h)
    return ApertureProfile(
        first_peak,
        plateau,
        max(second) if second else None,
        aperture_at_close(trace),
        held[len(held) // 2] if held else None,
    )
