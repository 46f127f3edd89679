"""`lida summary FILE.mcap`: what a run did, in a few lines, from its recording.

`facts(path)` reads the recording once (a file cut short too: its complete chunks) into a
`Summary` of plain facts; `format_outcome` turns them into text whose first line is the outcome:
for the arm's worlds whether the object was lifted (a failed grip says FAILED or NOT LIFTED), for
the wheeled robot how far it and the boxes went, for the finger how many trials reached the
target. `lida run` prints the same at its end.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError

from lida.recordings.reader import PathLike, finished, metadata, read
from services.runtime.envelope import DecodeError, Message


@dataclass
class Summary:
    """The facts of one run. Ticks are the envelopes' (1 tick = 1 ms); None: not in the recording."""

    path: str
    finished: bool = False
    scenario: str | None = None
    pacing: str | None = None
    seed: str | None = None
    declared_ticks: int | None = None
    first_tick: int | None = None
    last_tick: int | None = None
    messages: int = 0
    read_error: str | None = None
    behaviors: list[dict[str, Any]] = field(default_factory=list)  # {tick, id, scheme, action}
    broadcasts: int = 0
    contents: dict[str, int] = field(default_factory=dict)  # content label -> times it won, most first
    plans: dict[str, dict[str, Any]] = field(default_factory=dict)  # plan -> {first, last, commands, modules}
    expectations: list[dict[str, Any]] = field(default_factory=list)  # {codelet, behavior, tick, points, ends}
    checkpoints: list[dict[str, Any]] = field(default_factory=list)  # {tick, codelet, point, behavior}
    stops: list[dict[str, Any]] = field(default_factory=list)  # the SMS's stop reports (lift): {tick, plan, error}
    world: str | None = None  # "object" (the arm), "robot" (push), "finger" (priming)
    sim: dict[str, Any] = field(default_factory=dict)
    health: dict[str, dict[str, int]] = field(default_factory=dict)  # module -> worst invalid, dropped, tick_lag...
    recorder: dict[str, int] = field(default_factory=dict)  # dropped, undecodable (the recorder's metadata)

    def as_dict(self) -> dict[str, Any]:
        """For --json."""
        return {"outcome": outcome(self), **asdict(self)}


def _tick_span(s: Summary, tick: int) -> None:
    s.first_tick = tick if s.first_tick is None else min(s.first_tick, tick)
    s.last_tick = tick if s.last_tick is None else max(s.last_tick, tick)


def _label(coalition: dict[str, Any], expectation_ids: set[str]) -> str:
    """What a broadcast carried: its nodes' ids ('check point X' for an expectation codelet's)."""
    ids = "+".join(str(n.get("id")) for n in coalition.get("nodes", []) if isinstance(n, dict)) or "(nothing)"
    codelet = coalition.get("codelet")
    return f"check point {ids}" if codelet in expectation_ids or str(codelet).startswith("expectation") else ids


class _World:
    """What the simulator's ground truth says, gathered message by message."""

    def __init__(self) -> None:
        self.kind: str | None = None
        self.last: tuple[int, dict[str, Any]] | None = None
        self.first_lifted: int | None = None
        self.max_rise = 0.0
        self.robot_path = 0.0
        self.robot_prev: tuple[int, list[float]] | None = None
        self.boxes_start: list[list[float]] | None = None
        self.trials: dict[int, dict[str, Any]] = {}

    def observe(self, tick: int, body: dict[str, Any]) -> None:
        if self.last is None or tick >= self.last[0]:
            self.last = (tick, body)
        if "finger" in body:
            self.kind = "finger"
            trial = body.get("trial", -1)
            if isinstance(trial, int) and trial >= 0:
                self.trials[trial] = {"arrived": body.get("arrived", -1), "ended": body.get("ended", -1)}
        elif "robot" in body:
            self.kind = "robot"
            robot = body["robot"]
            if self.robot_prev is not None and tick > self.robot_prev[0]:
                self.robot_path += math.dist(robot[:2], self.robot_prev[1][:2])
            self.robot_prev = (tick, robot)
            if self.boxes_start is None:
                self.boxes_start = body.get("boxes") or []
        elif body.get("object") is not None:
            self.kind = "object"
            if _lifted(body):  # off the ground in the grippers (an object taken away is off the ground too)
                self.max_rise = max(self.max_rise, float(body.get("object_rise") or 0.0))
                if self.first_lifted is None or tick < self.first_lifted:
                    self.first_lifted = tick
        elif "tips" in body and self.kind is None:
            self.kind = "arm"  # the arm's world with no object in it

    def facts(self) -> dict[str, Any]:
        if self.last is None:
            return {}
        tick, body = self.last
        if self.kind == "object":
            out = {"lifted": _lifted(body), "held": bool(body.get("object_held")),
                   "rise_m": round(float(body.get("object_rise") or 0.0), 4) + 0.0, "max_rise_m": self.max_rise,
                   "first_lifted": self.first_lifted, "at_tick": tick}
            if "trial_start" in body:  # lift trials: the index of the current one
                out["trials"] = int(body.get("trial", -1)) + 1
            return out
        if self.kind == "robot":
            moved = [math.dist(a, b) for a, b in zip(self.boxes_start or [], body.get("boxes") or [], strict=False)]
            return {"robot_path_m": self.robot_path, "boxes_moved_m": moved, "at_tick": tick}
        if self.kind == "finger":
            ended = {k: v for k, v in self.trials.items() if isinstance(v["ended"], int) and v["ended"] >= 0}
            arrived = sum(1 for v in ended.values() if isinstance(v["arrived"], int) and v["arrived"] >= 0)
            return {"trials": len(self.trials), "ended": len(ended), "arrived": arrived, "at_tick": tick}
        return {"at_tick": tick}


