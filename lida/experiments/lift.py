"""Chapter 5's lift experiments, run against the live mind: Fig. 19 and Fig. 20, and two conditions beyond them.

Every run is the whole mind (honcho, lockstep, real processes over Zenoh) on a variant of the lift
scenario. The experimenter's schedule (the box's mass in each trial, when it says stop) is written
into the variant; what is measured comes from the recordings: the SMS's estimate of its hand at
every step (``sms/estimate``) against where the simulator has the fingertips (``sim/truth``).

- Fig. 19 (no memory of errors: a plain Kalman filter, eta = 1): blocks of 60 lifts of the 0.2 kg
  box, one stopped after each duration of 6-65 time units; the error of the estimated hand height
  at the stop, by duration.
- Fig. 20 (the memory of errors): for each switching rate, sequences of 30 lifts of the 0.1 or
  0.3 kg box whose mass switches from one lift to the next at that rate, then one lift of the
  heavy box; each sequence a new agent (its memory empty). The error during the last lift, by
  time unit, and the eta it lifted with.
- Beyond the dissertation: the same last lift with eta fixed at 1 (plain Kalman) and with no
  estimation (dead reckoning from the commands). Neither depends on the 30 lifts before it (there
  is nothing they would learn), so each runs as one sequence of heavy lifts and is drawn in every
  panel of Fig. 20 beside the memory's curve.
"""

from __future__ import annotations

import csv
import functools
import json
import math
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from lida.recordings.reader import in_tick_order

from . import lift_causes
from .provenance import SCENARIOS, provenance
from .provenance import line as provenance_line
from .runner import Condition, Run, runs_for
from .trial import example_trial

UNIT = 10  # ticks in one of the chapter's time units: one SMS step (10 ms), one lift move, one estimation step
#: The other reading of "unit": the author's Webots agent steps its world 32 ms at a time
#: (WebotsEnvironment.TIME_STEP; docs/author-agent-ch5-ch6.md). With it the SMS steps, moves and
#: estimates every 32 ticks (``--unit 32``); the rest of the mind keeps its timing.
AUTHOR_UNIT = 32
DURATIONS = list(range(6, 66))  # units; "the first 5 time units" are the initiation, not collected (line 1209)
RATES = (0.9, 0.7, 0.5, 0.3, 0.1)  # Fig. 20 (a)-(e)
LIGHT, BELIEVED, HEAVY = 0.1, 0.2, 0.3  # kg (line 1232)
#: Ticks from a trial's start to the lift's first move (the grasp target's pass through the conscious
#: path, then the grab) and from the stop's showing to the SMS's stop (the stop's pass: 330 or 510 ms,
#: as the attention codelet's and the broadcast's refractory periods fall), measured in lockstep runs
#: of the lift scenario. The experimenter aims its stops with them; the figures bin each lift by the
#: duration the SMS really lifted for. With the 10-tick unit a stop said at a trial's very start
#: arrives after 12-30 units of lifting: no shorter lift can be stopped the conscious way. With the
#: 32-tick unit the SMS's grab takes longer (its steps are 32 ticks) and the same stop arrives
#: after about 2 units (a lockstep block, 2026-12-22: a stop at the start gave a 2-unit lift).
FIRST_MOVE = {UNIT: 210, AUTHOR_UNIT: 356}
STOP_LATENCY = 420
TAIL = 1200  # ticks from the stop's showing to the next trial: the stop arrives, and leaves consciousness
BUILD_UNITS = 40  # duration of the 30 lifts that build the memory
LAST_UNITS = 65  # duration of the last, heavy lift


@dataclass(frozen=True)
class Size:
    """How much of the experiment to run."""

    blocks: int  # Fig. 19 blocks of lifts
    durations: list[int]  # Fig. 19 durations per block (units)
    repetitions: int  # Fig. 20 sequences per switching rate
    building: int  # lifts that build the memory before the heavy one
    rates: tuple[float, ...] = RATES
    causes: int = 20  # lifts of the believed mass per cause of the overestimation (lift_causes)
    cause_set: tuple[str, ...] = tuple(lift_causes.CAUSES)  # which models are run (lift_causes.CAUSES)
    unit: int = UNIT  # ticks per time unit: the SMS's step


