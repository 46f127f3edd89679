"""Chapter 7's finger-pointing priming (Schmidt 2002), run against the live mind: Table 4, Fig. 28, Table 5.

Every run is the whole mind (honcho, real processes over Zenoh) on a variant of the priming scenario:
one of the 12 configurations (blank 0-50 ticks in steps of 10, primes and masks consistent or not),
its trials one after another (the red target alternating between the two places). What is measured
comes from the recordings: the finger's distance to the red mask's place (``sim/truth``, every frame)
and when the SMS started the movement (``sms/priming``).

Where the trial-to-trial variation comes from: the chapter says its trials differ because LIDA's
modules are asynchronous (line 1589). The experiment runs in realtime pacing (``LIDA_RATE``), where
every module steps on its own clock and the spread is that asynchrony; and, as a control, in lockstep,
where the mind is deterministic and the only variation is the seeded noise of the finger's sensor.

- Table 4: per configuration, the trials kept after discarding those whose running time (mask onset to
  arrival) is more than one standard deviation from the configuration's mean;
- Fig. 28: the mean distance to the target over time, aligned on prime onset, drawn from mask onset;
- Table 5: for the inconsistent configurations, the standard deviation across trials of the distance
  at the time of the mean trajectory's maximum and at its mean arrival (mm);
- the wrong-way amplitude (the largest distance after mask onset minus the distance at mask onset)
  against the blank, with a least-squares slope and its one-sided p; movement onset and arrival after
  mask onset; the chapter's three claims, each checked.
"""

from __future__ import annotations

import csv
import functools
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from lida.recordings.reader import in_tick_order
from services.runtime.declarations import overlay, read
from services.runtime.inprocess import InProcessMind
from services.runtime.wiring import wiring

from .cluster import runs_folder
from .provenance import line as provenance_line
from .provenance import provenance
from .runner import Condition, Run, runs_for, write_variant
from .trial import example_trial

BLANKS = (0, 10, 20, 30, 40, 50)  # ticks (line 1573)
LAG_BOUND = 10  # ticks: a realtime trial whose largest lag is past this is run again, and counted
RERUNS = 3  # rounds of running again before the trials still past the bound are reported missing
SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "priming.toml"
PACINGS = ("realtime", "lockstep")
#: The scenario's schedule (scenarios/priming.toml and sim.experimenter.PrimingTrials' defaults).
FIXATION, PRIME, TAIL = 200, 10, 200
MOVEMENT = 560  # ticks from mask onset a trial is given in a run's length (arrivals at 340-500, then ~35 to rest)
STRAIGHT = 1.0  # mm: a consistent trial "goes straight" if it never gets further from the target than this
#: Table 4 and Table 5 of the dissertation (1,000 trials a configuration).
TABLE4 = {
    True: {0: 988, 10: 991, 20: 970, 30: 967, 40: 992, 50: 989},
    False: {0: 945, 10: 933, 20: 955, 30: 964, 40: 975, 50: 958},
}
TABLE5 = {
    "max_amplitude": {0: 0.3183, 10: 0.50359, 20: 1.5397, 30: 1.7098, 40: 2.0049, 50: 2.3702},
    "arrival": {0: 1.0077, 10: 1.1855, 20: 1.6722, 30: 0.8926, 40: 0.91699, 50: 1.0466},
}


@dataclass(frozen=True)
class Size:
    """How much of the experiment to run."""

    trials: int  # per configuration in realtime pacing
    control_trials: int  # per configuration in the lockstep control
    blanks: tuple[int, ...] = BLANKS
    pacings: tuple[str, ...] = PACINGS
    rate: float = 1.0  # realtime: simulated seconds per wall second


#: LIDA_RATE 2 is the fastest this mind keeps up at on two cores (health: every module within 10 ticks of the
#: clock; at 3 sensory memory falls 175 ticks behind). The quick size runs at 1, to pass on a loaded machine.
FULL = Size(trials=1000, control_trials=100, rate=2.0)
QUICK = Size(trials=4, control_trials=2, blanks=(0, 50))


#: Ablations of the mechanism, each a condition set beside the chapter's (overlays of the scenario):
#: - no_tension: a waiting plan gains no tension (growth 0), so only the behavior's force moves the finger;
#:   the mechanism says the wrong-way movement vanishes;
#: - slow_conscious: action selection half as often (procedural period 20, not the agent's 10), so the
#:   behavior comes later. Said before it was run: onset from mask later by about the added delay; both plans
#:   wait longer, and as the rise of tension slows with the wait their difference shrinks while the mask
#:   plan's own tension grows, so the amplitude is about the same at blank 0 and smaller at long blanks.
ABLATIONS: dict[str, dict[str, Any]] = {
    "no_tension": {"sms": {"priming": {"tension": {"growth": 0.0}}}},
    "slow_conscious": {"procedural": {"period": 20}},
    "fixed_limit": {"sms": {"priming": {"speedup": 0.0}}},
}
ABLATION_TEXT = {
    "no_tension": "a waiting plan gains no tension; predicted: no wrong way",
    "slow_conscious": "action selection every 20 ticks, not 10; predicted: a later onset, about the same wrong way "
    "at blank 0 and less at long blanks",
    "fixed_limit": "the movement's maximal total force does not rise as it strays; predicted: the same peak speed at "
    "every blank, and about the same wrong way",
}


