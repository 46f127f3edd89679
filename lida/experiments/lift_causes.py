"""Why the hand is overestimated at the believed mass: each of the internal model's omissions, one at a time.

Chapter 5's internal model (A = B = I, and the load's droop of the velocity servos) leaves out
three things the world's arm has: the joints' inertia (a servo takes I / kv to reach a new speed),
their viscous damping, and the hand's tilt (the load's pull on joint3). Each condition is a run of
the whole mind lifting the 0.2 kg box it believes it holds, under a plain Kalman filter, with the
SMS's model given one of them (``[sms] estimation.servos``), all of them, or none (the chapter's).
The values given are the world's own, read from its MuJoCo model at the lift's start pose, so a
condition's error is what remains once the model knows that part of the arm; its share is how much
of the chapter's model's error it removes.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from services.runtime.paths import ROOT

from .runner import Condition, Run

#: The conditions: what the SMS's internal model is given, beyond the chapter's.
CAUSES = {
    "chapter": (),
    "acceleration": ("inertia",),
    "damping": ("damping",),
    "tilt": ("tilt",),
    "all": ("inertia", "damping", "tilt"),
}
FROM_UNIT = 6  # the chapter's first collected unit (line 1209)


def world_servos(world: Path = ROOT / "sim" / "worlds" / "grip.xml") -> dict[str, Any]:
    """The arm's joint inertias (the mass matrix's diagonal, armature included; kg m^2) and damping at the lift's start.

    Read from the world, so the model is given what the simulator integrates (the joints'
    coupling, the matrix's off-diagonal, stays out: each servo is modelled alone).
    """
    import mujoco

    from sim.experimenter import LiftTrials
    from sim.kinematics import ik_hand_down
    from sim.world import ArmDrive, GripWorld

    arm = GripWorld(world, None, ArmDrive(drive="velocity", gravity_compensation=True))
    q = ik_hand_down(arm.geometry, *LiftTrials().start)
    arm.reset({"joint1": q[0], "joint2": q[1], "joint3": q[2], "gripper": LiftTrials().aperture})
    m, d = arm.model, arm.data
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    dofs = [int(m.jnt_dofadr[m.joint(j).id]) for j in ("joint1", "joint2", "joint3")]
    return {
        "inertia": [round(float(full[i, i]), 6) for i in dofs],
        "damping": [float(m.dof_damping[i]) for i in dofs],
    }


def overlay(
    cause: str, servos: dict[str, Any], masses: list[float], lift: dict[str, Any], sms: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The variant of the lift scenario for one cause: a plain Kalman filter, the model given `cause`'s parts."""
    given: dict[str, Any] = {}
    for part in CAUSES[cause]:
        given[part] = True if part == "tilt" else servos[part]
    estimation = {"kind": "kalman", "servos": given}
    return {"sim": {"lift": {**lift, "masses": masses}}, "sms": {**(sms or {}), "estimation": estimation}}


def conditions(
    lifts: int,
    stop: int,
    tail: int,
    ticks: int,
    seed: int,
    mass: float,
    sms: dict[str, Any] | None = None,
    causes: tuple[str, ...] = tuple(CAUSES),
) -> list[Condition]:
    """One run per cause, `lifts` lifts of the believed mass, each stopped `stop` ticks after its start."""
    servos = world_servos()
    lift = {"enabled": True, "stops": [stop] * lifts, "stop_duration": 150, "tail": tail}
    return [
        Condition(f"cause_{cause}", overlay(cause, servos, [mass], lift, sms), ticks, seed + 3000, "lift")
        for cause in causes
    ]


def analyse(runs: list[Run], read_lifts: Any, last_unit: int) -> dict[str, Any]:
    """Per cause: the mean error over units 6-`last_unit` of every lift and at the stops, and its share."""
    out: dict[str, Any] = {}
    for run in runs:
        cause = run.condition.name.removeprefix("cause_")
        by_unit: dict[int, list[float]] = defaultdict(list)
        stops = []
        for lift in read_lifts(run.recording):
            for unit, error in lift.errors.items():
                if FROM_UNIT <= unit <= last_unit:
                    by_unit[unit].append(error)
            if lift.stop_error is not None:
                stops.append(lift.stop_error)
        means = [float(np.mean(by_unit[u])) for u in sorted(by_unit)]
        out[cause] = {
            "lifts": len(stops),
            "mean_mm": _mm(float(np.mean(means))) if means else None,
            "at_stop_mm": _mm(float(np.mean(stops))) if stops else None,
            "by_units": [{"units": u, "mean_mm": _mm(float(np.mean(by_unit[u])))} for u in sorted(by_unit)],
        }
    base = (out.get("chapter") or {}).get("mean_mm")
    for cause, row in out.items():
        if base and row["mean_mm"] is not None and cause != "chapter":
            row["share"] = round((base - row["mean_mm"]) / base, 3)
    return out


def lines(causes: dict[str, Any]) -> list[str]:
    """The summary's lines: each cause's error and share."""
    if "chapter" not in causes:
        return []
    base = causes["chapter"]
    text = [f"the overestimation at the believed mass (plain Kalman, 0.2 kg): the chapter's model {base['mean_mm']} mm "
            f"over units {FROM_UNIT}+ ({base['at_stop_mm']} mm at the stops, {base['lifts']} lifts)"]
    for cause, row in causes.items():
        if cause != "chapter":
            share = row.get("share")
            text.append(f"  model given {cause}: {row['mean_mm']} mm, at the stops {row['at_stop_mm']} mm "
                        f"(removes {share:.0%} of it)" if share is not None else f"  model given {cause}: no lifts")
    return text


def plot(causes: dict[str, Any], out: Path, unit: int = 10) -> None:
    """overestimation_causes.png: the error during the lifts under each model."""
    if not causes:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for cause, row in causes.items():
        rows = row["by_units"]
        label = f"{cause} ({row['mean_mm']} mm)" + (f", removes {row['share']:.0%}" if "share" in row else "")
        style = "k-" if cause == "chapter" else "-"
        ax.plot([r["units"] for r in rows], [r["mean_mm"] for r in rows], style, label=label)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel(f"time unit of the lift ({unit} ms)")
    ax.set_ylabel("estimated minus actual hand height (mm)")
    ax.set_title("The 0.2 kg lift, believed 0.2 kg: what the internal model is given", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.savefig(out / "overestimation_causes.png", dpi=130, bbox_inches="tight")
    plt.close(fig)


def _mm(value: float) -> float | None:
    return round(value * 1000, 4) if math.isfinite(value) else None