FULL = Size(blocks=40, durations=DURATIONS, repetitions=25, building=30)
QUICK = Size(
    blocks=1, durations=list(range(6, 66, 6)), repetitions=2, building=8, rates=(0.9, 0.1), causes=2,
    cause_set=("chapter", "all"),
)


# ----------------------------------------------------------------------------- the experimenter's schedules
def stop_after(units: int, unit: int = UNIT) -> int:
    """Ticks after a trial's start at which to say stop, so that the lift lasts about `units` of `unit` ticks."""
    return max(FIRST_MOVE[unit] + units * unit - STOP_LATENCY, 0)


def switching_masses(rate: float, count: int, rng: np.random.Generator) -> list[float]:
    """`count` masses, light or heavy, switching at round(rate x (count - 1)) of the transitions."""
    switches = round(rate * (count - 1))
    where = set(rng.choice(count - 1, size=switches, replace=False).tolist()) if switches else set()
    masses = [LIGHT if rng.random() < 0.5 else HEAVY]
    for k in range(count - 1):
        masses.append((HEAVY if masses[-1] == LIGHT else LIGHT) if k in where else masses[-1])
    return masses


def _variant(estimation: str, masses: list[float], stops: list[int], unit: int = UNIT) -> dict[str, Any]:
    lift = {"enabled": True, "masses": masses, "stops": stops, "stop_duration": 150, "tail": TAIL}
    return {"sim": {"lift": lift}, "sms": {"estimation": {"kind": estimation}, **_sms_step(unit)}}


def _sms_step(unit: int) -> dict[str, Any]:
    """The SMS's period for a unit of `unit` ticks (nothing to change for the scenario's own 10)."""
    return {} if unit == UNIT else {"period": unit}


def _ticks(stops: list[int]) -> int:
    return sum(s + TAIL for s in stops) + 10


def conditions(size: Size, seed: int = 0) -> list[Condition]:
    """Every run of the experiment, in order."""
    rng = np.random.default_rng(seed)
    runs = []
    for b in range(size.blocks):  # Fig. 19: each block's durations in a shuffled order
        order = [int(d) for d in rng.permutation(size.durations)]
        stops = [stop_after(d, size.unit) for d in order]
        overlay = _variant("kalman", [BELIEVED], stops, size.unit)
        runs.append(Condition(f"fig19_block{b:02d}", overlay, ticks=_ticks(stops), seed=seed + b, base="lift"))
    build, last = stop_after(BUILD_UNITS, size.unit), stop_after(LAST_UNITS, size.unit)
    for rate in size.rates:
        for k in range(size.repetitions):
            masses = switching_masses(rate, size.building, rng) + [HEAVY]
            stops = [build] * size.building + [last]
            name = f"fig20_rate{round(rate * 100):02d}_{k:02d}"
            overlay = _variant("memory", masses, stops, size.unit)
            runs.append(Condition(name, overlay, _ticks(stops), seed + 1000 + k, "lift"))
    for kind in ("kalman", "none"):  # beyond the text: what the memory changes
        stops = [last] * size.repetitions
        name = f"fig20_{kind}"
        runs.append(Condition(name, _variant(kind, [HEAVY], stops, size.unit), _ticks(stops), seed + 2000, "lift"))
    if size.causes:  # beyond the text: what each omission of the internal model adds to the error
        ticks = _ticks([last] * size.causes)
        runs.extend(
            lift_causes.conditions(size.causes, last, TAIL, ticks, seed, BELIEVED, _sms_step(size.unit), size.cause_set)
        )
    return runs


# ----------------------------------------------------------------------------- reading a run
@dataclass
class Lift:
    """One trial of a run: its box, its eta, the error at every unit, and at the stop."""

    trial: int
    mass: float | None
    eta: float | None = None
    errors: dict[int, float] = field(default_factory=dict)  # unit -> estimated minus actual height (m)
    stop_units: int | None = None
    stop_error: float | None = None  # at the stop, against the simulator's truth
    shown_error: float | None = None  # at the stop, against what the experimenter showed (what the memory got)


