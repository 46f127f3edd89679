"""Chapter 4's grip experiments, run against the live mind: Fig. 12-15 and a robustness sweep.

Every condition is a run of the whole mind (honcho, lockstep, real processes over Zenoh) on a
variant of the grip scenario. The figures and the summary are drawn from the recordings:
ground truth (the gripper tips, the aperture, whether the object is off the floor) and what
the SMS sent (which subsumption module's command got out, the expectation codelet's findings).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import paths as scene
from .measures import GripTrace, aperture_at_close, aperture_profile, grip_trace, max_aperture_before_close
from .runner import Condition, Run, runs_for
from .trial import example_trial

SPEC = "specification"


@dataclass(frozen=True)
class Size:
    """How much of the experiment to run."""

    consecutive: int  # grips in the Fig. 12 run
    context_runs: int  # executions of the context condition (Fig. 15 c)
    robustness_runs: int  # runs of the jittered sweep


FULL = Size(consecutive=10, context_runs=5, robustness_runs=50)
QUICK = Size(consecutive=2, context_runs=2, robustness_runs=3)
TRIAL_TICKS = 1800  # a grip (about 1.65 s, with its 1 s hold) before the experimenter puts the object back


def conditions(size: Size, seed: int = 0) -> list[Condition]:
    """Every run of the experiment."""
    # Fig. 12: after each grip the experimenter puts the object back exactly where it was (no jitter)
    # and leaves the robot where it is: its base rolls when the arm's reactions push it (arm.xml), so
    # the trials differ only by what the physics did to the base (line 918).
    protocol = {"enabled": True, "hold_ticks": 1000, "placement_jitter": 0.0}
    trials = {"sim": {"trials": protocol}, "sms": {"restart": True}}
    runs = [Condition("fig12_consecutive", trials, ticks=700 + size.consecutive * TRIAL_TICKS, seed=seed)]
    for world in ("pedestal", "barrier", "small"):
        runs.append(Condition(f"world_{world}", {"sim": {"world": f"grip_{world}.xml"}}, ticks=6000, seed=seed))
    # No object to grip: the experimenter takes it away once the grip has been selected (tick 315).
    runs.append(Condition("world_none", {"sim": {"take_away_at": 400}}, ticks=4000, seed=seed))
    runs.append(Condition("fig15_unmodified", {"sms": {SPEC: {"enabled": False}}}, ticks=3500, seed=seed))
    runs.append(Condition("fig15_dorsal", {}, ticks=3500, seed=seed))
    for k in range(size.context_runs):
        runs.append(Condition(f"fig15_context_{k}", {"sms": {SPEC: {"dorsal_association": False}}}, 3500, seed + k))
    runs.append(Condition("fig15_update", {"sms": {"update": {"enabled": True}}}, ticks=3500, seed=seed))
    runs.append(Condition("wide_object", {"sim": {"objects": {"width": 0.04}}}, ticks=3500, seed=seed))
    rng = np.random.default_rng(seed)
    for k in range(size.robustness_runs):
        dx, width = float(rng.uniform(-0.02, 0.02)), float(rng.uniform(0.02, 0.04))
        objects = {"pos": [round(0.26 + dx, 4), 0.0, 0.04], "width": round(width, 4)}  # the 0.08 m box stands
        runs.append(Condition(f"robust_{k:02d}", {"sim": {"objects": objects}}, ticks=4000, seed=seed + k))
    return runs


def _trials(trace: GripTrace, trial_of: list[int]) -> list[tuple[list[float], list[float]]]:
    """The Fig. 12 run cut into its trials (x and z of the tips)."""
    out: dict[int, tuple[list[float], list[float]]] = {}
    for x, z, trial in zip(trace.tip_x, trace.tip_z, trial_of, strict=True):
        xs, zs = out.setdefault(trial, ([], []))
        xs.append(x)
        zs.append(z)
    return [out[k] for k in sorted(out)]


def _plot_paths(ax, paths: list[tuple[list[float], list[float]]], title: str) -> None:  # noqa: ANN001
    for xs, zs in paths:
        ax.plot(xs, zs, lw=0.9)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("height of the gripper tips (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)


#: What each single-run figure marks on its path: (label, the arm module that marks it, or "held" for the
#: grip; where the label goes, in points from the mark).
_MARKS: dict[str, list[tuple[str, str, tuple[int, int]]]] = {
    "world_pedestal": [("b: touches the ground", "bounce", (-40, -18)),
                       ("c: meets the pedestal: uncrash", "uncrash", (10, -14)),
                       ("over it", "over", (-42, 2)), ("e: grips", "held", (8, 4))],
    "world_barrier": [("touches the barrier's top", "bounce", (8, 4)), ("e: grips", "held", (8, 4))],
    "world_small": [("touches the ground", "bounce", (8, 4)), ("grips", "held", (8, 4))],
    "world_none": [("a", "descend", (8, 4)), ("touches the ground", "bounce", (8, 4)),
                   ("c: stuck (egypt)", "egypt", (-80, 16)), ("retracted (hoist, home)", "hoist", (-30, 36))],
}
_OFFSETS = {"a": (-16, 8), "b": (-14, -16), "c": (2, -16), "d": (-16, 8), "e": (8, 4)}


def _fig12(ax: Any, trace: GripTrace, run: Run, grips: int) -> dict[str, Any]:
    """Fig. 12 on `ax`: the trials' paths over the box and the floor, points a-e where they were measured."""
    truths = scene.truths(run.recording)
    completed = max(truths.trial) if truths.trial else 0
    ranges = scene.trial_ranges(truths.trial, trace.ticks)
    shown = [k for k in sorted(ranges) if k < completed][:grips]  # whole trials only, as many as asked
    fixed, thing = scene.scenery(run.condition.overlay)
    box = "the box (2.5 cm deep, 8 cm tall),\nput back in the same place\n(the fingers close on its sides)"
    scene.draw_scenery(ax, fixed, thing, object_label=box)
    _plot_paths(ax, _trials(trace, truths.trial)[: len(shown)], "")
    at: dict[str, list[tuple[float, float]]] = {letter: [] for letter, _ in scene.POINTS}
    shoved: dict[int, float] = {}  # run (1-based) -> how far the box had been pushed when the grip closed
    clean: list[tuple[float, float]] = []  # point e of the runs that met the box where it was put
    for k in shown:
        found = scene.points(trace, *ranges[k])
        for letter, tick in found.items():
            at[letter].append(scene.tip_at(trace, tick))
        moved = scene.pushed(truths, trace.ticks, ranges[k][0], found["e"]) if "e" in found else None
        if moved is not None:
            shoved[k + 1] = moved
        elif "e" in found:
            clean.append(scene.tip_at(trace, found["e"]))
    for letter, _ in scene.POINTS:
        if at[letter]:
            ax.plot([p[0] for p in at[letter]], [p[1] for p in at[letter]], ".", color="k", ms=2.5, zorder=4)
            middle = (float(np.median([p[0] for p in at[letter]])), float(np.median([p[1] for p in at[letter]])))
            scene.mark(ax, middle, letter, _OFFSETS[letter])  # the letter at the trials' median
    starts = [next(b for b, k in zip(truths.base_x, truths.trial, strict=True) if k == trial) for trial in shown]
    bases = [b for b, k in zip(truths.base_x, truths.trial, strict=True) if b is not None and k in shown]
    travel = round(max(bases) - min(bases), 5) if bases else None
    grip_x, grip_z = [p[0] for p in at["e"]], [p[1] for p in at["e"]]
    sd_x, sd_z = scene.spread(grip_x), scene.spread(grip_z)
    jitter = run.condition.overlay["sim"]["trials"]["placement_jitter"]
    ax.set_title(f"Fig. 12: {len(shown)} consecutive grips, composite tip trajectories", fontsize=9)
    key = "\n".join(f"{letter}: {meaning}" for letter, meaning in scene.POINTS)
    ax.text(1.03, 1.0, key, transform=ax.transAxes, va="top", fontsize=8)

    def mm(v: float | None) -> str:
        return "-" if v is None else f"{v * 1000:.2f}"

    note = (f"object put back {'exactly in place' if not jitter else f'within {jitter * 1000:.0f} mm'}; "
            f"the base rolled over {mm(travel)} mm in these runs\n"
            f"grips (e) spread: sd x {mm(sd_x)} mm, z {mm(sd_z)} mm")
    if shoved:
        runs = ", ".join(f"{k} ({v * 1000:+.0f} mm)" for k, v in shoved.items())
        note += (f"\nthe hand pushed the box before gripping it in run {runs};\n"
                 f"the other grips: sd x {mm(scene.spread([p[0] for p in clean]))} mm, "
                 f"z {mm(scene.spread([p[1] for p in clean]))} mm")
    ax.text(1.03, 0.0, note, transform=ax.transAxes, va="bottom", fontsize=8)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 0.6), fontsize=8, frameon=False)
    return {
        "grips_completed": completed,  # in the run; the figure draws the first `trials_plotted`
        "trials_plotted": len(shown),
        "placement_jitter_m": jitter,
        "grip_spread_m": {"x": sd_x, "z": sd_z},  # sd of point e over the trials drawn
        "pushed_before_grip_m": {str(k): v for k, v in shoved.items()},  # run -> how far the box was shoved
        "grip_spread_unpushed_m": {"x": scene.spread([p[0] for p in clean]), "z": scene.spread([p[1] for p in clean])},
        "start_spread_m": {"x": scene.spread([p[0] for p in at["a"]]), "z": scene.spread([p[1] for p in at["a"]])},
        "base_x_at_trial_start_m": [None if b is None else round(b, 5) for b in starts],
        "base_travel_m": travel,  # the range of the base's positions over the trials drawn
        "points_m": {letter: [round(float(np.median([p[i] for p in at[letter]])), 4) for i in (0, 1)]
                     for letter, _ in scene.POINTS if at[letter]},
        "dissertation": "10 consecutive runs: descend, bounce, skim, lift and extend, grip, hoist home; the agent's "
                        "position changes slightly between runs (reactive forces), so the trajectories differ",
    }


