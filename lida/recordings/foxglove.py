"""Recordings for Foxglove with no set-up: a 3D scene, plots and every channel as JSON.

`to_foxglove` writes one MCAP file whose log times are the simulated clock (tick x 1 ms),
so Foxglove's timeline is simulated time:

- every recorded key as JSON (its topic is the key, its schema the recorded jsonschema);
- ``/scene`` (``foxglove.SceneUpdate``): one entity per geom of the world (the arm's links
  and fingers, the object, the table), posed from the recorded ground truth every
  `SCENE_PERIOD_TICKS` ticks of simulated time;
- ``/tf`` (``foxglove.FrameTransforms``): world -> hand, tips_mid, object, base (the
  truth's points, translation only), to follow one of them in the 3D panel;
- ``/plots/<name>``: small JSON messages with flat numeric fields for the Plot panel
  (``/plots/arm.aperture``, ``/plots/broadcast.activation``, ``/plots/percept.object``,
  ``/plots/tension.<plan>``, ``/plots/lag.<module>``...); ``/plots/lag`` comes from the modules'
  health even when the health channels themselves are left out.

The live bridge (`lida.live.bridge`) builds the same messages with the same functions.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import foxglove.messages as fm
from mcap.records import Channel, Metadata, Schema
from mcap.records import Message as McapMessage
from mcap.writer import CompressionType, Writer

from recorder.writer import CHUNK_SIZE, LIBRARY, NS_PER_TICK
from services.runtime.envelope import Message

from .export import to_json
from .reader import PathLike, decode_message, records

log = logging.getLogger(__name__)

SCENE_TOPIC = "/scene"
TF_TOPIC = "/tf"
PLOTS = "/plots"
WORLD = "world"
SCENE_PERIOD_TICKS = 20
#: Foxglove draws a MuJoCo plane of size 0 (infinite) as a square this wide (m).
PLANE_DEFAULT_M = 2.0
PLANE_THICKNESS_M = 0.001
#: The truth's points that become frames on /tf.
TF_POINTS = ("hand", "tips_mid", "object", "base")
PLOT_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "description": "flat numeric fields for Foxglove's Plot panel (the simulated tick among them)",
    "type": "object",
    "required": ["tick"],
    "additionalProperties": {"type": "number"},
}


def ns(tick: int) -> int:
    """A tick as a log time: 1 ms of simulated time per tick, in ns."""
    return tick * NS_PER_TICK


def timestamp(tick: int) -> fm.Timestamp:
    """A tick as a Foxglove Timestamp on the simulated clock."""
    return fm.Timestamp(tick // 1000, (tick % 1000) * NS_PER_TICK)


# --- the 3D scene ------------------------------------------------------------------------


def _vec(x: float, y: float, z: float) -> fm.Vector3:
    return fm.Vector3(x=float(x), y=float(y), z=float(z))


def _rotate(quat: Iterable[float], v: tuple[float, float, float]) -> tuple[float, float, float]:
    """v rotated by the unit quaternion (w, x, y, z)."""
    w, x, y, z = quat
    tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
    return (
        v[0] + w * tx + (y * tz - z * ty),
        v[1] + w * ty + (z * tx - x * tz),
        v[2] + w * tz + (x * ty - y * tx),
    )


def _pose(pos: Iterable[float], quat: Iterable[float]) -> fm.Pose:
    """A Foxglove Pose from a MuJoCo position and (w, x, y, z) quaternion."""
    w, x, y, z = (float(q) for q in quat)
    return fm.Pose(position=_vec(*pos), orientation=fm.Quaternion(x=x, y=y, z=z, w=w))


def _color(rgba: Iterable[float]) -> fm.Color:
    r, g, b, a = (float(c) for c in rgba)
    return fm.Color(r=r, g=g, b=b, a=a)


def _plane_size(size: list[float]) -> fm.Vector3:
    x, y = (2 * s if s > 0 else PLANE_DEFAULT_M for s in size[:2])
    return _vec(x, y, PLANE_THICKNESS_M)


def _capsule(geom: Any, color: fm.Color) -> dict[str, list[Any]]:
    """A capsule as Foxglove draws one: a cylinder along its z and a sphere at each end."""
    radius, half = float(geom.size[0]), float(geom.size[1])
    ends = [_rotate(geom.quat, (0.0, 0.0, sign * half)) for sign in (1.0, -1.0)]
    caps = [
        fm.SpherePrimitive(
            pose=_pose([p + d for p, d in zip(geom.pos, end, strict=True)], geom.quat),
            size=_vec(2 * radius, 2 * radius, 2 * radius),
            color=color,
        )
        for end in ends
    ]
    body = fm.CylinderPrimitive(
        pose=_pose(geom.pos, geom.quat),
        size=_vec(2 * radius, 2 * radius, 2 * half),
        bottom_scale=1.0,
        top_scale=1.0,
        color=color,
    )
    return {"cylinders": [body], "spheres": caps}


def primitives(geom: Any) -> dict[str, list[Any]]:
    """The SceneEntity primitive lists ("cubes", "spheres", "cylinders") that draw one geom."""
    pose, color, size = _pose(geom.pos, geom.quat), _color(geom.rgba), [float(s) for s in geom.size]
    if geom.kind == "capsule":
        return _capsule(geom, color)
    if geom.kind == "sphere":
        return {"spheres": [fm.SpherePrimitive(pose=pose, size=_vec(*[2 * size[0]] * 3), color=color)]}
    if geom.kind == "ellipsoid":
        return {"spheres": [fm.SpherePrimitive(pose=pose, size=_vec(*(2 * s for s in size[:3])), color=color)]}
    if geom.kind == "cylinder":
        dims = _vec(2 * size[0], 2 * size[0], 2 * size[1])
        return {"cylinders": [fm.CylinderPrimitive(pose=pose, size=dims, bottom_scale=1.0, top_scale=1.0, color=color)]}
    if geom.kind == "plane":
        return {"cubes": [fm.CubePrimitive(pose=pose, size=_plane_size(size), color=color)]}
    # box, and a mesh drawn as the box MuJoCo sized it by
    return {"cubes": [fm.CubePrimitive(pose=pose, size=_vec(*(2 * s for s in size[:3])), color=color)]}


def entity_id(geom: Any, index: int) -> str:
    """A stable entity id: the geom's name, or its body and place when it has none."""
    return geom.name or f"{geom.body or 'world'}/geom{index}"