#: Where each part of the results comes from, printed with every summary: the display's timing, the mind's own
#: latencies, values of Dong's agent, chosen constants, and what holds by construction.
ORIGINS: dict[str, str] = {
    "the display's timing": "the prime's plan is made 10 + blank ticks before the mask's (the schedule of "
                            "sim.priming: a 10-tick prime, then the blank), which is what the blank changes",
    "the mind's own latencies": "when the behavior starts both plans (onset after mask onset), so how long each "
                                "plan waited and so their tensions then; in realtime the modules' lags, which "
                                "spread Table 4's running times and Table 5's distances",
    "Dong's agent": "the tension function (14.5 - 0.1 n a waiting tick, release 8 a tick), its force (0.02 per "
                    "unit), the behavior's force (10), the modules' periods, thresholds and refractory periods",
    "chosen (calibrated)": "0.15 N per unit of force; the maximal total force (8 units: 1.2 N, a top speed of "
                           "0.6 m/s) and its rise with the wrong way (speedup 5 per m), which sets how much higher "
                           "the inconsistent peak speed is; the finger's mass and damping; the places' 0.10 m; the "
                           "world's 2 N ctrlrange",
    "by construction": "consistent trials go straight (both plans pull the same way; measured anyway); the "
                       "arrival period's linear fall to rest on the target (the world's engineering simulation, "
                       "as in Dong's environment); everything else (onset, amplitudes, spreads, arrivals, peak "
                       "speeds, lags, the ablations' outcomes) is measured from the simulation",
}


def condition(consistent: bool, blank: int, trials: int, pacing: str = "lockstep", seed: int = 0,
              rate: float = 1.0, ablation: str | None = None, rerun: int = 0) -> Condition:
    """One configuration (of the chapter's 12, or of an ablation's) as a condition of the mind.

    `rerun` k > 0: the k-th run again of trials that went past the lag bound (their own seed).
    """
    schedule = {"enabled": True, "trials": trials, "blank": blank, "consistent": consistent}
    layers = overlay({"sim": {"priming": schedule}}, ABLATIONS[ablation] if ablation else {})
    ticks = trials * (FIXATION + PRIME + blank + MOVEMENT + TAIL)
    name = config_name(consistent, blank) + (f"_{ablation}" if ablation else "") + (f"_rerun{rerun}" if rerun else "")
    return Condition(name, layers, ticks=ticks, seed=seed + 1000 * rerun, base="priming", pacing=pacing, rate=rate)


def in_process(cond: Condition, folder: Path) -> PrimingRun:
    """A condition on the in-process mind: the same cores stepped by the lockstep rule, without Zenoh.

    What the tests of the mechanism run (it gives what the lockstep mind records, in seconds).
    """
    declaration = read(write_variant(cond, folder))
    mind = InProcessMind.build(wiring(), declaration, seed=cond.seed, wire=False)
    return trials_of(mind.run(cond.ticks))


def config_name(consistent: bool, blank: int) -> str:
    return f"{'consistent' if consistent else 'inconsistent'}_blank{blank}"


def conditions(size: Size, pacing: str, seed: int = 0) -> list[Condition]:
    """The 12 configurations (or the quick size's) in one pacing."""
    trials = size.trials if pacing == "realtime" else size.control_trials
    return [condition(consistent, blank, trials, pacing, seed, size.rate)
            for consistent in (True, False) for blank in size.blanks]


# ----------------------------------------------------------------------------- reading a run
@dataclass
class Trial:
    """One trial as the recording has it (ticks are absolute; distances in m)."""

    index: int
    consistent: bool
    blank: int
    target: str
    prime_onset: int
    mask_onset: int
    arrived: int  # -1: no arrival (timeout)
    ended: int = -1  # -1: the run ended before the trial did
    ticks: list[int] = field(default_factory=list)  # frame ticks from prime onset on
    distance: list[float] = field(default_factory=list)
    speed: list[float] = field(default_factory=list)  # m/s, the finger's speed at each frame
    start: int | None = None  # the tick the behavior started the movement (SMS)
    early: bool = False  # a movement started before this trial's mask onset
    prime_plan: int | None = None  # the tick the SMS made a plan on the prime (the dorsal path)
    mask_plan: int | None = None  # the tick it made one on the mask (the dorsal path again)
    plans: list[dict[str, Any]] = field(default_factory=list)  # what the behavior started: name, own, tension, power
    lag: int = 0  # the largest tick lag any module's health reported over the trial (realtime; 0 in lockstep)

    @property
    def end(self) -> int:
        """The movement's end: the arrival (within 10 mm), or (none) its last frame."""
        return self.arrived if self.arrived >= 0 else self.ticks[-1]

    @property
    def rest(self) -> int:
        """Its last tick: at rest on the target after the arrival period, or (no arrival) its last frame."""
        return self.ended if self.arrived >= 0 and self.ended >= 0 else self.end

    def peak_speed(self) -> float:
        """The largest speed (m/s) the finger had between mask onset and its arrival."""
        moving = [v for t, v in zip(self.ticks, self.speed, strict=True) if self.mask_onset <= t <= self.end]
        return max(moving, default=0.0)

    def tension(self, own: bool) -> float | None:
        """The tension, when the behavior started it, of the behavior's own plan or (not own) of the other."""
        return next((p["tension"] for p in self.plans if p["own"] == own), None)

    @property
    def running_time(self) -> int | None:
        """Ticks from mask onset to arrival."""
        return None if self.arrived < 0 else self.arrived - self.mask_onset

    def at(self, since_prime: int) -> float:
        """The distance (m) `since_prime` ticks after prime onset; after its rest, the distance at rest.

        After its arrival (within 10 mm) the finger slows to rest on the target (the arrival period, line
        1611) and the trial ends; that is the last of the movement the figure draws.
        """
        tick = min(self.prime_onset + since_prime, self.rest)
        k = int(np.searchsorted(self.ticks, tick, side="right")) - 1
        return self.distance[max(0, min(k, len(self.distance) - 1))]

    def amplitude(self) -> float:
        """The wrong-way amplitude (m): how much further from the target the finger got after mask onset."""
        moving = [d for t, d in zip(self.ticks, self.distance, strict=True) if self.mask_onset <= t <= self.end]
        return max(moving) - moving[0] if moving else 0.0


