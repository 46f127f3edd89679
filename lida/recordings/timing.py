"""The timing of the cognitive cycle, read from a recording.

For a stimulus (e.g. "stop") it finds, in simulated ticks after the stimulus' onset
(the first sensor frame that shows it): the dorsal path (the SMS consumes dorsal data
from that frame), recognition (PAM's percept holds the node), the conscious broadcast
(a broadcast carries it), the selected behavior (procedural publishes a behavior whose
context holds it) and the behavior reaching the SMS.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from services.runtime.envelope import Message

from .reader import in_tick_order


@dataclass
class CycleTiming:
    """Ticks after onset (1 tick = 1 ms); None where the event never happened."""

    stimulus: str
    onset: int | None = None
    dorsal_at_sms: int | None = None
    recognised: int | None = None
    broadcast: int | None = None
    behavior: int | None = None
    behavior_at_sms: int | None = None

    @property
    def selection_after_broadcast(self) -> int | None:
        """Action selection's share: behavior minus broadcast."""
        if self.behavior is None or self.broadcast is None:
            return None
        return self.behavior - self.broadcast

    def as_dict(self) -> dict[str, int | str | None]:
        """For JSON summaries."""
        return {**asdict(self), "selection_after_broadcast": self.selection_after_broadcast}

    def report(self) -> str:
        """One line per event, in milliseconds after onset."""
        rows = [
            ("dorsal path: the SMS has the frame's data", self.dorsal_at_sms),
            ("recognised: the percept holds the node", self.recognised),
            ("conscious broadcast", self.broadcast),
            ("behavior selected", self.behavior),
            ("  of which action selection", self.selection_after_broadcast),
            ("behavior reaches the SMS", self.behavior_at_sms),
        ]
        lines = [f"stimulus {self.stimulus!r} onset at tick {self.onset}"]
        lines += [f"  {name:45s} {'-' if value is None else f'{value} ms'}" for name, value in rows]
        return "\n".join(lines)


def _has(nodes: list[dict], node: str) -> bool:
    return any(n.get("id") == node for n in nodes)


def cycle_timing(path: Path, stimulus: str = "stop", node: str | None = None) -> CycleTiming:
    """Times of the first pass of `stimulus` (PAM node `node`, default the same name) through the mind."""
    # Receive order is not tick order across publishers: sort by the envelope's tick first.
    return timing_of(in_tick_order(path), stimulus, node)


def timing_of(messages: list[Message], stimulus: str = "stop", node: str | None = None) -> CycleTiming:
    """The same from messages in tick order (a recording's, or the in-process mind's)."""
    node = node or stimulus
    timing = CycleTiming(stimulus)
    frame_ticks: dict[int, int] = {}  # dorsal seq -> frame tick
    behaviors: set[tuple[str, int]] = set()
    onsets = [m.tick for m in messages if m.key.endswith("/sim/sensors") and stimulus in m.body.get("stimuli", [])]
    if not onsets:
        return timing
    timing.onset = onsets[0]
    for m in messages:
        if m.tick < timing.onset:
            continue
        channel = m.key.split("/", 2)[2]
        t = m.tick - timing.onset
        if channel == "sensory_memory/dorsal":
            frame_ticks[m.seq] = m.body.get("frame_tick", m.tick)
        elif channel == "perception/percept" and timing.recognised is None and _has(m.body["nodes"], node):
            timing.recognised = t
        elif channel == "global_workspace/broadcast" and timing.broadcast is None:
            if _has(m.body["coalition"]["nodes"], node):
                timing.broadcast = t
        elif channel == "procedural/behavior" and timing.behavior is None and node in m.body.get("context", []):
            timing.behavior = t
            behaviors.add((m.key, m.seq))
        elif channel == "sms/manifest":
            _at_sms(timing, m.body["consumed"], t, frame_ticks, behaviors)
    return timing


def _at_sms(
    timing: CycleTiming, consumed: list[dict], t: int, frame_ticks: dict[int, int], behaviors: set[tuple[str, int]]
) -> None:
    """What the SMS consumed at `t` after onset: the first fresh frame (a dorsal frame of the stimulus's
    time or later), and the first of the behaviors the stimulus selected."""
    for item in consumed:
        fresh = frame_ticks.get(item["seq"], -1) >= timing.onset
        if item["port"] == "dorsal" and timing.dorsal_at_sms is None and fresh:
            timing.dorsal_at_sms = t
        ours = (item["key"], item["seq"]) in behaviors
        if item["port"] == "behavior" and ours and timing.behavior_at_sms is None:
            timing.behavior_at_sms = t