def scene_update(geoms: list[Any], tick: int) -> fm.SceneUpdate:
    """One SceneUpdate with an entity per geom, in the world frame, replacing the last one's."""
    stamp = timestamp(tick)
    entities = [
        fm.SceneEntity(
            timestamp=stamp,
            frame_id=WORLD,
            id=entity_id(geom, index),
            frame_locked=False,
            metadata=[fm.KeyValuePair(key="body", value=str(geom.body)), fm.KeyValuePair(key="kind", value=geom.kind)],
            **primitives(geom),
        )
        for index, geom in enumerate(geoms)
    ]
    return fm.SceneUpdate(entities=entities)


def transforms(truth: dict[str, Any], tick: int) -> fm.FrameTransforms | None:
    """world -> each of the truth's points (TF_POINTS) it has, as translations; None if none."""
    stamp, identity = timestamp(tick), fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    found = [
        fm.FrameTransform(
            timestamp=stamp,
            parent_frame_id=WORLD,
            child_frame_id=name,
            translation=_vec(*truth[name]),
            rotation=identity,
        )
        for name in TF_POINTS
        if isinstance(truth.get(name), list | tuple) and len(truth[name]) == 3
    ]
    return fm.FrameTransforms(transforms=found) if found else None


# --- plots ---------------------------------------------------------------------------------


def _number(value: Any) -> float | None:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, int | float) and math.isfinite(value):
        return float(value)
    return None


def _xyz(value: Any, axis: int) -> float | None:
    return _number(value[axis]) if isinstance(value, list | tuple) and len(value) == 3 else None


def _truth_plot(body: dict[str, Any]) -> dict[str, float | None]:
    return {
        "aperture": _number(body.get("aperture")),
        "object_z": _xyz(body.get("object"), 2),
        "hand_z": _xyz(body.get("hand"), 2),
        "tips_mid_z": _xyz(body.get("tips_mid"), 2),
        "object_held": _number(body.get("object_held")),
        "object_lifted": _number(body.get("object_lifted")),
    }


def _node_activations(body: dict[str, Any]) -> dict[str, float | None]:
    return {str(n.get("id")): _number(n.get("activation")) for n in body.get("nodes", []) if isinstance(n, dict)}


def _broadcast_plot(body: dict[str, Any]) -> dict[str, float | None]:
    coalition = body.get("coalition") or {}
    return {
        "activation": _number(coalition.get("activation")),
        "number": _number(body.get("number")),
        **{f"node.{k}": v for k, v in _node_activations(coalition).items()},
    }


