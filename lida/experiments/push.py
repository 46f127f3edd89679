"""Chapter 6's box pushing, run against the live mind: Fig. 24 and Table 3, with seeds and significance.

Every run is the whole mind (honcho, lockstep, real processes over Zenoh) on a variant of the push
scenario: one learning condition (random, handcoded, constant beta 0.1 / 0.5 / 0.9, dynamic beta),
ten trials of 500 steps of 50 ticks, the rewards and errors remembered across the trials (one store
per run). What is measured comes from the recordings:

- Fig. 24: the pusher's average reward, "the sum of all rewards obtained by the pusher divided by the
  number of steps the agent has run so far", sampled every 50 steps (100 samples over 5,000 steps). A
  step's pusher reward is the one the SMS computed for the pusher's command when the next broadcast
  cued its update (0 in steps whose command was not the pusher's);
- Table 3: the summed distance the boxes were moved during the ten trials: the length of each box's
  path within a trial (the experimenter's reset between trials is not a move), over boxes and trials.

Beyond the dissertation, which ran one agent per condition: several seeds per condition, each
condition's mean with a 95 % confidence interval over the seeds, and a Welch t-test of each of the
chapter's three claims, so the summary says which orderings hold and which are noise.

The rewards are about "forward movement" (line 1319), which has two readings: the forward command went
out (commanded), or the robot also went forward (measured: at least ``min_advance`` in the step, so that
pressing on a wall earns nothing). Every condition runs under both (``READINGS``), and in each of the
arena's layouts (``LAYOUTS``, each a scenario declared before any run of it); each layout and reading has
its own Table 3, Fig. 24 and claims, and its random agent's box distance beside the chapter's 0.2338 m
(how often a wandering robot meets a box there: the density check).
"""

from __future__ import annotations

import csv
import functools
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from lida.recordings.reader import in_tick_order

from .box_moves import Trace, driver_of, moved_by, plot_push, pushes
from .provenance import SCENARIOS, provenance
from .provenance import line as provenance_line
from .runner import Condition, Run, runs_for
from .trial import example_trial

STEP = 50  # ticks in one step of the agent (line 1389: "each step is simulated with 50 virtual time units")
#: The six conditions (line 1378) and what each declares of the SMS's learning.
CONDITIONS: dict[str, dict[str, Any]] = {
    "random": {"mode": "random"},
    "handcoded": {"mode": "handcoded"},
    "constant_0.1": {"mode": "learned", "beta": 0.1},
    "constant_0.5": {"mode": "learned", "beta": 0.5},
    "constant_0.9": {"mode": "learned", "beta": 0.9},
    "dynamic": {"mode": "learned", "beta": "dynamic"},
}
LABELS = {
    "random": "random",
    "handcoded": "handcoded",
    "constant_0.1": "constant 0.1",
    "constant_0.5": "constant 0.5",
    "constant_0.9": "constant 0.9",
    "dynamic": "dynamic",
}
#: Table 3 (m), the dissertation's one agent per condition.
TABLE3 = {
    "dynamic": 1.6002,
    "handcoded": 1.2023,
    "constant_0.5": 0.9521,
    "constant_0.9": 0.6357,
    "constant_0.1": 0.3223,
    "random": 0.2338,
}
LEARNING = ("constant_0.1", "constant_0.5", "constant_0.9", "dynamic")
#: The readings of "forward movement" and the push template's value that selects each (networks/push.toml).
READINGS: dict[str, float] = {"commanded": 0.0, "measured": 1.0}
#: The arena's layouts and the scenario that declares each (scenarios/): the chapter's Fig. 23 as we read it, and
#: four others, declared together before any of them was run.
LAYOUTS: dict[str, str] = {"fig23": "push", "dense": "push_dense", "central": "push_central", "walls": "push_walls",
                           "ahead": "push_ahead"}


@dataclass(frozen=True)
class Size:
    """How much of the experiment to run."""

    trials: int  # per condition (the rewards and errors are remembered across them)
    steps: int  # per trial
    seeds: int  # agents per condition
    sample: int = 50  # steps between Fig. 24's samples
    layouts: tuple[str, ...] = tuple(LAYOUTS)  # which of the arena's layouts