@functools.cache
def lifts(recording: Path) -> list[Lift]:
    """The trials of a lift recording, in order (read once per recording: the figures share them)."""
    truth: dict[int, dict[str, Any]] = {}
    estimates = []
    for m in in_tick_order(recording):
        if m.key.endswith("/sim/truth"):
            truth[m.tick] = m.body
        elif m.key.endswith("/sms/estimate"):
            estimates.append(m.body)
    found: dict[int, Lift] = {}
    for e in estimates:
        t = truth.get(int(e["frame_tick"]))
        if t is None or "tips_mid" not in t:
            continue
        trial = int(t.get("trial", 0))
        lift = found.setdefault(trial, Lift(trial, t.get("object_mass")))
        lift.eta = float(e["eta"])
        error = float(e["hand"][1]) - float(t["tips_mid"][2])
        if not e["stopped"] and e["moves"] > 0 and "stop" not in e:
            lift.errors.setdefault(int(e["moves"]), error)
        if "stop" in e and lift.stop_units is None:
            lift.stop_units, lift.stop_error = int(e["stop"]["moves"]), error
            lift.shown_error = e["stop"]["error"]
    return [found[k] for k in sorted(found)]


def mean_band(values: list[float]) -> tuple[float, float, int]:
    """Mean and the half-width of its 95 % confidence band (normal approximation), and the count."""
    n = len(values)
    if n == 0:
        return math.nan, math.nan, 0
    mean = float(np.mean(values))
    half = 1.96 * float(np.std(values, ddof=1)) / math.sqrt(n) if n > 1 else math.nan
    return mean, half, n


# ----------------------------------------------------------------------------- the stop's way through the mind
#: The stages of the conscious stop path (line 1213), in order: where the stop is first seen in each module's
#: output after the experimenter shows it. Each stage's latency is the ticks from the stage before.
STOP_STAGES = ("shown", "sensory_memory", "perception", "workspace", "global_workspace", "procedural", "sms")


def _has_stop(module: str, channel: str, body: dict[str, Any]) -> bool:
    """Whether this message is the stop reaching `module` (its own output)."""
    if (module, channel) == ("sensory_memory", "features"):
        return float((body.get("features") or {}).get("stop", 0.0)) > 0.0
    if (module, channel) in (("perception", "percept"), ("workspace", "situation")):
        return any(n.get("id") == "stop" for n in body.get("nodes", []))
    if (module, channel) == ("global_workspace", "broadcast"):
        return any(n.get("id") == "stop" for n in (body.get("coalition") or {}).get("nodes", []))
    if (module, channel) == ("procedural", "behavior"):
        return body.get("action") == "stop"
    if (module, channel) == ("sms", "motor"):
        return body.get("module") == "stop"
    return False


def stop_paths(messages: Iterable[Any]) -> list[dict[str, int]]:
    """Each stop's tick at every stage of ``STOP_STAGES``, from a run's messages in tick order.

    A stop is shown when the experimenter's ``stop_shown`` turns on; a stage is the first message of that
    module after the stage before it that carries the stop. A stop whose way was not finished is left out.
    """
    paths: list[dict[str, int]] = []
    current: dict[str, int] | None = None
    was_shown = False
    for m in messages:
        module, channel = m.key.split("/")[2:4]
        if (module, channel) == ("sim", "truth"):
            shown = bool(m.body.get("stop_shown"))
            if shown and not was_shown:
                current = {"shown": m.tick}
            was_shown = shown
            continue
        if current is None:
            continue
        stage = STOP_STAGES[len(current)]
        if module == stage and _has_stop(module, channel, m.body):
            current[stage] = m.tick
            if len(current) == len(STOP_STAGES):
                paths.append(current)
                current = None
    return paths


@functools.cache
def recorded_stop_paths(recording: Path) -> list[dict[str, int]]:
    """``stop_paths`` of a recording (read once per recording)."""
    return stop_paths(in_tick_order(recording))