def _world_panel(ax: Any, trace: GripTrace, condition: Condition, title: str,
                 compare: GripTrace | None = None) -> None:
    """One run's path over what stood in its world, with the events that explain it marked."""
    fixed, thing = scene.scenery(condition.overlay)
    gone = condition.overlay.get("sim", {}).get("take_away_at", -1)
    if thing is not None:
        size = f"{2 * thing.half_x * 100:.1f} cm deep, {2 * thing.half_z * 100:.1f} cm tall"
        label = f"the object ({size})" if gone < 0 else f"the box, taken away at tick {gone} (the grip had begun)"
        scene.draw_scenery(ax, fixed, thing, object_label=label, object_style="solid" if gone < 0 else "dashed")
    else:
        scene.draw_scenery(ax, fixed, None)
    if compare is not None:
        box = scene.Box("box", 0.26, 0.04, 0.0125, 0.04)
        scene.draw_scenery(ax, [], box, object_label="the 8 cm box, and its grip (dashed)", object_style="dashed")
        ax.plot(compare.tip_x, compare.tip_z, color="0.55", ls="--", lw=0.8)
    _plot_paths(ax, [(trace.tip_x, trace.tip_z)], title)
    after = 0
    for label, what, offset in _MARKS.get(condition.name, []):
        if what == "held":
            tick = next((t for t, h in zip(trace.ticks, trace.held, strict=True) if h and t >= after), None)
        else:
            tick = scene.first_module(trace, (what,), after, trace.ticks[-1] if trace.ticks else 0)
        if tick is not None:
            scene.mark(ax, scene.tip_at(trace, tick), label, offset)
            after = tick
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=7, frameon=False)