@dataclass
class PrimingRun:
    """What one run did: its trials, and the largest tick lag every module's health reported."""

    trials: list[Trial]
    lags: dict[str, int]


@functools.cache
def read_run(recording: Path) -> PrimingRun:
    """The trials of one run that ended (by arrival or timeout) before the run did."""
    return trials_of(in_tick_order(recording))


def trials_of(messages: Iterable[Any]) -> PrimingRun:
    """The trials in a mind's messages (a recording's, or an in-process mind's log), in tick order.

    Each trial gets what the SMS did in it from its ``priming`` events: the plans made on the prime and
    on the mask (the dorsal path), and the plans the behavior (the conscious path) started, with the
    tension and power each had then.
    """
    trials: dict[int, Trial] = {}
    events: list[dict[str, Any]] = []
    lags: dict[str, int] = {}
    healths: dict[str, list[tuple[int, int]]] = {}  # module -> (tick, tick_lag) of each health
    for m in messages:
        module, channel = m.key.split("/")[2:4]
        if channel == "health":
            lag = int(m.body.get("tick_lag", 0))
            lags[module] = max(lags.get(module, 0), lag)
            healths.setdefault(module, []).append((m.tick, lag))
        elif channel == "priming":
            events += m.body["events"]
        elif channel == "truth" and module == "sim" and int(m.body.get("trial", -1)) >= 0:
            _add_frame(trials, m.tick, m.body)
    done = [t for t in trials.values() if t.ended >= 0 and t.mask_onset >= 0 and t.ticks]
    for t in done:
        _attach(t, events)
        _lag(t, healths)
    return PrimingRun(sorted(done, key=lambda t: t.index), lags)


def _lag(t: Trial, healths: dict[str, list[tuple[int, int]]]) -> None:
    """The largest tick lag over the trial, from every module's health.

    Health comes once a second of wall time, so a trial is judged by the reports stamped within it and
    the first one after it (which covers its end).
    """
    begin = t.prime_onset - FIXATION
    for reports in healths.values():
        covering = [lag for tick, lag in reports if begin <= tick <= t.end]
        covering += [lag for tick, lag in reports if tick > t.end][:1]
        t.lag = max([t.lag, *covering])


def _attach(t: Trial, events: list[dict[str, Any]]) -> None:
    """What the SMS did between this trial's fixation and its end."""
    mine = [e for e in events if t.prime_onset - FIXATION <= int(e["tick"]) <= t.end]
    starts = [e for e in mine if e["event"] == "started"]
    own = [int(e["tick"]) for e in starts if e.get("own")]
    t.start = own[0] if own else None
    t.early = t.start is not None and t.start < t.mask_onset
    made = [int(e["tick"]) for e in mine if e["event"] == "primed"]
    t.prime_plan = next((k for k in made if t.prime_onset <= k < t.mask_onset), None)
    t.mask_plan = next((k for k in made if k >= t.mask_onset), None)
    first = [e for e in starts if t.start is not None and int(e["tick"]) == t.start]
    t.plans = [{"plan": e["plan"], "own": bool(e.get("own")), "tension": float(e.get("tension", 0.0)),
                "power": float(e.get("power", 0.0))} for e in first]


def _add_frame(trials: dict[int, Trial], tick: int, body: dict[str, Any]) -> None:
    index = int(body["trial"])
    trial = trials.get(index)
    if trial is None:
        trial = trials[index] = Trial(index, bool(body["consistent"]), int(body["blank"]), str(body["target"]),
                                      int(body["prime_onset"]), int(body["mask_onset"]), int(body["arrived"]))
    trial.mask_onset, trial.arrived, trial.ended = int(body["mask_onset"]), int(body["arrived"]), int(body["ended"])
    if tick >= trial.prime_onset >= 0 and body.get("phase") != "done":
        trial.ticks.append(tick)
        trial.distance.append(float(body["distance"]))
        trial.speed.append(math.hypot(*body["velocity"]))


# ----------------------------------------------------------------------------- the analysis
def kept(trials: list[Trial]) -> list[Trial]:
    """Table 4's cleaning: arrived trials whose running time is within one standard deviation of the mean."""
    arrived = [t for t in trials if t.running_time is not None and not t.early]
    if len(arrived) < 2:
        return arrived
    times = np.array([t.running_time for t in arrived], dtype=float)
    mean, std = times.mean(), times.std()
    return [t for t in arrived if abs(t.running_time - mean) <= std]


def trajectory(trials: list[Trial], step: int = 5) -> dict[str, Any]:
    """The mean distance (mm) and its standard deviation over time since prime onset, from mask onset on."""
    if not trials:
        return {"t": [], "mean": [], "std": []}
    first = min(t.mask_onset - t.prime_onset for t in trials)
    last = max(t.rest - t.prime_onset for t in trials)
    times = list(range(first - first % step, last + 1, step))
    data = np.array([[t.at(s) * 1000 for s in times] for t in trials])
    return {"t": times, "mean": data.mean(axis=0).tolist(), "std": data.std(axis=0).tolist()}