def stop_latency(paths: list[dict[str, int]]) -> dict[str, Any]:
    """The mean ticks each stage added, and the whole way's mean, shortest and longest."""
    if not paths:
        return {"stops": 0}
    stages = {b: round(float(np.mean([p[b] - p[a] for p in paths])), 1) for a, b in zip(STOP_STAGES, STOP_STAGES[1:],
                                                                                           strict=False)}
    whole = [p["sms"] - p["shown"] for p in paths]
    return {"stops": len(paths), "stages": stages, "mean": round(float(np.mean(whole)), 1), "shortest": min(whole),
            "longest": max(whole)}


# ----------------------------------------------------------------------------- the shape of Fig. 19
#: "The error peaks in the first part of the movement (at virtual time 23), and then goes down" (line 1221).
#: The chapter gives the peak's unit, not the sizes; these are ours, stated before any run was judged:
PEAK_UNIT = 23  # the chapter's
EARLY = 35  # units: the first part of the 6-65 range (its first half)
RISE = 0.10  # the peak is at least 10 % above the curve's start (a rise to it, not a curve that starts high)
DECLINE = 0.20  # the curve ends at least 20 % below the peak (it goes down, not flat after a bump)
SMOOTH = 5  # units: a centred running mean, so that one noisy unit is not a peak