def _skim(trace: GripTrace) -> float:
    """How far (m) the tips travelled forward along the floor (under 1 cm) before the grip closed."""
    xs = [x for x, z, held in zip(trace.tip_x, trace.tip_z, trace.held, strict=True) if z < 0.01 and not held]
    return round(max(xs) - min(xs), 4) if xs else 0.0


def _grip_height(trace: GripTrace) -> float | None:
    """The tips' height (m) when the object was first held: how far the hand lifted to reach it."""
    return next((round(z, 4) for z, held in zip(trace.tip_z, trace.held, strict=True) if held), None)


def _uses(trace: GripTrace, module: str) -> bool:
    return any(m == module for _, m in trace.modules)


def analyse(runs: list[Run], out: Path, grips: int = FULL.consecutive) -> dict[str, Any]:
    """Figures, the CSV of raw data and the summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    traces = {r.condition.name: grip_trace(r.recording) for r in runs}
    conditions_by_name = {r.condition.name: r.condition for r in runs}
    _write_csv(traces, out / "grip_traces.csv")
    summary: dict[str, Any] = {}

    runs_by_name = {r.condition.name: r for r in runs}
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    summary["fig12"] = _fig12(ax, traces["fig12_consecutive"], runs_by_name["fig12_consecutive"], grips)
    fig.savefig(out / "fig12_consecutive.png", dpi=130, bbox_inches="tight")
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for ax, world, label in zip(axes, ("pedestal", "barrier"), ("(a) on a pedestal", "(b) behind a barrier"),
                                strict=True):
        _world_panel(ax, traces[f"world_{world}"], conditions_by_name[f"world_{world}"], f"Fig. 13 {label}")
    fig.savefig(out / "fig13_pedestal_barrier.png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    pedestal, barrier = traces["world_pedestal"], traces["world_barrier"]
    summary["fig13"] = {
        "pedestal": {
            "gripped": pedestal.succeeded, "uncrash": _uses(pedestal, "uncrash"), "over": _uses(pedestal, "over")
        },
        "barrier": {"gripped": barrier.succeeded},
        "dissertation": "pedestal: uncrash then over, then gripped; barrier: skims the barrier top, gripped",
    }

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for ax, world, label in zip(axes, ("small", "none"), ("(a) a small object", "(b) no object"), strict=True):
        compare = traces["fig15_dorsal"] if world == "small" else None  # the 0.08 m box, on the floor
        _world_panel(ax, traces[f"world_{world}"], conditions_by_name[f"world_{world}"], f"Fig. 14 {label}", compare)
    fig.savefig(out / "fig14_small_none.png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    small, none, default = traces["world_small"], traces["world_none"], traces["fig15_dorsal"]
    summary["fig14"] = {
        "small": {"gripped": small.succeeded, "skim_m": _skim(small), "skim_m_default_object": _skim(default),
                  "grip_height_m": _grip_height(small), "grip_height_m_default_object": _grip_height(default)},
        "none": {"gripped": none.succeeded, "stuck": any(e == "stuck" for _, e in none.expectations),
                 "retracted_home": _uses(none, "home")},
        "dissertation": "small: more skimming; no object: stuck a while, then retracted home",
    }

    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharey=True, layout="constrained")
    panels = [
        ("(a) unmodified controller", ["fig15_unmodified"]),
        ("(b) specification by the dorsal stream", ["fig15_dorsal"]),
        ("(c) specification by the behavior's context", sorted(n for n in traces if n.startswith("fig15_context"))),
        ("(d) the update process", ["fig15_update"]),
    ]
    fig15: dict[str, Any] = {}
    at_close: dict[str, float | None] = {}
    profiles: dict[str, dict[str, float | None]] = {}
    for ax, (title, names) in zip(axes.flat, panels, strict=True):
        for name in names:
            t = traces[name]
            start = t.first_motor_tick or 0
            ax.plot([(k - start) / 1000 for k in t.ticks], t.aperture, lw=0.9)
            fig15[name] = round(max_aperture_before_close(t), 5)
            at_close[name] = aperture_at_close(t)
            profiles[name] = aperture_profile(t).rounded()
            touch = next((k for k, on in t.touches if on and k >= start), None)
            if touch is not None:  # the grippers first touch the surface: the second peak starts here
                ax.axvline((touch - start) / 1000, color="0.6", ls="--", lw=0.6)
        ax.axhline(0.025, color="k", ls=":", lw=0.8)
        ax.set_title(f"Fig. 15 {title}", fontsize=9)
        ax.set_xlabel("time since the plan started (s)")
        ax.set_ylabel("grip aperture (m)")
        ax.set_xlim(0, 1.2)  # the grip closes within the first second
        ax.grid(alpha=0.3)
    fig.savefig(out / "fig15_aperture.png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    # the context runs spread in the aperture the hand settles at (the specified plateau), not in the MGA peaks
    contexts = [p["plateau"] for k, p in profiles.items() if "context" in k and p["plateau"] is not None]
    summary["fig15"] = {
        "max_aperture_before_close_m": fig15,
        "aperture_when_grab_starts_m": {k: None if v is None else round(v, 5) for k, v in at_close.items()},
        # line 955: the fixed MGA a short while at the start, the specified plateau, the maximal opening
        # once the grippers touch the surface; line 940: squeezed smaller than the object's width
        "profile_m": profiles,
        "context_spread_m": round(max(contexts) - min(contexts), 5) if contexts else None,
        "wide_object_0.04m": aperture_profile(traces["wide_object"]).rounded()["plateau"],  # its specified aperture
        "dissertation": {"unmodified": 0.0656, "dorsal": "about 0.03 for 0.025 m", "context": "spread, rate 1.0-1.1",
                         "update": "closer to the width than the specified value",
                         "peaks": "a fixed MGA at the start, the maximum when the grippers touch the surface",
                         "squeezed": "smaller than the object's width"},
    }

    robust = sorted(n for n in traces if n.startswith("robust_"))
    if robust:
        ok = [traces[n].succeeded for n in robust]
        xs = [conditions_by_name[n].overlay["sim"]["objects"]["pos"][0] for n in robust]
        ws = [conditions_by_name[n].overlay["sim"]["objects"]["width"] for n in robust]
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.scatter(xs, ws, c=["tab:green" if k else "tab:red" for k in ok], s=25)
        ax.set_xlabel("object position x (m)")
        ax.set_ylabel("object width (m)")
        ax.set_title(f"Robustness: {sum(ok)}/{len(ok)} grips succeeded (green)", fontsize=9)
        ax.grid(alpha=0.3)
        fig.savefig(out / "robustness.png", dpi=130, bbox_inches="tight")
        plt.close(fig)
        summary["robustness"] = {"runs": len(ok), "succeeded": sum(ok), "rate": round(sum(ok) / len(ok), 3),
                                 "jitter": "x 0.24-0.28 m, width 0.02-0.04 m"}
    example_trial([r for r in runs if r.condition.name == "fig12_consecutive"], out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "summary.txt").write_text(table(summary))
    return summary


def _write_csv(traces: dict[str, GripTrace], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["condition", "tick", "tip_x", "tip_z", "aperture", "lifted", "held"])
        for name, t in traces.items():
            for row in zip(t.ticks, t.tip_x, t.tip_z, t.aperture, t.lifted, t.held, strict=True):
                w.writerow([name, *row])


def table(summary: dict[str, Any]) -> str:
    """The headline numbers beside the dissertation's, as text."""
    f15 = summary["fig15"]["max_aperture_before_close_m"]
    at = summary["fig15"]["aperture_when_grab_starts_m"]
    prof = summary["fig15"].get("profile_m", {})
    contexts = [_m(p["plateau"]) for k, p in prof.items() if "context" in k]
    small, none = summary["fig14"]["small"], summary["fig14"]["none"]
    rows = [
        ("Fig. 12 consecutive grips", _fig12_row(summary["fig12"]), "10 consecutive runs, positions differ slightly"),
        ("Fig. 13 pedestal", _yes(summary["fig13"]["pedestal"]), "uncrash, over, gripped"),
        ("Fig. 13 barrier", "gripped" if summary["fig13"]["barrier"]["gripped"] else "not gripped", "gripped"),
        ("Fig. 14 small object", f"skims {small['skim_m']} m, grips at {small['grip_height_m']} m "
         f"(box: {small['skim_m_default_object']} m, {small['grip_height_m_default_object']} m)",
         "more skimming, less lifting"),
        ("Fig. 14 no object", f"stuck={none['stuck']}, home={none['retracted_home']}", "stuck, then home"),
        ("Fig. 15a unmodified MGA (m)", f"{f15['fig15_unmodified']:.4f}", "0.0656"),
        ("Fig. 15a squeezed (m)", _m(prof.get("fig15_unmodified", {}).get("squeezed")), "smaller than the 0.025 width"),
        ("Fig. 15b dorsal plateau (m)", _m(prof.get("fig15_dorsal", {}).get("plateau")), "about 0.03"),
        ("Fig. 15b first, second peak (m)", _peaks(prof.get("fig15_dorsal", {})),
         "fixed MGA at the start; maximal on touching the surface"),
        ("Fig. 15b squeezed (m)", _m(prof.get("fig15_dorsal", {}).get("squeezed")), "smaller than the width"),
        ("Fig. 15c context plateaus (m)", ", ".join(contexts), "spread (rate 1.0-1.1)"),
        ("Fig. 15d aperture at the grab (m)", f"update {_m(at['fig15_update'])}, dorsal {_m(at['fig15_dorsal'])}",
         "update closer to 0.025"),
        ("Fig. 15d first, second peak (m)", _peaks(prof.get("fig15_update", {})), "both peaks"),
        ("0.04 m object aperture (m)", _m(summary["fig15"]["wide_object_0.04m"]), "its own, wider"),
    ]
    if "robustness" in summary:
        r = summary["robustness"]
        rows.append(("robustness (jittered)", f"{r['succeeded']}/{r['runs']} ({r['rate']:.0%})", "(beyond the text)"))
    width = max(len(r[0]) for r in rows)
    lines = [f"{'figure':{width}s}  {'this run':40s}  dissertation", "-" * (width + 60)]
    lines += [f"{a:{width}s}  {b:40s}  {c}" for a, b, c in rows]
    return "\n".join(lines) + "\n"