def configuration(trials: list[Trial]) -> dict[str, Any]:
    """Everything reported of one configuration."""
    clean = kept(trials)
    amplitudes = [t.amplitude() * 1000 for t in clean]
    onsets = [t.start - t.mask_onset for t in clean if t.start is not None]
    arrivals = [t.running_time for t in clean]
    peaks = [t.peak_speed() for t in clean]
    curve = trajectory(clean)
    row: dict[str, Any] = {
        "trials": len(trials),
        "kept": len(clean),
        "no_arrival": sum(1 for t in trials if t.running_time is None),
        "early_start": sum(1 for t in trials if t.early),
        "running_time_std": _std([t.running_time for t in trials if t.running_time is not None]),
        "amplitude_mm": _mean(amplitudes),
        "amplitude_mm_std": _std(amplitudes),
        "onset_after_mask": _mean(onsets),
        "onset_after_mask_std": _std(onsets),
        "arrival_after_mask": _mean(arrivals),
        "arrival_after_mask_std": _std(arrivals),
        "peak_speed": _mean(peaks),  # m/s, between mask onset and arrival
        "peak_speed_std": _std(peaks),
        "arrival_period": _mean([t.rest - t.arrived for t in clean]),  # ticks from 10 mm to rest on the target
        "straight": sum(1 for a in amplitudes if a <= STRAIGHT),
        # where the amplitude comes from: when each plan was made and what tension each had when the behavior came
        "prime_plan_after_prime": _mean([t.prime_plan - t.prime_onset for t in clean if t.prime_plan is not None]),
        "mask_plan_after_mask": _mean([t.mask_plan - t.mask_onset for t in clean if t.mask_plan is not None]),
        "tension_own_at_start": _mean([v for t in clean if (v := t.tension(own=True)) is not None]),
        "tension_other_at_start": _mean([v for t in clean if (v := t.tension(own=False)) is not None]),
    }
    if curve["t"]:
        mean = np.array(curve["mean"])
        peak = int(np.argmax(mean))
        mean_arrival = float(np.mean([t.arrived - t.prime_onset for t in clean]))
        at_arrival = int(np.argmin([abs(t - mean_arrival) for t in curve["t"]]))
        row.update(
            peak_since_prime=curve["t"][peak],
            std_at_max_amplitude=round(float(curve["std"][peak]), 4),
            std_at_arrival=round(float(curve["std"][at_arrival]), 4),
        )
    return row


def _mean(values: list[float]) -> float | None:
    return round(float(np.mean(values)), 4) if values else None


def _std(values: list[float]) -> float | None:
    return round(float(np.std(values)), 4) if len(values) > 1 else None


def trend(by_blank: dict[int, list[float]]) -> dict[str, Any]:
    """The wrong-way amplitude against the blank: least-squares slope (mm per 10 ticks), one-sided p (> 0)."""
    x = [b for b, values in by_blank.items() for _ in values]
    y = [v for values in by_blank.values() for v in values]
    if len(set(x)) < 2:
        return {"slope_mm_per_10_ticks": None, "p": None}
    fit = stats.linregress(x, y)
    if not math.isfinite(fit.pvalue):  # no spread at all: the slope is exact
        p = 0.0 if fit.slope > 0 else 1.0
    else:
        p = fit.pvalue / 2 if fit.slope > 0 else 1 - fit.pvalue / 2
    return {"slope_mm_per_10_ticks": round(float(fit.slope) * 10, 4), "p": round(float(p), 6)}


def claims(configs: dict[tuple[bool, int], dict[str, Any]], amplitudes: dict[tuple[bool, int], list[float]],
           slope: dict[str, Any]) -> list[dict[str, Any]]:
    """The chapter's three claims on one pacing's configurations."""
    blanks = sorted({b for _, b in configs})
    consistent = [configs[(True, b)] for b in blanks]
    straight = all(c["kept"] and c["straight"] == c["kept"] for c in consistent)
    corrects = []
    for b in blanks:
        wrong, right = amplitudes[(False, b)], amplitudes[(True, b)]
        p = _welch(wrong, right)
        arrived = configs[(False, b)]["kept"] > 0
        share = sum(1 for a in wrong if a > STRAIGHT)
        corrects.append({"blank": b, "wrong_mm": _mean(wrong), "consistent_mm": _mean(right), "p": p,
                         "beyond_1mm": f"{share}/{len(wrong)}",
                         "holds": arrived and p is not None and p < 0.05})
    means = [configs[(False, b)]["amplitude_mm"] for b in blanks]
    grows = slope["p"] is not None and slope["p"] < 0.05 and slope["slope_mm_per_10_ticks"] > 0
    monotone = all(a is not None and b is not None and b > a for a, b in zip(means, means[1:], strict=False))
    return [
        {"claim": "consistent goes straight to the target", "holds": straight,
         "evidence": f"kept consistent trials never {STRAIGHT} mm further from the target: "
                     + ", ".join(f"{c['straight']}/{c['kept']}" for c in consistent)},
        {"claim": "inconsistent first goes the wrong way, then corrects", "holds": all(c["holds"] for c in corrects),
         "evidence": "wrong-way mm, inconsistent vs consistent (one-sided Welch p; trials beyond 1 mm), and every "
                     "kept trial arrives: " + "; ".join(f"blank {c['blank']}: {c['wrong_mm']} vs {c['consistent_mm']}"
                                                       f" (p {c['p']}; {c['beyond_1mm']})" for c in corrects),
         "tests": corrects},
        {"claim": "the wrong-way amplitude grows with the blank", "holds": grows,
         "evidence": f"slope {slope['slope_mm_per_10_ticks']} mm per 10 ticks (one-sided p {slope['p']}); "
                     f"means {'rise' if monotone else 'do not rise'} at every step: {means}"},
    ]