FULL = Size(trials=10, steps=500, seeds=10)
QUICK = Size(trials=2, steps=100, seeds=1, sample=10, layouts=("fig23",))


def conditions(size: Size, seed: int = 0) -> list[Condition]:
    """Every run: each condition in each layout under each reading with each seed
    (named ``<condition>_<reading>_<layout>_seed<k>``)."""
    runs = []
    for layout in size.layouts:
        for reading, measured in READINGS.items():
            for k in range(size.seeds):
                for name, learning in CONDITIONS.items():
                    overlay = {
                        "sim": {"push": {"enabled": True, "steps": size.steps, "step_ticks": STEP}},
                        "sms": {"learning": learning, "values": {"push": {"measured": measured}}},
                    }
                    ticks = size.trials * size.steps * STEP
                    runs.append(Condition(f"{name}_{reading}_{layout}_seed{seed + k}", overlay, ticks=ticks,
                                          seed=seed + k, base=LAYOUTS[layout]))
    return runs


def _parts(run: Run) -> tuple[str, str, str]:
    """A run's condition, reading and layout, from its name."""
    head = run.condition.name.rsplit("_seed", 1)[0]
    rest, layout = head.rsplit("_", 1)
    name, reading = rest.rsplit("_", 1)
    return name, reading, layout


# ----------------------------------------------------------------------------- reading a run
@dataclass
class PushRun:
    """What one run did: the pusher's reward each step, and how far the boxes moved in each trial."""

    rewards: list[float]  # per SMS step (0 where the pusher had no command out)
    distances: list[float]  # per trial, m, summed over the boxes
    trace: Trace  # the ground truth a step and whose command was out: who moved the boxes (box_moves)


@functools.cache
def read_run(recording: Path) -> PushRun:
    """The pusher's reward per step and the boxes' path length per trial, from a recording."""
    steps: list[int] = []
    reward_at: dict[int, float] = {}
    distances: dict[int, float] = {}
    last: tuple[int, list[list[float]]] | None = None
    trace, driver = Trace(), "none"
    for m in in_tick_order(recording):
        if m.key.endswith("/sms/learning"):
            steps.append(m.tick)
            driver = driver_of(m.body)
            for update in m.body["updates"]:
                if update["fsm"] == "pusher":
                    reward_at[len(steps) - 2] = float(update["r"])  # the previous step's command earned it
        elif m.key.endswith("/sim/truth") and "boxes" in m.body:
            trace.add_truth(m.tick, m.body, driver)
            trial, boxes = int(m.body["trial"]), m.body["boxes"]
            if last is not None and last[0] == trial:
                moved = sum(math.dist(a, b) for a, b in zip(last[1], boxes, strict=True))
                distances[trial] = distances.get(trial, 0.0) + moved
            else:
                distances.setdefault(trial, 0.0)
            last = (trial, boxes)
    rewards = [reward_at.get(k, 0.0) for k in range(len(steps))]
    return PushRun(rewards, [distances[k] for k in sorted(distances)], trace)


def average_reward(rewards: list[float], every: int) -> list[float]:
    """Fig. 24's curve: the rewards summed so far over the steps run so far, every `every` steps."""
    total, out = 0.0, []
    for k, r in enumerate(rewards, 1):
        total += r
        if k % every == 0:
            out.append(total / k)
    return out