def _lifted(truth: dict[str, Any]) -> bool:
    """The simulator's view of a lift: the object off the ground and held between both fingers."""
    return bool(truth.get("object_lifted")) and bool(truth.get("object_held"))


def _int(text: str | None) -> int | None:
    try:
        return int(text) if text is not None else None
    except ValueError:
        return None


def facts(path: PathLike) -> Summary:
    """Everything the summary says, from one pass over the recording (a truncated one too)."""
    s = Summary(str(path))
    try:
        s.finished = finished(path)
        meta = metadata(path)
    except (McapError, OSError, ValueError) as exc:
        s.read_error = str(exc)
        return s
    run = meta.get("lida.run", {})
    s.scenario, s.pacing, s.seed = run.get("scenario"), run.get("pacing"), run.get("seed")
    s.declared_ticks = _int(run.get("ticks"))
    counts = meta.get("lida.counts", {})
    s.recorder = {k: _int(counts.get(k)) or 0 for k in ("dropped", "undecodable") if k in counts}
    reading = _Reading(s)
    try:
        for rec in read(path, tolerate_truncation=True):
            reading.take(rec.topic, rec.message)
    except (McapError, DecodeError, KeyError, ValueError) as exc:  # a damaged file: keep what came before
        s.read_error = str(exc)
    s.behaviors.sort(key=lambda b: b["tick"])
    s.checkpoints.sort(key=lambda c: c["tick"])
    s.contents = dict(reading.contents.most_common())
    s.world, s.sim = reading.world.kind, reading.world.facts()
    return s


class _Reading:
    """One pass over a recording's messages into a Summary: one method per channel the summary reads."""

    def __init__(self, s: Summary) -> None:
        self.s = s
        self.world = _World()
        self.contents: Counter[str] = Counter()
        self.expectation_ids: set[str] = set()
        self._channels = {
            ("procedural", "behavior"): self._behavior,
            ("procedural", "expectation"): self._expectation,
            ("global_workspace", "broadcast"): self._broadcast,
            ("sms", "motor"): self._motor,
            ("sms", "estimate"): self._estimate,
            ("sim", "truth"): lambda tick, body: self.world.observe(tick, body),
        }

    def take(self, topic: str, m: Message) -> None:
        self.s.messages += 1
        _tick_span(self.s, m.tick)
        parts = topic.split("/")
        if len(parts) < 4:
            return
        module, channel = parts[2], parts[3]
        if channel == "health":
            self._health(module, m.body)
        elif (module, channel) in self._channels:
            self._channels[(module, channel)](m.tick, m.body)

    def _health(self, module: str, body: dict[str, Any]) -> None:
        worst = self.s.health.setdefault(module, {})
        for k in ("invalid", "dropped", "tick_lag", "skipped"):
            if isinstance(body.get(k), int):
                worst[k] = max(worst.get(k, 0), body[k])

    def _behavior(self, tick: int, body: dict[str, Any]) -> None:
        behavior = {"tick": tick, "id": body.get("id"), "scheme": body.get("scheme"), "action": body.get("action")}
        self.s.behaviors.append(behavior)

    def _expectation(self, tick: int, body: dict[str, Any]) -> None:
        self.expectation_ids.add(body.get("id"))
        points = [p.get("id") for p in body.get("points", [])]
        self.s.expectations.append(
            {"tick": tick, "codelet": body.get("id"), "behavior": body.get("behavior"), "points": points,
             "ends": body.get("ends", [])}
        )

    def _broadcast(self, tick: int, body: dict[str, Any]) -> None:
        coalition = body.get("coalition") or {}
        self.s.broadcasts += 1
        self.contents[_label(coalition, self.expectation_ids)] += 1
        if coalition.get("codelet") in self.expectation_ids:
            for node in coalition.get("nodes", []):
                self.s.checkpoints.append({"tick": tick, "codelet": coalition.get("codelet"),
                                           "point": node.get("id"), "behavior": node.get("behavior")})

    def _motor(self, tick: int, body: dict[str, Any]) -> None:
        plan = self.s.plans.setdefault(str(body.get("plan")), {"first": tick, "last": tick, "commands": 0,
                                                               "modules": []})
        plan["first"], plan["last"] = min(plan["first"], tick), max(plan["last"], tick)
        plan["commands"] += 1
        module_name = body.get("module")
        if module_name and (not plan["modules"] or plan["modules"][-1] != module_name):
            plan["modules"].append(module_name)

    def _estimate(self, tick: int, body: dict[str, Any]) -> None:
        if isinstance(body.get("stop"), dict):
            self.s.stops.append({"tick": tick, "plan": body.get("plan"), "error": body["stop"].get("error")})