def speed_claim(speeds: dict[bool, dict[str, Any]]) -> dict[str, Any]:
    """Line 1609: in the inconsistent case a longer blank gives a slightly higher maximal speed.

    The peak speeds' trends with the blank (``trend`` on mm/s, so its slope is mm/s per 10 ticks), each
    pacing's; it holds if the inconsistent trend rises (one-sided p < 0.05). The consistent one is
    printed beside it: there the finger never strays, so nothing should raise its limit.
    """
    wrong, right = speeds[False], speeds[True]
    holds = wrong["p"] is not None and wrong["p"] < 0.05 and wrong["slope_mm_per_10_ticks"] > 0
    return {"claim": "inconsistent: a longer blank gives a slightly higher maximal speed", "holds": holds,
            "evidence": f"peak speed against the blank, inconsistent {wrong['slope_mm_per_10_ticks']} mm/s per 10 "
                        f"ticks (one-sided p {wrong['p']}); consistent {right['slope_mm_per_10_ticks']} "
                        f"(p {right['p']})"}


def _welch(a: list[float], b: list[float]) -> float | None:
    """One-sided p of "a is greater than b"; None with fewer than two each."""
    if len(a) < 2 or len(b) < 2:
        return None
    if np.std(a) == 0 and np.std(b) == 0:
        return 0.0 if np.mean(a) > np.mean(b) else 1.0
    return round(float(stats.ttest_ind(a, b, equal_var=False, alternative="greater").pvalue), 6)


def analyse_pacing(runs: list[Run]) -> tuple[dict[str, Any], dict[tuple[bool, int], list[Trial]]]:
    """One pacing's tables and claims, and its kept trials by configuration.

    A configuration's trials are those of its run and of its runs again (``condition(rerun=k)``); a trial
    past ``LAG_BOUND`` is counted and left out, never kept (in lockstep there is no lag).
    """
    configs: dict[tuple[bool, int], dict[str, Any]] = {}
    clean: dict[tuple[bool, int], list[Trial]] = {}
    lags: dict[str, int] = {}
    grouped: dict[tuple[bool, int], list[tuple[Run, PrimingRun]]] = {}
    for run in runs:
        data = read_run(run.recording)
        schedule = run.condition.overlay["sim"]["priming"]
        grouped.setdefault((schedule["consistent"], schedule["blank"]), []).append((run, data))
        for module, lag in data.lags.items():
            lags[module] = max(lags.get(module, 0), lag)
    for key, pairs in grouped.items():
        every = [t for _, data in pairs for t in data.trials]
        within = [t for t in every if t.lag <= LAG_BOUND]
        rerun = sum(len(data.trials) for _, data in pairs[1:])  # the first run is the configuration's own
        configs[key] = {**configuration(within),
                        "largest_tick_lag": max((lag for _, d in pairs for lag in d.lags.values()), default=0),
                        "over_lag_bound": len(every) - len(within), "rerun": rerun,
                        "largest_trial_lag": max((t.lag for t in every), default=0)}
        clean[key] = kept(within)
    amplitudes = {key: [t.amplitude() * 1000 for t in ts] for key, ts in clean.items()}
    slope = trend({b: amplitudes[(False, b)] for (c, b) in sorted(clean) if not c})
    speeds = {c: trend({b: [t.peak_speed() * 1000 for t in clean[(c, b)]] for (cc, b) in sorted(clean) if cc == c})
              for c in (True, False)}
    result = {
        "configurations": {config_name(c, b): configs[(c, b)] for (c, b) in sorted(configs)},
        "trend": slope,
        "speed_trend": {"consistent": speeds[True], "inconsistent": speeds[False]},
        "claims": [*claims(configs, amplitudes, slope), speed_claim(speeds)],
        "largest_tick_lag": lags,
    }
    return result, clean


def predictions(name: str, ablated: dict[str, Any], control: dict[str, Any]) -> list[dict[str, Any]]:
    """Each ablation's prediction (``ABLATION_TEXT``, said before it was run) against what it did, beside the
    lockstep control: the same mind, trials and seeds but for the ablated parameter."""
    mine, theirs = ablated["configurations"], control["configurations"]
    blanks = sorted({int(n.rsplit("blank", 1)[1]) for n in mine if n.startswith("inconsistent")})

    def value(configs: dict[str, Any], blank: int, key: str) -> float:
        return configs[config_name(False, blank)][key] or 0.0

    if name == "no_tension":
        amps = [value(mine, b, "amplitude_mm") for b in blanks]
        return [{"claim": "the wrong way vanishes", "holds": all(a < STRAIGHT for a in amps),
                 "evidence": f"inconsistent wrong-way mm by blank: {[round(a, 3) for a in amps]} (under {STRAIGHT})"}]
    if name == "fixed_limit":
        peaks = [value(mine, b, "peak_speed") for b in blanks]
        theirs_ = [value(theirs, b, "peak_speed") for b in blanks]
        amps = [(value(mine, b, "amplitude_mm"), value(theirs, b, "amplitude_mm")) for b in blanks]
        return [
            {"claim": "the same peak speed at every blank (within 1 %)",
             "holds": max(peaks) - min(peaks) <= 0.01 * max(max(peaks), 1e-9),
             "evidence": f"inconsistent peak m/s by blank {[round(v, 4) for v in peaks]}; the control's "
                         f"{[round(v, 4) for v in theirs_]}"},
            {"claim": "about the same wrong way (within 15 %)",
             "holds": all(abs(a - c) <= 0.15 * max(c, 1e-9) for a, c in amps),
             "evidence": "wrong-way mm against the control's: " + ", ".join(f"{a:.2f}/{c:.2f}" for a, c in amps)},
        ]
    later = [value(mine, b, "onset_after_mask") - value(theirs, b, "onset_after_mask") for b in blanks]
    short, long_ = blanks[0], blanks[-1]
    amp = {b: (value(mine, b, "amplitude_mm"), value(theirs, b, "amplitude_mm")) for b in (short, long_)}
    return [
        {"claim": "the onset comes later", "holds": all(d > 0 for d in later),
         "evidence": f"onset later than the control's by {[round(d, 1) for d in later]} ticks, blank by blank"},
        {"claim": f"less wrong way at blank {long_}", "holds": amp[long_][0] < amp[long_][1],
         "evidence": f"{amp[long_][0]:.2f} mm against the control's {amp[long_][1]:.2f}"},
        {"claim": f"about the same wrong way at blank {short} (within 30 %)",
         "holds": abs(amp[short][0] - amp[short][1]) <= 0.3 * max(amp[short][1], 1e-9),
         "evidence": f"{amp[short][0]:.2f} mm against the control's {amp[short][1]:.2f}"},
    ]


