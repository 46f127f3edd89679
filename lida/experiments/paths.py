"""What Fig. 12-14 draw beside the tips' paths: what the hand met, and the points the text names.

The scenery (the floor, a pedestal, a barrier, the object) is read from the condition's world as
the simulator built it, so a figure shows exactly what the hand met. The points of Fig. 12 (line
916-917: "the hand descends from point a, and then traverses points b, c, and d exploring for the
object ... The grippers reach the object at point e and finally carry it back to point a") are
found in each trial's recording from what the SMS did and what the world measured, never placed
by hand.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .measures import GripTrace

#: Fig. 12's points, in the order the hand meets them, with what marks each in a recording.
POINTS: tuple[tuple[str, str], ...] = (
    ("a", "descends from here (and is carried back here)"),  # the trial's first descend command
    ("b", "touches the ground: a small bounce"),  # the first bounce after a
    ("c", "the skim ends: the object is in front"),  # the first approach (diagonal, extend, over) after b
    ("d", "lifted above it, extends"),  # the first extend after the first lift (over) after c
    ("e", "the grippers reach the object"),  # the first frame the object is held after d
)
APPROACH = ("diagonal", "extend", "over")


@dataclass(frozen=True)
class Box:
    """A box of the world seen from the side (x-z plane), m."""

    name: str
    x: float  # centre
    z: float
    half_x: float
    half_z: float


@dataclass
class Truths:
    """Per ground-truth frame (in tick order, as ``GripTrace.ticks``): the trial, the base's and the object's x."""

    trial: list[int]
    base_x: list[float | None]
    object_x: list[float | None]


def truths(recording: Path) -> Truths:
    """The trial counter and the robot base's position of every ground-truth frame."""
    from lida.recordings.reader import in_tick_order

    out = Truths([], [], [])
    for m in in_tick_order(recording):
        if m.key.endswith("/sim/truth"):
            out.trial.append(int(m.body.get("trial", 0)))
            base = m.body.get("base")  # recordings from before the base could move have none
            out.base_x.append(float(base[0]) if base else None)
            thing = m.body.get("object")
            out.object_x.append(float(thing[0]) if thing else None)
    return out


def scenery(overlay: dict[str, Any]) -> tuple[list[Box], Box | None]:
    """(the fixed boxes standing on the floor, the object where the world puts it) of a condition."""
    import mujoco

    from sim.world import OBJECT_BODY, OBJECT_GEOM, WORLDS_DIR, ObjectOverrides, build_model

    sim = overlay.get("sim", {})
    objects = dict(sim.get("objects", {}))
    if "pos" in objects:
        objects["pos"] = tuple(objects["pos"])
    model = build_model(WORLDS_DIR / sim.get("world", "grip.xml"), ObjectOverrides(**objects))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    fixed = []
    for g in range(model.ngeom):
        if model.geom_bodyid[g] == 0 and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            (x, _, z), (hx, _, hz) = data.geom_xpos[g], model.geom_size[g]
            fixed.append(Box(model.geom(g).name, float(x), float(z), float(hx), float(hz)))
    thing = None
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY) >= 0:
        x, _, z = data.xpos[model.body(OBJECT_BODY).id]
        hx, _, hz = model.geom(OBJECT_GEOM).size
        thing = Box("object", float(x), float(z), float(hx), float(hz))
    return fixed, thing


def trial_ranges(trial_of: list[int], ticks: list[int]) -> dict[int, tuple[int, int]]:
    """First and last truth tick of each trial."""
    out: dict[int, tuple[int, int]] = {}
    for tick, trial in zip(ticks, trial_of, strict=True):
        first, _ = out.get(trial, (tick, tick))
        out[trial] = (first, tick)
    return out


def tip_at(trace: GripTrace, tick: int) -> tuple[float, float]:
    """The tips' (x, z) in the last truth frame at or before `tick` (what the SMS had sensed)."""
    i = max(bisect_right(trace.ticks, tick) - 1, 0)
    return trace.tip_x[i], trace.tip_z[i]


def first_module(trace: GripTrace, names: tuple[str, ...], after: int | None, until: int) -> int | None:
    """The tick the arm first took a command from one of `names`, from `after` to `until`."""
    if after is None:
        return None
    return next((t for t, m in trace.modules if after <= t <= until and m in names), None)


def points(trace: GripTrace, first: int, last: int) -> dict[str, int]:
    """The ticks of Fig. 12's points a-e in the trial [first, last] (a point not reached is left out)."""
    a = first_module(trace, ("descend",), first, last)
    b = first_module(trace, ("bounce",), a, last)
    c = first_module(trace, APPROACH, b, last)
    d = first_module(trace, ("extend",), first_module(trace, ("over",), c, last), last)
    e = None
    if d is not None:
        e = next((t for t, h in zip(trace.ticks, trace.held, strict=True) if d <= t <= last and h), None)
    return {k: v for k, v in zip("abcde", (a, b, c, d, e), strict=True) if v is not None}


def pushed(truths: Truths, ticks: list[int], first: int, grip: int, tolerance: float = 0.002) -> float | None:
    """How far (m) the object had moved along x from where the trial found it when the grip closed on it;
    None if it moved less than `tolerance` (the hand met it without shoving it)."""
    start, end = bisect_right(ticks, first) - 1, bisect_right(ticks, grip) - 1
    x0, x1 = truths.object_x[max(start, 0)], truths.object_x[max(end, 0)]
    if x0 is None or x1 is None or abs(x1 - x0) < tolerance:
        return None
    return round(x1 - x0, 4)


def spread(values: list[float]) -> float | None:
    """Sample standard deviation (m), rounded to 0.01 mm; None under two values."""
    return round(float(np.std(values, ddof=1)), 5) if len(values) > 1 else None


def draw_scenery(ax: Any, fixed: list[Box], thing: Box | None, *, object_label: str = "the object",
                 object_style: str = "solid") -> None:
    """The floor, the fixed boxes and the object, under the paths."""
    from matplotlib.patches import Rectangle

    ax.axhline(0.0, color="0.35", lw=1.2, zorder=1)
    ax.axhspan(-0.01, 0.0, color="0.85", zorder=0)
    for box in fixed:
        ax.add_patch(Rectangle((box.x - box.half_x, box.z - box.half_z), 2 * box.half_x, 2 * box.half_z,
                               facecolor="tan", edgecolor="saddlebrown", lw=0.8, zorder=1,
                               label=f"the {box.name}"))
    if thing is not None:
        dashed = object_style == "dashed"
        ax.add_patch(Rectangle((thing.x - thing.half_x, thing.z - thing.half_z), 2 * thing.half_x,
                               2 * thing.half_z, facecolor="none" if dashed else "mediumseagreen",
                               alpha=1.0 if dashed else 0.55, edgecolor="seagreen", lw=0.9,
                               ls="--" if dashed else "-", zorder=1, label=object_label))


def mark(ax: Any, xz: tuple[float, float], label: str, offset: tuple[float, float] = (6, 6)) -> None:
    """A labelled point on a path."""
    ax.plot(*xz, "o", ms=4, color="k", zorder=4)
    ax.annotate(label, xz, xytext=offset, textcoords="offset points", fontsize=8, zorder=5,
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "0.6", "lw": 0.5, "alpha": 0.85})