def _complete(s: Summary) -> bool:
    return s.finished and s.read_error is None


def outcome(s: Summary) -> str:
    """The first line: what happened, with SUCCEEDED / FAILED / NOT LIFTED where there is an object."""
    if s.read_error and not s.messages:
        return f"UNREADABLE: {s.read_error}"
    ends = f": it ends at tick {s.last_tick}" if s.last_tick is not None else ""
    cut = "" if _complete(s) else f" (recording incomplete{ends})"
    if s.world == "object":
        return _object_outcome(s) + cut
    if s.world == "robot":
        sim = s.sim
        boxes = sim["boxes_moved_m"]
        furthest = f", the boxes up to {max(boxes):.3f} m" if boxes else ""
        return f"PUSHED: the robot went {sim['robot_path_m']:.2f} m{furthest} by tick {sim['at_tick']}" + cut
    if s.world == "finger":
        sim = s.sim
        return (f"POINTED: {sim['arrived']} of {sim['ended']} finished trials reached the target"
                f" ({sim['trials']} trials begun)") + cut
    if s.world == "arm":
        return (f"NO OBJECT in the arm's world: {len(s.behaviors)} behaviors, {s.broadcasts} broadcasts, "
                f"{sum(p['commands'] for p in s.plans.values())} motor commands") + cut
    if not s.messages:
        return "EMPTY: the recording holds no messages" + cut
    return f"RAN: {len(s.behaviors)} behaviors, {s.broadcasts} broadcasts, no simulator truth recorded" + cut


def _object_outcome(s: Summary) -> str:
    sim, plan = s.sim, next(iter(s.plans), None)
    name = (plan or "grip").split(",")[0].upper()
    last_point = s.checkpoints[-1] if s.checkpoints else None
    where = f"; the SMS's plan '{plan}' ran" if plan else "; no motor plan ran"
    if last_point:
        where += f", its expectation's last check point '{last_point['point']}' at tick {last_point['tick']}"
    if sim["lifted"]:
        return (f"{name} SUCCEEDED: object lifted {sim['rise_m']:.3f} m (first off the ground at tick "
                f"{sim['first_lifted']}), {'held' if sim['held'] else 'not held'} at tick {sim['at_tick']}")
    if sim["first_lifted"] is not None:
        return (f"{name} FAILED: the object was lifted at tick {sim['first_lifted']} but is down again at tick "
                f"{sim['at_tick']}{where}")
    ended = any(c["point"] in e["ends"] for e in s.expectations[-1:] for c in s.checkpoints
                if c["behavior"] == e["behavior"])
    if not _complete(s) or (s.expectations and not ended):
        return f"NOT LIFTED: the object was not lifted by tick {sim['at_tick']}, the grip still under way{where}"
    if not plan:
        return f"NOT LIFTED: the object stayed on the ground{where}"
    return f"{name} FAILED: the object was never lifted{where}"


def _ticks(ticks: list[int]) -> str:
    shown = [str(t) for t in ticks] if len(ticks) <= 5 else [*map(str, ticks[:3]), "...", str(ticks[-1])]
    return ", ".join(shown)