def analyse(runs: dict[str, list[Run]], out: Path, size: Size,
            ablated: dict[str, list[Run]] | None = None) -> dict[str, Any]:
    """Both pacings' tables, figures, CSV and summary in `out`; and each ablation's, in lockstep."""
    summary: dict[str, Any] = {"size": {"trials": size.trials, "control_trials": size.control_trials,
                                        "blanks": list(size.blanks), "rate": size.rate}, "pacings": {},
                               "provenance": provenance(SCENARIO), "origins": ORIGINS}
    clean: dict[str, dict[tuple[bool, int], list[Trial]]] = {}
    for pacing, pacing_runs in runs.items():
        summary["pacings"][pacing], clean[pacing] = analyse_pacing(pacing_runs)
    summary["ablations"] = {}
    for name, ablation_runs in (ablated or {}).items():
        summary["ablations"][name], clean[f"ablation_{name}"] = analyse_pacing(ablation_runs)
        control = summary["pacings"].get("lockstep")
        if control is not None:
            summary["ablations"][name]["predictions"] = predictions(name, summary["ablations"][name], control)
    _plot(clean, summary, out)
    _plot_mechanism(clean, out)
    _write_csv(clean, out)
    example_trial([r for rs in runs.values() for r in rs], out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "summary.txt").write_text(text(summary))
    return summary


def text(summary: dict[str, Any]) -> str:
    """Table 4, Table 5, the trend, timing and claims beside the dissertation's, as text."""
    lines: list[str] = []
    if "provenance" in summary:
        lines.append(provenance_line("priming", summary["provenance"]))
    for origin, what in summary.get("origins", {}).items():
        lines.append(f"from {origin}: {what}")
    for pacing, result in summary["pacings"].items():
        configs = result["configurations"]
        blanks = sorted({int(n.rsplit("blank", 1)[1]) for n in configs})
        head = "".join(f"{f'blank {b}':>16s}" for b in blanks)
        lines += _table(pacing, result, blanks, head, summary)
    for name, result in summary.get("ablations", {}).items():
        configs = result["configurations"]
        blanks = sorted({int(n.rsplit("blank", 1)[1]) for n in configs})
        lines += [f"== ablation {name} (lockstep): {ABLATION_TEXT[name]}", f"{'':14s}" + "".join(
            f"{f'blank {b}':>16s}" for b in blanks)]
        for key, label in (("amplitude_mm", "wrong way mm"), ("onset_after_mask", "onset (ticks)"),
                           ("tension_other_at_start", "tension other"), ("tension_own_at_start", "tension own"),
                           ("peak_speed", "peak m/s")):
            for consistent in (True, False):
                cells = [_fmt(configs[config_name(consistent, b)][key]) for b in blanks]
                lines.append(f"{label + ' ' + ('c' if consistent else 'i'):14s}" + "".join(f"{x:>16s}" for x in cells))
        for c in result.get("predictions", []):
            lines.append(f"  [{'as predicted' if c['holds'] else 'NOT AS PREDICTED'}] {c['claim']}: {c['evidence']}")
        lines.append("")
    return "\n".join(lines)


def _table(pacing: str, result: dict[str, Any], blanks: list[int], head: str, summary: dict[str, Any]) -> list[str]:
    """One pacing's tables."""
    lines: list[str] = []
    configs = result["configurations"]
    lines += [f"== {pacing} pacing" + (f" (LIDA_RATE {summary['size']['rate']:g})" if pacing == "realtime" else
                                        " (the control: deterministic but for the finger sensor's seeded noise)"),
              "Table 4: trials kept (ours / the chapter's of 1,000)", f"{'':14s}{head}"]
    for consistent in (True, False):
        cells = []
        for b in blanks:
            c = configs[config_name(consistent, b)]
            cells.append(f"{c['kept']}/{c['trials']} ({TABLE4[consistent][b]})")
        lines.append(f"{'consistent' if consistent else 'inconsistent':14s}" + "".join(f"{x:>16s}" for x in cells))
    for consistent in (True, False):
        cells = [f"{configs[config_name(consistent, b)]['over_lag_bound']}, "
                 f"{configs[config_name(consistent, b)]['rerun']}" for b in blanks]
        tag = "c" if consistent else "i"
        lines.append(f"{'past lag ' + tag:14s}" + "".join(f"{x:>16s}" for x in cells))
    lines.append(f"  (past lag: trials whose largest lag passed {LAG_BOUND} ticks, left out before the discards above,"
                 " and how many were run again)")
    lines += ["Table 5: inconsistent, std of the distance across trials (mm; the chapter's in brackets)"]
    for key, label in (("std_at_max_amplitude", "max amplitude"), ("std_at_arrival", "arrival")):
        which = "max_amplitude" if key == "std_at_max_amplitude" else "arrival"
        cells = [f"{_fmt(configs[config_name(False, b)].get(key))} ({TABLE5[which][b]:.2f})" for b in blanks]
        lines.append(f"{label:14s}" + "".join(f"{x:>16s}" for x in cells))
    for key, label in (("amplitude_mm", "wrong way mm"), ("onset_after_mask", "onset (ticks)"),
                       ("prime_plan_after_prime", "prime plan"), ("mask_plan_after_mask", "mask plan"),
                       ("tension_other_at_start", "tension other"), ("tension_own_at_start", "tension own"),
                       ("arrival_after_mask", "arrival"), ("running_time_std", "arrival std"),
                       ("peak_speed", "peak m/s"), ("arrival_period", "arrival period"),
                       ("no_arrival", "no arrival"), ("largest_tick_lag", "largest lag")):
        for consistent in (True, False):
            cells = [_fmt(configs[config_name(consistent, b)][key]) for b in blanks]
            tag = "c" if consistent else "i"
            lines.append(f"{label + ' ' + tag:14s}" + "".join(f"{x:>16s}" for x in cells))
    t = result["trend"]
    lines.append(f"wrong-way amplitude against the blank: {t['slope_mm_per_10_ticks']} mm per 10 ticks "
                 f"(one-sided p {t['p']})")
    for c in result["claims"]:
        lines.append(f"  [{'holds' if c['holds'] else 'DOES NOT HOLD'}] {c['claim']}: {c['evidence']}")
    lags = result["largest_tick_lag"]
    if lags:
        lines.append("largest tick lag (health): " + ", ".join(f"{m} {v}" for m, v in sorted(lags.items())))
    lines.append("")
    return lines