def early_peak(units: list[int], means: list[float]) -> dict[str, Any]:
    """Whether a curve (mean error by unit) rises to an early peak and then declines, as Fig. 19 does.

    On the running mean over ``SMOOTH`` units: the peak must be at a unit <= ``EARLY``, at least ``RISE``
    (relative) above the first value, and the last value at least ``DECLINE`` below it. A rising curve
    (its peak at the end) and a flat one (no rise, no decline) both fail.
    """
    if len(units) < SMOOTH or len(units) != len(means):
        why = f"too few units ({len(units)}) to judge a shape"
        return {"holds": False, "chapter_peak_units": PEAK_UNIT, "why": why}
    values = np.array(means, dtype=float)
    kernel = np.ones(SMOOTH) / SMOOTH
    padded = np.pad(values, SMOOTH // 2, mode="edge")
    smooth = np.convolve(padded, kernel, mode="valid")
    k = int(np.argmax(smooth))
    peak, first, last = float(smooth[k]), float(smooth[0]), float(smooth[-1])
    scale = abs(peak) if peak != 0 else 1.0
    rise, decline = (peak - first) / scale, (peak - last) / scale
    holds = units[k] <= EARLY and rise >= RISE and decline >= DECLINE
    return {"holds": bool(holds), "peak_units": int(units[k]), "peak_mm": _mm(peak), "rise": round(rise, 3),
            "decline": round(decline, 3), "chapter_peak_units": PEAK_UNIT,
            "why": f"smoothed peak at unit {units[k]} (the chapter's {PEAK_UNIT}; early: <= {EARLY}), "
                   f"{rise:.0%} above the start (>= {RISE:.0%}), the end {decline:.0%} below it (>= {DECLINE:.0%})"}


# ----------------------------------------------------------------------------- the figures
def fig19(runs: list[Run]) -> dict[str, Any]:
    """The error at the stop by duration (units 6-65): overestimated? where does it peak?"""
    by_units: dict[int, list[float]] = defaultdict(list)
    steps: dict[int, list[float]] = defaultdict(list)  # every step of every lift, not only at its stop
    shown_gap = 0.0
    for run in runs:
        for lift in lifts(run.recording):
            for unit, error in lift.errors.items():
                if unit <= DURATIONS[-1]:
                    steps[unit].append(error)
            if lift.stop_units is None or lift.stop_error is None or lift.stop_units < DURATIONS[0]:
                continue
            by_units[lift.stop_units].append(lift.stop_error)
            if lift.shown_error is not None:
                shown_gap = max(shown_gap, abs(lift.shown_error - lift.stop_error))
    units = sorted(u for u in by_units if u <= DURATIONS[-1])
    rows = [(u, *mean_band(by_units[u])) for u in units]
    pairs = sum(r[3] for r in rows)
    means = [r[1] for r in rows]
    out: dict[str, Any] = {
        "pairs": pairs,
        "stop_latency": stop_latency([p for run in runs for p in recorded_stop_paths(run.recording)]),
        "by_units": [{"units": u, "mean_mm": _mm(m), "band_mm": _mm(h), "n": n} for u, m, h, n in rows],
    }
    if steps:
        trajectory = [(u, float(np.mean(steps[u]))) for u in sorted(steps)]
        top = max(trajectory, key=lambda t: t[1])
        out["during_lift"] = {
            "peak_units": top[0],
            "peak_mm": _mm(top[1]),
            "by_units": [{"units": u, "mean_mm": _mm(m), "n": len(steps[u])} for u, m in trajectory],
            "shape": early_peak([u for u, _ in trajectory if u >= DURATIONS[0]],
                                [m for u, m in trajectory if u >= DURATIONS[0]]),
        }
    if rows:
        everything = [e for u in units for e in by_units[u]]
        peak = int(np.argmax(means))
        out.update(
            durations_reached=[units[0], units[-1]],
            mean_error_mm=_mm(float(np.mean(everything))),
            share_overestimated=round(float(np.mean([e > 0 for e in everything])), 3),
            peak_units=units[peak],
            peak_mm=_mm(means[peak]),
            last_mm=_mm(means[-1]),
            shown_minus_truth_max_mm=_mm(shown_gap),
            shape=early_peak(units, means),
        )
    return out


def fig20(runs: list[Run]) -> dict[str, Any]:
    """The last (heavy) lift of every sequence, by switching rate: its error by unit and its eta."""
    curves: dict[str, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    etas: dict[str, list[float]] = defaultdict(list)
    for run in runs:
        name = run.condition.name
        found = lifts(run.recording)
        if name.startswith("fig20_rate"):
            key, chosen = name.split("_")[1], found[-1:]  # the heavy lift after the 30
            memory = [(lift.mass, lift.shown_error) for lift in found[:-1]]
            etas[key + "_sign_agrees"].append(_agreement(memory))
        else:
            key, chosen = name.split("_", 1)[1], found
        for lift in chosen:
            if lift.mass != HEAVY:
                continue
            for unit, error in lift.errors.items():
                curves[key][unit].append(error)
            if lift.eta is not None:
                etas[key].append(lift.eta)
    out: dict[str, Any] = {}
    for key, by_unit in curves.items():
        units = sorted(by_unit)
        rows = [(u, *mean_band(by_unit[u])) for u in units]
        means = [r[1] for r in rows]
        peak = int(np.argmax(means)) if means else 0
        out[key] = {
            "lifts": max((r[3] for r in rows), default=0),
            "eta_mean": round(float(np.mean(etas[key])), 3) if etas[key] else None,
            "mean_abs_error_mm": _mm(float(np.mean(np.abs(means)))) if means else None,
            "peak_units": units[peak] if units else None,
            "peak_mm": _mm(means[peak]) if means else None,
            "last_mm": _mm(means[-1]) if means else None,
            "by_units": [{"units": u, "mean_mm": _mm(m), "band_mm": _mm(h), "n": n} for u, m, h, n in rows],
        }
        if etas.get(key + "_sign_agrees"):
            out[key]["error_sign_follows_mass"] = round(float(np.mean(etas[key + "_sign_agrees"])), 3)
    return out


def _agreement(memory: list[tuple[float | None, float | None]]) -> float:
    """Share of the memory-building lifts whose error had the sign the box's mass predicts (heavy: +)."""
    signs = [(m == HEAVY) == (e > 0) for m, e in memory if m is not None and e is not None and e != 0]
    return float(np.mean(signs)) if signs else math.nan


def _mm(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else round(value * 1000, 4)


def statements(f19: dict[str, Any], f20: dict[str, Any]) -> list[dict[str, Any]]:
    """The chapter's statements beside what the runs show; `holds` says whether ours agrees in direction."""
    rows: list[dict[str, Any]] = []
    if "durations_reached" in f19:
        first, last = f19["durations_reached"]
        way = f19.get("stop_latency") or {}
        stages = ", ".join(f"{stage} +{ticks}" for stage, ticks in (way.get("stages") or {}).items())
        because = (f"; the stop's way takes {way['mean']} ticks on average (shortest {way['shortest']}): {stages}"
                   if way.get("stops") else "")
        rows.append(
            _row(
                "Fig. 19",
                "stops at 6-65 units, 2,400 pairs",
                f"stops at {first}-{last} units (of those aimed at 6-65), {f19['pairs']} pairs{because}",
                first <= DURATIONS[0] and last >= DURATIONS[-1] and f19["pairs"] >= 2400,
            )
        )
    if "mean_error_mm" in f19:
        rows.append(
            _row(
                "Fig. 19",
                "the hand location is overestimated",
                f"mean error {f19['mean_error_mm']} mm, {f19['share_overestimated']:.0%} of the stops over",
                f19["mean_error_mm"] > 0,
            )
        )
        during = f19.get("during_lift")
        if during and "shape" in during:
            rows.append(
                _row(
                    "Fig. 19",
                    "(during the lifts) the error rises to an early peak and then goes down",
                    f"{during['shape']['why']}",
                    during["shape"]["holds"],
                )
            )
        shape = f19.get("shape") or early_peak([], [])
        rows.append(
            _row(
                "Fig. 19",
                f"the error rises to an early peak (at unit {PEAK_UNIT}) and then goes down",
                shape["why"],
                shape["holds"],
            )
        )
    rates = sorted((k for k in f20 if k.startswith("rate")), key=lambda k: int(k[4:]))
    if len(rates) >= 2:
        errors = [f20[k]["mean_abs_error_mm"] for k in rates]
        ordered = all(a <= b for a, b in zip(errors, errors[1:], strict=False))
        text = ", ".join(f"{int(k[4:])} %: {e} mm" for k, e in zip(rates, errors, strict=True))
        rows.append(_row("Fig. 20", "the lower the switching rate, the smaller the error",
                         f"{text} (measured; the order of the curves is the filter's once eta is ordered)", ordered))
        low, high = f20[rates[0]]["eta_mean"], f20[rates[-1]]["eta_mean"]
        rows.append(
            _row(
                "Fig. 20",
                "eta near 1.5 at 10 % switching and near 0.5 at 90 %",
                f"eta {low} at {int(rates[0][4:])} %, {high} at {int(rates[-1][4:])} % (by construction: Eq. 17-18 "
                f"on the errors' signs, which the physics gives)",
                low is not None and high is not None and low > 1.25 and high < 0.75,
            )
        )
        top = f20[rates[-1]]
        rows.append(
            _row(
                "Fig. 20",
                "at 90 % the error rises without the later decline",
                f"peak {top['peak_mm']} mm at unit {top['peak_units']}, last {top['last_mm']} mm",
                top["last_mm"] is not None and top["last_mm"] >= 0.9 * top["peak_mm"],
            )
        )
    return rows


def _row(figure: str, chapter: str, ours: str, holds: bool) -> dict[str, Any]:
    return {"figure": figure, "chapter": chapter, "ours": ours, "holds": bool(holds)}


def table(summary: dict[str, Any]) -> str:
    """The chapter's statements beside ours, as text."""
    lines = [f"{'figure':8s} {'holds':5s}  {'the chapter says':62s} this run", "-" * 130]
    if "provenance" in summary:
        lines.insert(0, provenance_line("lift", summary["provenance"]))
    for r in summary["statements"]:
        lines.append(f"{r['figure']:8s} {'yes' if r['holds'] else 'NO':5s}  {r['chapter']:62s} {r['ours']}")
    lines.extend(lift_causes.lines(summary.get("causes") or {}))
    return "\n".join(lines) + "\n"


def _plot(f19: dict[str, Any], f20: dict[str, Any], out: Path, unit: int = UNIT) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = f19.get("by_units", [])
    if rows:
        fig, ax = plt.subplots(figsize=(6.5, 4))
        u = [r["units"] for r in rows]
        m = np.array([r["mean_mm"] for r in rows], dtype=float)
        h = np.array([r["band_mm"] if r["band_mm"] is not None else 0.0 for r in rows], dtype=float)
        ax.fill_between(u, m - h, m + h, alpha=0.25, label="95 % confidence band")
        ax.plot(u, m, "o-", ms=3, label=f"at the stop: mean of {f19['pairs']} stops")
        during = f19.get("during_lift", {}).get("by_units", [])
        if during:
            ax.plot(
                [r["units"] for r in during],
                [r["mean_mm"] for r in during],
                "--",
                color="0.4",
                label="during the lifts: every step of every lift (beyond the text)",
            )
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xlabel(f"duration of the lift (time units of {unit} ms)")
        ax.set_ylabel("estimated minus actual hand height (mm)")
        ax.set_title("Fig. 19: estimation error at the stop, plain Kalman filter (0.2 kg, believed 0.2 kg)", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.savefig(out / "fig19.png", dpi=130, bbox_inches="tight")
        plt.close(fig)
    rates = sorted((k for k in f20 if k.startswith("rate")), key=lambda k: -int(k[4:]))
    if rates:
        fig, axes = plt.subplots(1, len(rates), figsize=(3.2 * len(rates), 3.6), sharey=True, squeeze=False)
        for ax, key, letter in zip(axes[0], rates, "abcde", strict=False):
            for name, style in ((key, "-"), ("kalman", "--"), ("none", ":")):
                if name not in f20:
                    continue
                rows = f20[name]["by_units"]
                label = {
                    key: f"memory of errors (eta {f20[key]['eta_mean']})",
                    "kalman": "eta fixed at 1",
                    "none": "no estimation",
                }[name]
                ax.plot([r["units"] for r in rows], [r["mean_mm"] for r in rows], style, label=label)
            ax.axhline(0, color="k", lw=0.6)
            ax.set_title(f"({letter}) switching rate {int(key[4:])} %", fontsize=9)
            ax.set_xlabel("time unit of the heavy lift")
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel("estimated minus actual hand height (mm)")
        axes[0][0].legend(fontsize=7)
        fig.suptitle("Fig. 20: the 0.3 kg lift after 30 lifts of 0.1 or 0.3 kg (believed 0.2 kg)", fontsize=10)
        fig.savefig(out / "fig20.png", dpi=130, bbox_inches="tight")
        plt.close(fig)


def _write_csv(runs: list[Run], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["condition", "trial", "mass_kg", "eta", "unit", "error_m", "at_stop"])
        for run in runs:
            for lift in lifts(run.recording):
                for unit, error in sorted(lift.errors.items()):
                    w.writerow([run.condition.name, lift.trial, lift.mass, lift.eta, unit, error, 0])
                if lift.stop_units is not None:
                    w.writerow(
                        [run.condition.name, lift.trial, lift.mass, lift.eta, lift.stop_units, lift.stop_error, 1]
                    )


def analyse(runs: list[Run], out: Path, unit: int = UNIT) -> dict[str, Any]:
    """Figures, CSV and summary from the recordings."""
    f19 = fig19([r for r in runs if r.condition.name.startswith("fig19")])
    f20 = fig20([r for r in runs if r.condition.name.startswith("fig20")])
    causes = lift_causes.analyse([r for r in runs if r.condition.name.startswith("cause_")], lifts, DURATIONS[-1])
    summary = {"unit_ticks": unit, "fig19": f19, "fig20": f20, "statements": statements(f19, f20),
               "causes": causes, "provenance": provenance(SCENARIOS / "lift.toml")}
    _plot(f19, f20, out, unit)
    lift_causes.plot(causes, out, unit)
    _write_csv(runs, out / "lifts.csv")
    example_trial([r for r in runs if r.condition.name.startswith("fig19")] or runs, out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "summary.txt").write_text(table(summary))
    return summary


def main(
    out: Path,
    quick: bool,
    seed: int = 0,
    port: int = 7600,
    replot: bool = False,
    blocks: int | None = None,
    repetitions: int | None = None,
    jobs: int = 1,
    unit: int = UNIT,
    fresh: bool = False,
) -> int:
    """Run the lift experiments (or, with replot, reuse their recordings) and write their outputs into `out`."""
    size = QUICK if quick else FULL
    size = replace(size, blocks=blocks or size.blocks, repetitions=repetitions or size.repetitions, unit=unit)
    todo = conditions(size, seed)
    runs = runs_for(todo, out, port, replot, jobs, resume=not fresh)
    summary = analyse(runs, out, unit)
    print(table(summary))
    print(f"figures, CSV, recordings and summary in {out}")
    return 0