def format_outcome(s: Summary) -> str:
    """A handful of lines: the outcome, the run, behaviors, broadcasts, the SMS, the simulator, health."""
    lines = [outcome(s)]
    if s.read_error and not s.messages:
        return lines[0]
    span = "-" if s.first_tick is None else f"{s.first_tick}..{s.last_tick}"
    of = f" ({s.declared_ticks} declared)" if s.declared_ticks else " (until stopped)" if s.declared_ticks == 0 else ""
    state = "finished" if s.finished else "INCOMPLETE (no footer: the recorder was stopped before it finished)"
    lines.append(f"run: {s.scenario or 'unknown'} scenario, {s.pacing or 'unknown'} pacing, seed {s.seed or '?'}, "
                 f"ticks {span}{of}, {s.messages} messages, {state}: {s.path}")
    by_scheme: dict[str, list[int]] = {}
    for b in s.behaviors:
        by_scheme.setdefault(str(b["scheme"]), []).append(b["tick"])
    lines.append(f"behaviors ({len(s.behaviors)}): "
                 + ("; ".join(f"{k} x{len(v)} at {_ticks(v)}" for k, v in by_scheme.items()) or "none selected"))
    top = list(s.contents.items())
    others = len(top) - 4
    won = ", ".join(f"{k} x{n}" for k, n in top[:4]) + (f", {others} other{'s' * (others > 1)}" if others > 0 else "")
    lines.append(f"broadcasts ({s.broadcasts}): " + (won or "none"))
    if s.plans:
        plans = "; ".join(f"plan '{k}' ticks {p['first']}..{p['last']} ({p['commands']} commands, "
                          f"{' > '.join(p['modules'][:8])}{' > ...' if len(p['modules']) > 8 else ''})"
                          for k, p in s.plans.items())
        lines.append(f"SMS: {plans}")
    else:
        lines.append("SMS: no motor commands")
    for e in s.expectations:
        reached = [c for c in s.checkpoints if c["behavior"] == e["behavior"] or c["behavior"] is None]
        seen = ", ".join(f"{c['point']} at tick {c['tick']}" for c in reached) or "none broadcast"
        ended = next((c["point"] for c in reached if c["point"] in e["ends"]), None)
        end = f"; ended by '{ended}'" if ended else "; not ended"
        lines.append(f"  expectation of {e['behavior']} (tick {e['tick']}), check points "
                     f"{'/'.join(map(str, e['points']))}: {seen}{end}")
    if s.stops:
        errors = ", ".join(f"{1000 * x['error']:+.1f} mm" for x in s.stops[:6] if isinstance(x["error"], (int, float)))
        errors = f"; estimate errors {errors}" if errors else ""
        lines.append(f"  the SMS stopped a plan {len(s.stops)} times{errors}")
    lines.append("sim: " + _sim_line(s))
    lines.append("health: " + _health_line(s))
    return "\n".join(lines)


def _sim_line(s: Summary) -> str:
    sim = s.sim
    if s.world == "object":
        trials = f", {sim['trials']} trials" if "trials" in sim else ""
        return (f"object lifted {'yes' if sim['lifted'] else 'NO'}, {sim['rise_m']:.3f} m up at tick {sim['at_tick']} "
                f"(highest held {sim['max_rise_m']:.3f} m), {'held' if sim['held'] else 'not held'}{trials}")
    if s.world == "robot":
        moved = ", ".join(f"{d:.3f}" for d in sim["boxes_moved_m"])
        return f"robot travelled {sim['robot_path_m']:.2f} m; boxes moved {moved} m (to tick {sim['at_tick']})"
    if s.world == "finger":
        return f"{sim['trials']} trials begun, {sim['ended']} ended, {sim['arrived']} arrived at the target"
    if s.world == "arm":
        return f"no object in the world (to tick {sim['at_tick']})"
    return "no ground truth recorded"


def _health_line(s: Summary) -> str:
    worst = {k: max((h.get(k, 0) for h in s.health.values()), default=0) for k in ("tick_lag", "skipped")}
    total = {k: sum(h.get(k, 0) for h in s.health.values()) for k in ("invalid", "dropped")}
    bad = sorted(m for m, h in s.health.items() if h.get("invalid") or h.get("dropped"))
    modules = (f"max lag {worst['tick_lag']} ticks, {worst['skipped']} skipped, {total['invalid']} invalid, "
               f"{total['dropped']} dropped" + (f" ({', '.join(bad)})" if bad else "")
               + f" over {len(s.health)} modules") if s.health else "no health reports"
    rec = ", ".join(f"{v} {k}" for k, v in s.recorder.items()) if s.recorder else "no recorder totals"
    state = "" if _complete(s) else "; recording INCOMPLETE" + (f" ({s.read_error})" if s.read_error else "")
    return f"{modules}; recorder: {rec}{state}"


def main(argv: list[str]) -> int:
    """`lida summary FILE [--json]`."""
    p = argparse.ArgumentParser(prog="lida summary", description=__doc__.splitlines()[0])
    p.add_argument("file", help="a recording (.mcap), finished or cut short")
    p.add_argument("--json", action="store_true", help="also print the facts as JSON")
    args = p.parse_args(argv)
    if not Path(args.file).is_file():
        print(f"lida summary: no such file: {args.file}", file=sys.stderr)
        return 2
    s = facts(args.file)
    print(format_outcome(s))
    if args.json:
        print(json.dumps(s.as_dict(), indent=2, default=str))
    return 1 if s.read_error and not s.messages else 0