def _fmt(value: Any) -> str:
    return "-" if value is None else f"{value:.2f}"


def _past_the_bound(latest: list[Run], round_: int, seed: int, rate: float) -> list[Condition]:
    """For each configuration with trials past the lag bound in the latest round's runs, as many run again."""
    missing: dict[tuple[bool, int], int] = {}
    for run in latest:
        schedule = run.condition.overlay["sim"]["priming"]
        past = sum(1 for t in read_run(run.recording).trials if t.lag > LAG_BOUND)
        if past:
            missing[(schedule["consistent"], schedule["blank"])] = past
    return [condition(c, b, n, "realtime", seed, rate, rerun=round_) for (c, b), n in sorted(missing.items())]


def _plot(clean: dict[str, dict[tuple[bool, int], list[Trial]]], summary: dict[str, Any], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for pacing, by_config in clean.items():
        fig, ax = plt.subplots(figsize=(7.5, 4.5))
        blanks = sorted({b for _, b in by_config})
        for consistent, cmap in ((True, plt.cm.Blues), (False, plt.cm.Reds)):
            for i, b in enumerate(blanks):
                curve = trajectory(by_config[(consistent, b)])
                if not curve["t"]:
                    continue
                colour = cmap(0.45 + 0.55 * i / max(1, len(blanks) - 1))
                label = f"{'consistent' if consistent else 'inconsistent'}, blank {b}"
                ax.plot(curve["t"], curve["mean"], color=colour, lw=1.2, label=label)
        for b in blanks:
            ax.axvline(PRIME + b, color="grey", ls=":", lw=0.8)
        ax.axhline(10, color="k", lw=0.5, ls="--")
        ax.set_xlabel("ticks (ms) since prime onset")
        ax.set_ylabel("distance to the target (mm)")
        ax.set_title(f"Fig. 28 ({pacing}): mean distance to the red mask, drawn from mask onset (dotted)", fontsize=9)
        ax.legend(fontsize=6.5, ncol=2)
        ax.grid(alpha=0.3)
        fig.savefig(out / f"fig28_{pacing}.png", dpi=130, bbox_inches="tight")
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3.8))
    for pacing, result in summary["pacings"].items():
        configs = result["configurations"]
        blanks = sorted({int(n.rsplit("blank", 1)[1]) for n in configs})
        for consistent, marker in ((False, "o"), (True, "s")):
            rows = [configs[config_name(consistent, b)] for b in blanks]
            ax.errorbar(blanks, [r["amplitude_mm"] or 0 for r in rows], yerr=[r["amplitude_mm_std"] or 0 for r in rows],
                        marker=marker, capsize=3,
                        label=f"{pacing}, {'consistent' if consistent else 'inconsistent'}")
    ax.set_xlabel("blank (ticks)")
    ax.set_ylabel("wrong-way amplitude (mm, mean +- std)")
    ax.set_title("The priming effect grows with the blank", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.savefig(out / "amplitude_vs_blank.png", dpi=130, bbox_inches="tight")
    plt.close(fig)


def _plot_mechanism(clean: dict[str, dict[tuple[bool, int], list[Trial]]], out: Path) -> None:
    """Where the amplitude comes from (``priming_mechanism.png``), every kept inconsistent trial a point:
    when the two plans were made and when the behavior started them (from mask onset); the difference of
    their tensions then against the wrong-way amplitude; the amplitude against the blank for each set
    (the pacings and the ablations); and each trial's peak speed against how far it went the wrong way
    (line 1609), consistent trials too."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (when, why, blank, fast) = plt.subplots(1, 4, figsize=(17, 3.9))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, by_config) in enumerate(sorted(clean.items())):
        colour = colours[i % len(colours)]
        trials = [t for (consistent, _), ts in sorted(by_config.items()) if not consistent for t in ts]
        if not trials:
            continue
        jitter = (i - len(clean) / 2) * 0.8
        for attr, marker, label in (("prime_plan", "v", "prime plan made"), ("mask_plan", "^", "mask plan made"),
                                    ("start", "o", "behavior starts both")):
            ticks = [(t.blank, getattr(t, attr), t.mask_onset) for t in trials]
            points = [(b + jitter, k - onset) for b, k, onset in ticks if k is not None]
            if points:
                when.scatter(*zip(*points, strict=True), s=9, marker=marker, color=colour, alpha=0.6,
                             label=f"{name}: {label}")
        started = [(t.tension(own=False), t.tension(own=True), t.amplitude() * 1000) for t in trials]
        pairs = [(other - own, amp) for other, own, amp in started if other is not None and own is not None]
        if pairs:
            why.scatter(*zip(*pairs, strict=True), s=9, color=colour, alpha=0.6, label=name)
        blanks = sorted({b for (c, b) in by_config if not c})
        means = [_mean([t.amplitude() * 1000 for t in by_config[(False, b)]]) or 0.0 for b in blanks]
        blank.plot(blanks, means, marker="o", color=colour, label=name)
        every = [t for ts in by_config.values() for t in ts]
        fast.scatter([t.amplitude() * 1000 for t in every], [t.peak_speed() for t in every], s=9, color=colour,
                     alpha=0.6, label=name)
    when.axhline(0, color="k", lw=0.6)
    when.set_xlabel("blank (ticks)")
    when.set_ylabel("tick, from mask onset")
    when.set_title("the dorsal path makes the plans; the conscious path starts them", fontsize=8)
    when.legend(fontsize=5, ncol=1)
    why.set_xlabel("tension of the other plan - its own, when started")
    why.set_ylabel("wrong-way amplitude (mm)")
    why.set_title("the amplitude follows the tensions' difference", fontsize=8)
    why.legend(fontsize=6)
    blank.set_xlabel("blank (ticks)")
    blank.set_ylabel("mean wrong-way amplitude (mm)")
    blank.set_title("inconsistent trials, each set", fontsize=8)
    blank.legend(fontsize=6)
    fast.set_xlabel("wrong-way amplitude (mm)")
    fast.set_ylabel("peak speed (m/s)")
    fast.set_title("the further astray, the faster the correction", fontsize=8)
    fast.legend(fontsize=6)
    for ax in (when, why, blank, fast):
        ax.grid(alpha=0.3)
    fig.savefig(out / "priming_mechanism.png", dpi=130, bbox_inches="tight")
    plt.close(fig)


def _write_csv(clean: dict[str, dict[tuple[bool, int], list[Trial]]], out: Path) -> None:
    with open(out / "priming_trials.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["pacing", "consistent", "blank", "trial", "target", "prime_onset", "mask_onset", "prime_plan",
                    "mask_plan", "start", "tension_own", "tension_other", "arrived", "running_time", "amplitude_mm",
                    "peak_speed", "rest"])
        for pacing, by_config in clean.items():
            for (consistent, blank), trials in sorted(by_config.items()):
                for t in trials:
                    w.writerow([pacing, consistent, blank, t.index, t.target, t.prime_onset, t.mask_onset, t.prime_plan,
                                t.mask_plan, t.start, t.tension(True), t.tension(False), t.arrived, t.running_time,
                                round(t.amplitude() * 1000, 4), round(t.peak_speed(), 4), t.rest])
    with open(out / "fig28.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["pacing", "consistent", "blank", "ticks_since_prime", "mean_mm", "std_mm", "trials"])
        for pacing, by_config in clean.items():
            for (consistent, blank), trials in sorted(by_config.items()):
                curve = trajectory(trials)
                for t, m, s in zip(curve["t"], curve["mean"], curve["std"], strict=True):
                    w.writerow([pacing, consistent, blank, t, round(m, 4), round(s, 4), len(trials)])


def main(
    out: Path,
    quick: bool,
    seed: int = 0,
    port: int = 7600,
    replot: bool = False,
    trials: int | None = None,
    control_trials: int | None = None,
    rate: float | None = None,
    pacings: tuple[str, ...] | None = None,
    ablations: bool = True,
    fresh: bool = False,
) -> int:
    """Run the priming experiment (resuming an interrupted one; with replot, reuse its recordings)."""
    size = QUICK if quick else FULL
    size = replace(size, trials=trials or size.trials, control_trials=control_trials or size.control_trials,
                   rate=rate or size.rate, pacings=pacings or size.pacings)
    runs = {}
    for pacing in size.pacings:
        print(f"-- {pacing} pacing: {len(size.blanks) * 2} configurations", flush=True)
        latest = runs_for(conditions(size, pacing, seed), out / pacing, port, replot, resume=not fresh)
        runs[pacing] = list(latest)
        for k in range(1, RERUNS + 1) if pacing == "realtime" else ():
            again = _past_the_bound(latest, k, seed, size.rate)
            if replot:  # the runs again that were made (a run stopped short may not have made them all)
                folder = runs_folder(out / pacing) / "recordings"
                again = [c for c in again if (folder / f"{c.name}.mcap").is_file()]
            if not again:
                break
            print(f"-- realtime: {sum(c.ticks for c in again) // 1000} s of trials past the lag bound "
                  f"({LAG_BOUND} ticks), run again (round {k})", flush=True)
            latest = runs_for(again, out / pacing, port, replot, resume=True)
            runs[pacing] += latest
    ablated = {}
    for name in ABLATIONS if ablations else ():
        print(f"-- ablation {name} (lockstep): {len(size.blanks) * 2} configurations", flush=True)
        sets = [condition(c, b, size.control_trials, "lockstep", seed, ablation=name)
                for c in (True, False) for b in size.blanks]
        ablated[name] = runs_for(sets, out / f"ablation_{name}", port, replot, resume=not fresh)
    summary = analyse(runs, out, size, ablated)
    print(text(summary))
    print(f"figures, CSV, recordings and summary in {out}")
    return 0
