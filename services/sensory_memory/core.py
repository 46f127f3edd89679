"""Sensory Memory: declared low-level feature detectors over each sensor frame, and the dorsal stream.

In LIDA, Sensory Memory holds the incoming stimuli and low-level feature detectors read
them; their outputs go to Perceptual Associative Memory, while the dorsal stream passes
the sensory data straight to action execution (Dong 2016, ch. 2 and its footnote 1).

Here each sensor frame is read once, when it arrives: every declared detector gives one
feature (published on ``features``), and the frame's raw values are flattened into one
map (published on ``dorsal``, with the tick of the frame). The only state the core keeps
is what the detectors that compare frames read before: the previous frame (``steady``) and
the first one, the initial situation (``initial``, ``moved``).

A detector reads a *source*:

- a dotted path into the frame: ``ir.upper``, ``touch.left``, ``joints.joint1``,
  ``wrist_force.2`` (a list index); ``*`` stands for every key or item (``ir.*``: any IR
  beam), a key ending in ``*`` for every key with that prefix (``distance.front_*``); a path
  ending at a list of numbers reads its magnitude (``wrist_force``: |F|);
- ``vision.count`` (how many objects vision sees) and ``vision.nearest.<field>`` (a field
  of the nearest object, e.g. ``vision.nearest.width``);
- ``stimuli:<name>``: present (value 1) when the experimenter's stimulus is in the frame.

and applies an *op*:

- ``lt`` / ``gt``: 1 if the value is below / above ``thresholds[0]``, else 0;
- ``between``: 1 if ``thresholds[0] <= value < thresholds[1]`` (half open), else 0;
- ``present``: 1 if the source has a value in this frame, else 0;
- ``outside``: 1 unless ``thresholds[0] <= value < thresholds[1]`` (the complement of
  ``between``), else 0;
- ``steady``: 1 if every value of the source differs from its value in the previous frame by
  at most ``thresholds[0]`` (nothing moved), else 0 (and 0 on the first frame);
- ``initial``: 1 if every value of the source is within ``thresholds[0]`` of its value in the
  first frame sensory memory received (as in the initial situation), else 0;
- ``moved``: 1 if some value of the source is more than ``thresholds[0]`` from its value in the
  first frame, else 0;
- ``value``: the value itself (a number, not necessarily in [0, 1]); left out of the
  features when the source has none.

A threshold is a number or a reference to another source with an optional offset,
``"aperture - 0.003"``; a detector whose reference has no value gives 0. With ``*`` the
boolean ops fire if any value qualifies and ``value`` takes the largest. A value that is
missing or not finite counts as absent (a boolean op then gives 0).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Literal

from services.runtime import Core, Inputs, ModuleParams, Outputs

Op = Literal["lt", "gt", "between", "outside", "steady", "initial", "moved", "present", "value"]

_SOURCE = re.compile(r"^(stimuli:[^\s]+|[A-Za-z0-9_*]+(\.[A-Za-z0-9_*]+)*)$")
_REFERENCE = re.compile(r"^\s*([A-Za-z0-9_]+(?:\.[A-Za-z0-9_]+)*)\s*(?:([+-])\s*(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?))?\s*$")
_THRESHOLD_COUNT = {"lt": 1, "gt": 1, "between": 2, "outside": 2, "present": 0, "value": 0}
_THRESHOLD_COUNT |= {"steady": 1, "initial": 1, "moved": 1}
_COMPARING = {"steady": "previous", "initial": "first", "moved": "first"}  # ops reading an earlier frame


@dataclass(frozen=True)
class Detector:
    """One low-level feature detector (see the module docstring for sources and ops)."""

    name: str  # the feature's name in the features message
    source: str  # what it reads: a dotted path, "vision.count", "vision.nearest.<field>" or "stimuli:<name>"
    op: Op = "gt"  # lt, gt, between, outside, steady, initial, moved, present or value
    thresholds: list[float | str] = field(default_factory=list)  # numbers or "path [+-] offset" references

    def check(self) -> None:
        """Reject a detector whose op, thresholds or source cannot work."""
        if not self.name:
            raise ValueError(f"name: expected a non-empty string, got {self.name!r}")
        if not _SOURCE.match(self.source):
            raise ValueError(f"source: expected a dotted path or stimuli:<name>, got {self.source!r}")
        wanted = _THRESHOLD_COUNT[self.op]
        if len(self.thresholds) != wanted:
            raise ValueError(f"thresholds: expected {wanted} for op {self.op!r}, got {self.thresholds!r}")
        for threshold in self.thresholds:
            if isinstance(threshold, str) and not _REFERENCE.match(threshold):
                raise ValueError(f'thresholds: expected a number or "path - 0.003", got {threshold!r}')
            if isinstance(threshold, float) and not math.isfinite(threshold):
                raise ValueError(f"thresholds: expected finite numbers, got {threshold!r}")


@dataclass(frozen=True)
class SensoryMemoryParams(ModuleParams):
    """Sensory Memory's parameters: only its detectors (it steps every tick by default)."""

    detectors: list[Detector] = field(default_factory=list)  # the feature detectors, one feature each

    def check(self) -> None:
        """Detector names must be unique (they key the features map)."""
        super().check()
        seen: set[str] = set()
        for i, detector in enumerate(self.detectors):
            if detector.name in seen:
                raise ValueError(f"detectors[{i}].name: expected a unique name, got {detector.name!r} again")
            seen.add(detector.name)