def _fig12_row(f12: dict[str, Any]) -> str:
    spread, travel = f12.get("grip_spread_m", {}), f12.get("base_travel_m")
    if spread.get("x") is None or travel is None:
        return f"{f12['grips_completed']} completed"
    shoved = f"; box pushed in {len(f12['pushed_before_grip_m'])}" if f12.get("pushed_before_grip_m") else ""
    return (f"{f12['grips_completed']} completed; grip sd x {spread['x'] * 1000:.1f} mm, "
            f"z {spread['z'] * 1000:.1f} mm; base rolled {travel * 1000:.1f} mm{shoved}")


def _m(value: float | None) -> str:
    return "-" if value is None else f"{value:.4f}"


def _peaks(profile: dict[str, float | None]) -> str:
    return f"{_m(profile.get('first_peak'))}, {_m(profile.get('second_peak'))}"


def _yes(p: dict[str, bool]) -> str:
    return ", ".join(f"{k}={'yes' if v else 'no'}" for k, v in p.items())


def main(out: Path, quick: bool, seed: int = 0, port: int = 7600, replot: bool = False, fresh: bool = False) -> int:
    """Run the grip experiment (or, with replot, reuse its recordings) and write its outputs into `out`."""
    size = QUICK if quick else FULL
    todo = conditions(size, seed)
    runs = runs_for(todo, out, port, replot, resume=not fresh)
    summary = analyse(runs, out, size.consecutive)
    print(table(summary))
    print(f"figures, CSV, recordings and summary in {out}")
    return 0