def _motor_plot(body: dict[str, Any]) -> dict[str, float | None]:
    return {str(c.get("motor")): _number(c.get("value")) for c in body.get("commands", []) if isinstance(c, dict)}


def _estimate_plot(body: dict[str, Any]) -> dict[str, float | None]:
    hand = body.get("hand")
    return {
        "eta": _number(body.get("eta")),
        "hand_x": _number(hand[0]) if isinstance(hand, list) and len(hand) == 2 else None,
        "hand_z": _number(hand[1]) if isinstance(hand, list) and len(hand) == 2 else None,
        "moves": _number(body.get("moves")),
    }


def _tension_plot(body: dict[str, Any]) -> dict[str, float | None]:
    plans = [p for p in body.get("plans", []) if isinstance(p, dict)]
    return {
        **{str(p.get("plan")): _number(p.get("tension")) for p in plans},
        **{f"{p.get('plan')}.power": _number(p.get("power")) for p in plans},
    }


def _reward_plot(body: dict[str, Any]) -> dict[str, float | None]:
    return {str(u.get("fsm")): _number(u.get("r")) for u in body.get("updates", []) if isinstance(u, dict)}


#: Recorded channel (the key's last segment) -> (plot name, its fields from the body).
PLOTTERS: dict[str, tuple[str, Callable[[dict[str, Any]], dict[str, float | None]]]] = {
    "truth": ("arm", _truth_plot),
    "broadcast": ("broadcast", _broadcast_plot),
    "behavior": ("behavior", lambda body: {"activation": _number(body.get("activation"))}),
    "percept": ("percept", _node_activations),
    "situation": ("situation", _node_activations),
    "motor": ("motor", _motor_plot),
    "estimate": ("estimate", _estimate_plot),
    "priming": ("tension", _tension_plot),
    "learning": ("reward", _reward_plot),
}
LAG_PLOT = f"{PLOTS}/lag"  # each module's tick lag, from its health (kept when the health channels are not)


def plot(message: Message) -> tuple[str, dict[str, float]] | None:
    """(/plots/<name>, flat numeric fields) for a message worth plotting, else None."""
    channel = message.key.rsplit("/", 1)[-1]
    if channel == "health" and isinstance(message.body, dict):
        lag = _number(message.body.get("tick_lag"))
        return LAG_PLOT, {"tick": float(message.tick), **({message.src: lag} if lag is not None else {})}
    if channel not in PLOTTERS or not isinstance(message.body, dict):
        return None
    name, fields = PLOTTERS[channel]
    values = {k: v for k, v in fields(message.body).items() if v is not None}
    return f"{PLOTS}/{name}", {"tick": float(message.tick), **values}


#: The runtime's own channels: how the modules pace and watch each other, not what the mind does. They
#: clutter the app's topic list, so the export and the bridge leave them out unless asked (``--all``).
RUNTIME_CHANNELS = ("manifest", "watermark", "health")


def is_runtime(topic: str) -> bool:
    """True for a module's manifest, watermark or health channel."""
    return topic.rsplit("/", 1)[-1] in RUNTIME_CHANNELS


def is_truth(message: Message) -> bool:
    return message.schema == "ground_truth" and isinstance(message.body, dict)


# --- the file ------------------------------------------------------------------------------


class _Out:
    """The MCAP writer with one channel per topic, registered the first time it is written."""

    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        self.schema_ids: dict[tuple[str, str, bytes], int] = {}
        self.channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}

    def schema(self, name: str, encoding: str, data: bytes) -> int:
        key = (name, encoding, data)
        if key not in self.schema_ids:
            self.schema_ids[key] = self.writer.register_schema(name, encoding, data)
        return self.schema_ids[key]

    def channel(self, topic: str, encoding: str, schema_id: int, metadata: dict[str, str] | None = None) -> int:
        if topic not in self.channels:
            self.channels[topic] = self.writer.register_channel(topic, encoding, schema_id, metadata or {})
        return self.channels[topic]

    def add(self, topic: str, tick: int, data: bytes, sequence: int = 0) -> None:
        sequence = sequence if 0 <= sequence < 2**32 else sequence % 2**32
        self.writer.add_message(self.channels[topic], ns(tick), data, ns(tick), sequence)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def foxglove(self, topic: str, message: Any, tick: int) -> None:
        """A Foxglove well-known message (protobuf, with the schema the SDK declares)."""
        schema = type(message).get_schema()
        self.channel(topic, schema.encoding, self.schema(schema.name, schema.encoding, schema.data))
        self.add(topic, tick, message.encode())

    def plot(self, topic: str, values: dict[str, float], tick: int) -> None:
        data = json.dumps(PLOT_SCHEMA, sort_keys=True).encode()
        self.channel(topic, "json", self.schema("lida.plot", "jsonschema", data))
        self.add(topic, tick, json.dumps(values, separators=(",", ":")).encode())