def interval(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (Student's t over the seeds; nan for one)."""
    mean = float(np.mean(values))
    if len(values) < 2:
        return mean, math.nan
    half = float(stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1) / math.sqrt(len(values)))
    return mean, half


def welch(a: list[float], b: list[float]) -> float | None:
    """One-sided p of "a is greater than b" (Welch's t-test); None with fewer than two seeds each."""
    if len(a) < 2 or len(b) < 2:
        return None
    if np.std(a) == 0 and np.std(b) == 0:
        return 0.0 if np.mean(a) > np.mean(b) else 1.0
    return float(stats.ttest_ind(a, b, equal_var=False, alternative="greater").pvalue)


# ----------------------------------------------------------------------------- the analysis
def analyse(runs: list[Run], out: Path, size: Size) -> dict[str, Any]:
    """Fig. 24, Table 3, the claims and their tests for each reading; figures, CSV and summary in `out`."""
    summary: dict[str, Any] = {
        "size": {"trials": size.trials, "steps": size.steps, "seeds": size.seeds, "step_ticks": STEP,
                 "layouts": list(size.layouts)},
        "layouts": {},
        "provenance": {name: provenance(SCENARIOS / f"{LAYOUTS[name]}.toml") for name in size.layouts},
    }
    for layout in size.layouts:
        summary["layouts"][layout] = {"scenario": LAYOUTS[layout], "readings": {}}
        for reading in READINGS:
            by_condition: dict[str, list[PushRun]] = {name: [] for name in CONDITIONS}
            for run in runs:
                name, read_as, where = _parts(run)
                if (read_as, where) == (reading, layout):
                    by_condition[name].append(read_run(run.recording))
            result = summary["layouts"][layout]["readings"][reading] = _reading(by_condition)
            tag = f"{layout}_{reading}"
            _plot(by_condition, result["table3"], size, out, tag)
            result["learned_push"] = _learned_push(by_condition, out / f"box_push_{tag}.png", tag)
            _write_csv(by_condition, size, out / f"push_{tag}.csv")
    example_trial(runs, out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "summary.txt").write_text(text(summary))
    return summary


def _reading(by_condition: dict[str, list[PushRun]]) -> dict[str, Any]:
    """One reading's Table 3 and claims."""
    final = {n: [r.rewards and sum(r.rewards) / len(r.rewards) or 0.0 for r in rs] for n, rs in by_condition.items()}
    moved = {n: [sum(r.distances) for r in rs] for n, rs in by_condition.items()}
    table = {}
    for name in CONDITIONS:
        reward_mean, reward_half = interval(final[name])
        distance_mean, distance_half = interval(moved[name])
        table[name] = {
            "seeds": len(final[name]),
            "average_reward": round(reward_mean, 4),
            "average_reward_ci95": _round(reward_half),
            "distance_m": round(distance_mean, 4),
            "distance_m_ci95": _round(distance_half),
            "distance_m_per_seed": [round(d, 4) for d in moved[name]],
            "dissertation_distance_m": TABLE3[name],
            "moved_by_m": _mean_by([moved_by(r.trace) for r in by_condition[name]]),
            "pushes": sum(len(pushes(r.trace)) for r in by_condition[name]),
        }
    return {"table3": table, "claims": claims(final, moved)}


def _mean_by(parts: list[dict[str, float]]) -> dict[str, float]:
    """Each FSM's metres of box path, the mean over the seeds."""
    names = sorted({name for part in parts for name in part})
    return {name: round(float(np.mean([part.get(name, 0.0) for part in parts])), 4) for name in names}


def _learned_push(by_condition: dict[str, list[PushRun]], path: Path, tag: str) -> dict[str, Any]:
    """Did a learned agent push a box? The learned conditions' pushes, the pusher's among them, and the
    largest one drawn (the pusher's if any, else any learned FSM's); the plain answer if none moved a box."""
    found = [(name, k, push) for name in LEARNING for k, run in enumerate(by_condition[name])
             for push in pushes(run.trace)]
    by_pusher = [f for f in found if f[2].driver == "pusher"]
    result: dict[str, Any] = {
        "runs": sum(len(by_condition[name]) for name in LEARNING),
        "pushes": len(found),
        "pushes_by_pusher": len(by_pusher),
        "pusher_m": round(sum(push.by.get("pusher", 0.0) for _, _, push in found), 4),
    }
    if not found:
        result["answer"] = f"no learned agent moved a box ({result['runs']} learned runs)"
        return result
    name, k, push = max(by_pusher or found, key=lambda f: f[2].distance)
    who = "its pusher" if push.driver == "pusher" else f"its {push.driver} (no push was the pusher's)"
    result["largest"] = {"condition": name, "seed_index": k, "trial": push.trial, "start": push.start,
                         "end": push.end, "distance_m": round(push.distance, 4), "by": push.by}
    result["answer"] = (f"{LABELS[name]} (seed index {k}), trial {push.trial}, ticks {push.start}-{push.end}: "
                        f"{who} moved a box {push.distance * 1000:.0f} mm")
    result["figure"] = plot_push(by_condition[name][k].trace, push,
                                 f"{tag}: {result['answer']}", path).name
    return result


def claims(final: dict[str, list[float]], moved: dict[str, list[float]]) -> list[dict[str, Any]]:
    """The chapter's three claims, each on both criteria: does it hold in the means, and is it significant?"""
    rows = []
    for criterion, values in (("average reward", final), ("box distance", moved)):
        mean = {n: float(np.mean(v)) for n, v in values.items() if v}
        pairs = {
            "learning beats random": [(n, "random") for n in LEARNING],
            "dynamic is best": [("dynamic", n) for n in CONDITIONS if n != "dynamic"],
            "handcoded is second (beats the constant rates)": [("handcoded", n) for n in LEARNING if n != "dynamic"],
        }
        for claim, comparisons in pairs.items():
            tests = []
            for a, b in comparisons:
                p = welch(values[a], values[b])
                tests.append({"a": a, "b": b, "holds": mean[a] > mean[b], "p": None if p is None else round(p, 5)})
            rows.append(
                {
                    "claim": claim,
                    "criterion": criterion,
                    "holds": all(t["holds"] for t in tests),
                    "significant": all(t["p"] is not None and t["p"] < 0.05 for t in tests),
                    "tests": tests,
                }
            )
    return rows


def _round(value: float) -> float | None:
    return None if not math.isfinite(value) else round(value, 4)


def text(summary: dict[str, Any]) -> str:
    """Each layout's and reading's Table 3 and claims beside the dissertation's, as text."""
    sources = [provenance_line(LAYOUTS[name], counts) for name, counts in summary.get("provenance", {}).items()]
    tables = [_text(summary, f"layout {layout} ({entry['scenario']}), forward movement {reading}", result)
              for layout, entry in summary["layouts"].items() for reading, result in entry["readings"].items()]
    return "\n".join(sources + [""] * bool(sources)) + "\n".join(tables)


def _text(summary: dict[str, Any], title: str, result: dict[str, Any]) -> str:
    seeds = summary["size"]["seeds"]
    random = result["table3"]["random"]
    lines = [
        f"== {title}",
        f"density check: the random agent moved the boxes {random['distance_m']:.4f} m (the chapter's 0.2338)",
        f"Table 3: the summed distance the boxes were moved over {summary['size']['trials']} trials "
        f"({seeds} seed{'s' if seeds > 1 else ''} a condition)",
        f"{'condition':14s} {'distance (m)':>22s} {'dissertation':>13s} {'pusher reward':>22s}",
    ]
    for name, row in sorted(result["table3"].items(), key=lambda kv: -kv[1]["distance_m"]):
        ci = "" if row["distance_m_ci95"] is None else f" +- {row['distance_m_ci95']:.4f}"
        rci = "" if row["average_reward_ci95"] is None else f" +- {row['average_reward_ci95']:.4f}"
        lines.append(
            f"{LABELS[name]:14s} {row['distance_m']:>12.4f}{ci:10s} {row['dissertation_distance_m']:>13.4f} "
            f"{row['average_reward']:>12.4f}{rci}"
        )
    lines += ["", "who moved the boxes (m of their paths, mean over the seeds, by the FSM whose command was out):"]
    for name, row in result["table3"].items():
        parts = ", ".join(f"{fsm} {m:.4f}" for fsm, m in row.get("moved_by_m", {}).items() if m > 0) or "nobody"
        lines.append(f"  {LABELS[name]:14s} {parts} ({row.get('pushes', 0)} pushes)")
    if "learned_push" in result:
        lines.append(f"a learned agent pushing a box: {result['learned_push']['answer']}")
    lines += ["", f"{'claim':48s} {'criterion':15s} {'holds':6s} significant (Welch, p < 0.05 each)"]
    for c in result["claims"]:
        weakest = max((t["p"] for t in c["tests"] if t["p"] is not None), default=None)
        sig = "n/a (one seed)" if weakest is None else f"{'yes' if c['significant'] else 'no'} (largest p {weakest})"
        lines.append(f"{c['claim']:48s} {c['criterion']:15s} {'yes' if c['holds'] else 'NO':6s} {sig}")
    return "\n".join(lines) + "\n"


def _plot(by_condition: dict[str, list[PushRun]], table: dict[str, Any], size: Size, out: Path, tag: str) -> None:
    """``fig24_<tag>.png`` and ``table3_<tag>.png`` for one layout and reading (tag ``<layout>_<reading>``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    total = size.trials * size.steps
    for name, runs in by_condition.items():
        curves = [average_reward(r.rewards, size.sample) for r in runs]
        length = min((len(c) for c in curves), default=0)
        if not length:
            continue
        data = np.array([c[:length] for c in curves])
        x = np.arange(1, length + 1) * size.sample / total
        mean = data.mean(axis=0)
        ax.plot(x, mean, label=LABELS[name], lw=1.2)
        if len(curves) > 1:
            ax.fill_between(x, data.min(axis=0), data.max(axis=0), alpha=0.15)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel(f"completed proportion of the {total} steps")
    ax.set_ylabel("pusher's reward so far / steps so far")
    ax.set_title(f"Fig. 24 ({tag}): the pusher's average reward (band: the seeds' range)", fontsize=9)
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    fig.savefig(out / f"fig24_{tag}.png", dpi=130, bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3.8))
    names = sorted(table, key=lambda n: -TABLE3[n])
    x = np.arange(len(names))
    ours = [table[n]["distance_m"] for n in names]
    err = [table[n]["distance_m_ci95"] or 0.0 for n in names]
    ax.bar(x - 0.2, ours, 0.4, yerr=err, capsize=3, label="this implementation (mean, 95 % CI)")
    ax.bar(x + 0.2, [TABLE3[n] for n in names], 0.4, label="dissertation (one agent)")
    ax.set_xticks(x, [LABELS[n] for n in names], fontsize=8)
    ax.set_ylabel("summed box distance (m)")
    ax.set_title(f"Table 3 ({tag}): how far the boxes were moved over {size.trials} trials", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    fig.savefig(out / f"table3_{tag}.png", dpi=130, bbox_inches="tight")
    plt.close(fig)


def _write_csv(by_condition: dict[str, list[PushRun]], size: Size, path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["condition", "seed_index", "kind", "index", "value"])
        for name, runs in by_condition.items():
            for k, run in enumerate(runs):
                for i, value in enumerate(average_reward(run.rewards, size.sample), 1):
                    w.writerow([name, k, "average_reward", i * size.sample, value])
                for trial, distance in enumerate(run.distances):
                    w.writerow([name, k, "trial_distance_m", trial, distance])


def main(
    out: Path,
    quick: bool,
    seed: int = 0,
    port: int = 7600,
    replot: bool = False,
    seeds: int | None = None,
    jobs: int = 1,
    layouts: list[str] | None = None,
    fresh: bool = False,
) -> int:
    """Run the push experiment (or, with replot, reuse its recordings) and write its outputs into `out`."""
    size = QUICK if quick else FULL
    if seeds is not None:
        size = replace(size, seeds=seeds)
    if layouts:
        unknown = [name for name in layouts if name not in LAYOUTS]
        if unknown:
            raise SystemExit(f"lida experiment push: unknown layout {unknown[0]!r}; layouts: {', '.join(LAYOUTS)}")
        size = replace(size, layouts=tuple(layouts))
    todo = conditions(size, seed)
    print(f"{len(todo)} runs: {len(size.layouts)} layouts x {len(READINGS)} readings x {len(CONDITIONS)} conditions "
          f"x {size.seeds} seeds, {size.trials} trials of {size.steps} steps each", flush=True)
    runs = runs_for(todo, out, port, replot, jobs, resume=not fresh)
    summary = analyse(runs, out, size)
    print(text(summary))
    print(f"figures, CSV, recordings and summary in {out}")
    return 0