def _number(value: Any) -> float | None:
    """A finite float from a number (a bool counts as 0/1), else None."""
    if isinstance(value, bool):
        return 1.0 if value else 0.0
    if isinstance(value, (int, float)) and math.isfinite(value):
        return float(value)
    return None


def _magnitude(values: list[Any]) -> float | None:
    """|v| as sqrt of the squares summed left to right from 0.0.

    Written out (not math.hypot, whose rounding is CPython's own) so that an implementation in
    any language gets the same bits: PROTOCOL.md gives this formula.
    """
    numbers = [_number(v) for v in values]
    if not numbers or any(n is None for n in numbers):
        return None
    total = 0.0
    for n in numbers:
        total += n * n  # type: ignore[operator]
    magnitude = math.sqrt(total)
    return magnitude if math.isfinite(magnitude) else None


def _nearest(objects: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The object with the smallest finite distance (the first one if none has a distance)."""
    if not objects:
        return None
    ranged = [(d, i) for i, o in enumerate(objects) if (d := _number(o.get("distance"))) is not None]
    if not ranged:
        return objects[0]
    return objects[min(ranged)[1]]


def frame_view(frame: dict[str, Any]) -> dict[str, Any]:
    """The frame with vision's derived entries (count, nearest) added, for path lookups."""
    view = dict(frame)
    vision = frame.get("vision")
    if isinstance(vision, dict):
        raw = vision.get("objects")
        objects = [o for o in raw if isinstance(o, dict)] if isinstance(raw, list) else []
        derived: dict[str, Any] = dict(vision)
        derived["count"] = len(objects)
        nearest = _nearest(objects)
        if nearest is not None:
            derived["nearest"] = nearest
        view["vision"] = derived
    return view


def resolve(view: dict[str, Any], source: str) -> list[float]:
    """Every value `source` reads in a frame view (empty when it has none)."""
    if source.startswith("stimuli:"):
        stimuli = view.get("stimuli")
        present = isinstance(stimuli, list) and source[len("stimuli:") :] in stimuli
        return [1.0] if present else []
    nodes: list[Any] = [view]
    for key in source.split("."):
        nodes = [child for node in nodes for child in _children(node, key)]
    values = []
    for node in nodes:
        value = _magnitude(node) if isinstance(node, list) else _number(node)
        if value is not None:
            values.append(value)
    return values


def _children(node: Any, key: str) -> list[Any]:
    """What one step of a source path reaches from `node`: a key, `*` (all), a prefix `front_*`, or a list index."""
    if isinstance(node, dict):
        if key == "*":
            return list(node.values())
        if key.endswith("*"):  # a prefix: ``distance.front_*`` reads the four front sensors
            return [v for k, v in node.items() if str(k).startswith(key[:-1])]
        return [node[key]] if key in node else []
    if isinstance(node, list):
        if key == "*":
            return list(node)
        if key.isdigit() and int(key) < len(node):
            return [node[int(key)]]
    return []


def _threshold(view: dict[str, Any], threshold: float | str) -> float | None:
    if not isinstance(threshold, str):
        return float(threshold)
    match = _REFERENCE.match(threshold)
    if match is None:
        return None
    path, sign, offset = match.groups()
    values = resolve(view, path)
    if not values:
        return None
    delta = float(offset) if offset else 0.0
    return values[0] - delta if sign == "-" else values[0] + delta


def detect(detector: Detector, view: dict[str, Any], before: list[float] | None = None) -> float | None:
    """One detector's feature in a frame view (None: a value detector with nothing to read).

    `before` is what the source read in the earlier frame the op compares with (``steady``: the
    previous one; ``initial``, ``moved``: the first one).
    """
    values = resolve(view, detector.source)
    if detector.op == "value":
        return max(values) if values else None
    if detector.op == "present":
        return 1.0 if values else 0.0
    bounds = [_threshold(view, t) for t in detector.thresholds]
    if any(b is None for b in bounds):
        return 0.0
    if detector.op == "lt":
        hit = any(v < bounds[0] for v in values)
    elif detector.op == "gt":
        hit = any(v > bounds[0] for v in values)
    elif detector.op == "outside":
        hit = any(not bounds[0] <= v < bounds[1] for v in values)
    elif detector.op in _COMPARING:
        if before is None or not len(before) == len(values) > 0:
            return 0.0
        off = [abs(v - w) for v, w in zip(values, before, strict=True)]
        hit = any(d > bounds[0] for d in off) if detector.op == "moved" else all(d <= bounds[0] for d in off)
    else:
        hit = any(bounds[0] <= v < bounds[1] for v in values)
    return 1.0 if hit else 0.0


def dorsal_values(frame: dict[str, Any]) -> dict[str, float]:
    """The frame's raw values flattened for the SMS (non-finite readings are left out)."""
    out: dict[str, Any] = {}
    for name, value in (frame.get("joints") or {}).items():
        out[str(name)] = _number(value)
    out["aperture"] = _number(frame.get("aperture"))
    force = frame.get("wrist_force")
    if isinstance(force, list):
        out["wrist_force"] = _magnitude(force)
        for axis, value in zip(("wrist_fx", "wrist_fy", "wrist_fz"), force, strict=False):
            out[axis] = _number(value)
    for group in ("touch", "ir", "distance", "finger", "display", "places"):  # the finger's groups: chapter 7
        for name, value in (frame.get(group) or {}).items():
            out[f"{group}_{name}"] = _number(value)
    for name in ("bump", "stuck", "advance"):  # the push robot's switches and its odometry (chapter 6)
        if name in frame:
            out[name] = _number(frame.get(name))
    out["beam"] = _number(frame.get("beam"))
    vision = frame_view(frame).get("vision")
    nearest = vision.get("nearest") if isinstance(vision, dict) else None
    if isinstance(nearest, dict):
        for name in ("width", "height", "distance"):
            out[f"object_{name}"] = _number(nearest.get(name))
    feedback = frame.get("feedback")  # the experimenter's word on where the hand really is (chapter 5)
    if isinstance(feedback, dict):
        for name in ("hand_x", "hand_z"):
            out[f"feedback_{name}"] = _number(feedback.get(name))
    return {k: v for k, v in out.items() if v is not None}


class SensoryMemoryCore(Core):
    """Runs the declared detectors on every frame and passes the dorsal stream on."""

    Params = SensoryMemoryParams

    def __init__(self, params: SensoryMemoryParams, seed: int) -> None:
        super().__init__(params, seed)
        self.detectors = list(params.detectors)
        self.before: dict[str, list[float]] = {}  # a comparing detector's source values in its earlier frame

    def features(self, frame: dict[str, Any]) -> dict[str, float]:
        """Every detector's feature for one frame body."""
        view = frame_view(frame)
        out = {}
        for detector in self.detectors:
            keeps = _COMPARING.get(detector.op)
            if keeps == "first" and not self.before.get(detector.name):  # the first frame with a reading
                self.before[detector.name] = resolve(view, detector.source)
            value = detect(detector, view, self.before.get(detector.name))
            if keeps == "previous":
                self.before[detector.name] = resolve(view, detector.source)
            if value is not None:
                out[detector.name] = value
        return out

    def step(self, tick: int, inputs: Inputs) -> Outputs:
        """One features and one dorsal message per frame received, in frame order."""
        frames = inputs.get("frame", [])
        if not frames:
            return {}
        return {
            "features": [{"features": self.features(m.body)} for m in frames],
            "dorsal": [{"values": dorsal_values(m.body), "frame_tick": max(m.tick, 0)} for m in frames],
        }