class SceneSampler:
    """Poses the world's geoms from ground truth, at most once per period of simulated time."""

    def __init__(self, pose: Callable[[dict[str, Any]], list[Any]] | None, period: int) -> None:
        self.pose, self.period, self.last = pose, period, None

    def due(self, tick: int) -> bool:
        return self.pose is not None and (self.last is None or tick - self.last >= self.period)

    def update(self, truth: dict[str, Any], tick: int) -> fm.SceneUpdate:
        self.last = tick
        return scene_update(self.pose(truth), tick)  # type: ignore[misc]


def derived(message: Message, scene: SceneSampler, out: _Out) -> None:
    """The Foxglove messages one recorded message gives: the scene, the frames, its plot."""
    if is_truth(message):
        if scene.due(message.tick):
            out.foxglove(SCENE_TOPIC, scene.update(message.body, message.tick), message.tick)
        tf = transforms(message.body, message.tick)
        if tf is not None:
            out.foxglove(TF_TOPIC, tf, message.tick)
    plotted = plot(message)
    if plotted is not None:
        out.plot(plotted[0], plotted[1], message.tick)


def scene_pose(src: PathLike) -> Callable[[dict[str, Any]], list[Any]]:
    """Scene.pose of the recording's world (the scene module reads which world from its metadata)."""
    from .scene import Scene  # noqa: PLC0415 - MuJoCo is loaded only when a scene is drawn

    return Scene.from_recording(src).pose


def _pose_or_none(src: PathLike) -> Callable[[dict[str, Any]], list[Any]] | None:
    from .scene import SceneError  # noqa: PLC0415

    try:
        return scene_pose(src)
    except SceneError as exc:
        log.warning("no /scene: %s", exc)
        return None


def _copy(src: PathLike, out: _Out, scene: SceneSampler, runtime: bool = False) -> None:
    """Every record of `src` into `out` (the runtime's channels only if `runtime`): schemas, channels and
    messages as JSON, metadata; and what they give."""
    channels: dict[int, Channel] = {}
    schema_ids: dict[int, int] = {0: 0}
    for record in records(src):
        if isinstance(record, Schema):
            schema_ids[record.id] = out.schema(record.name, record.encoding, record.data)
        elif isinstance(record, Channel):
            channels[record.id] = record
            if runtime or not is_runtime(record.topic):
                out.channel(record.topic, "json", schema_ids.get(record.schema_id, 0), dict(record.metadata))
        elif isinstance(record, Metadata):
            out.writer.add_metadata(record.name, dict(record.metadata))
        elif isinstance(record, McapMessage):
            channel = channels[record.channel_id]
            if not runtime and is_runtime(channel.topic) and not channel.topic.endswith("/health"):
                continue
            message = decode_message(channel, record.data)
            if runtime or not is_runtime(channel.topic):
                out.add(channel.topic, message.tick, to_json(message.to_wire()), record.sequence)
            derived(message, scene, out)


def to_foxglove(
    src: PathLike, dst: PathLike, *, scene: bool = True, period: int = SCENE_PERIOD_TICKS, runtime: bool = False
) -> dict[str, int]:
    """Write `dst` for Foxglove from the recording `src`; messages written per topic.

    `scene=False` leaves out /scene (no MuJoCo world needed); /tf and /plots come anyway. So does
    a recording whose world cannot be known (no declaration in its metadata), with a warning.
    `runtime=True` keeps the modules' manifest, watermark and health channels too.
    """
    Path(dst).parent.mkdir(parents=True, exist_ok=True)
    pose = _pose_or_none(src) if scene else None
    with open(dst, "wb") as file:
        writer = Writer(file, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        writer.start(profile="", library=LIBRARY)
        out = _Out(writer)
        _copy(src, out, SceneSampler(pose, period), runtime)
        writer.finish()
    return dict(out.counts)
