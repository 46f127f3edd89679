"""The checks of one candidate run: each returns the failures it found, as lines a person can act on.

Lockstep makes a module's outputs, watermarks and manifests a function of its inputs, so they
are compared with the recording exactly (the first difference, with the path of the field).
Realtime makes only the rules checkable: the schedule, seqs, manifests that name what was
sent, and, where the module has a Python core, outputs that core reproduces from the manifests.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

from lida.recordings.replay import Recording, _diff, replay_recording
from services.runtime.envelope import DecodeError, Message, decode
from services.runtime.schemas import registry
from services.runtime.step import STEP, Expander
from services.runtime.trust import HORIZON

from .plan import Plan
from .session import Run
from .wire import Captured, Liveliness

HEALTH_GAP_S = 3.0  # health is about once a second; more than this between two is a fault


@dataclass
class Outcome:
    """The checks' verdict on one run, and the figures worth printing."""

    pacing: str
    failures: list[str] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.failures


@dataclass
class Heard:
    """The candidate's messages, decoded and validated, by channel, in arrival order."""

    by_channel: dict[str, list[tuple[float, Message]]]
    problems: list[str]


def hear(plan: Plan, captured: list[Captured]) -> Heard:
    """Decode and validate every captured message; keys, envelopes and schemas that are wrong are problems."""
    channels = {STEP, "health"}
    if plan.is_clock:
        channels.add("clock")
    by_channel: dict[str, list[tuple[float, Message]]] = defaultdict(list)
    problems: list[str] = []
    prefix = f"{plan.prefix}/{plan.module}/"
    expander = Expander(plan.prefix)
    for item in captured:
        channel = item.key[len(prefix) :] if item.key.startswith(prefix) else item.key
        if channel not in channels:
            problems.append(f"{item.key}: not a key of {plan.module} (protocol 2 publishes {sorted(channels)})")
            continue
        try:
            message = decode(item.payload, item.key)
        except DecodeError as exc:
            problems.append(f"{item.key}: {exc}")
            continue
        if _fits(plan, channel, message, problems):
            by_channel[channel].append((item.at, message))
            if channel == STEP:  # and what it carries, as the recording holds it
                for carried in expander.expand(message):
                    name = carried.key[len(prefix) :]
                    published = sorted(plan.mind[plan.module].publishes)
                    if name not in (*published, "manifest", "watermark"):
                        problems.append(f"{item.key} seq {message.seq}: an output on {name!r}, not a channel of "
                                        f"{plan.module} (mind.toml publishes {published})")
                    elif _fits(plan, name, carried, problems):
                        by_channel[name].append((item.at, carried))
    return Heard(dict(by_channel), problems)


def _fits(plan: Plan, channel: str, message: Message, problems: list[str]) -> bool:
    """True if `message` fits its channel's schema and comes from the candidate; else a problem noted."""
    schema = registry()[plan.mind.schema_of(plan.module, channel)]
    reason = schema.errors(message)
    if reason is not None:
        problems.append(f"{message.key} seq {message.seq} (tick {message.tick}): {reason}")
        return False
    if message.src != plan.module:
        problems.append(f"{message.key} seq {message.seq}: src {message.src!r}, expected {plan.module!r}")
        return False
    return True


def common(plan: Plan, run: Run, heard: Heard, alive: Liveliness) -> list[str]:
    """What every run must show, whatever the pacing."""
    failures = list(heard.problems[:5])
    if run.stall:
        failures.append(run.stall)
    early = [m for ms in heard.by_channel.values() for at, m in ms if at < run.barrier_at]
    if early:
        first = min(early, key=lambda m: m.tick)
        failures.append(f"published before the start-up barrier opened (first: {first.key} seq {first.seq}); "
                        "publish nothing until every process of the mind holds its liveliness token")
    failures += _seqs(heard)
    failures += _survival(plan, run, alive)
    failures += _health(run, heard)
    return failures


def _seqs(heard: Heard) -> list[str]:
    failures = []
    for channel, messages in sorted(heard.by_channel.items()):
        for index, (_, message) in enumerate(messages):
            if message.seq != index:
                failures.append(f"{channel}: seq {message.seq} where {index} was due (seq counts from 0, "
                                "one per message on each channel, with no gaps)")
                break
    return failures


def _survival(plan: Plan, run: Run, alive: Liveliness) -> list[str]:
    failures = []
    gone = alive.deleted.get(plan.module)
    if run.exited_before_signal and not (plan.is_clock and not run.stall):
        failures.append(f"it exited (code {run.exit_code}) before it was sent SIGTERM; a module runs until stopped; "
                        f"its last words:\n{run.last_words}")
    elif gone is not None and run.signalled_at and gone < run.signalled_at and not plan.is_clock:
        failures.append("its liveliness token went before it was sent SIGTERM")
    if run.exit_code is None:
        failures.append("it did not exit within 10 s of SIGTERM")
    elif run.exit_code != 0:
        failures.append(f"it exited with code {run.exit_code}; expected 0 (after SIGTERM, or the clock at its end)")
    return failures


def _health(run: Run, heard: Heard) -> list[str]:
    healths = heard.by_channel.get("health", [])
    if not healths:
        return ["no health message"]
    failures = []
    gaps = [b - a for (a, _), (b, _) in zip(healths, healths[1:], strict=False)]
    if gaps and max(gaps) > HEALTH_GAP_S:
        failures.append(f"health went {max(gaps):.1f} s without a message (it is due about once a second)")
    body = healths[-1][1].body
    if body["pacing"] != run.pacing:
        failures.append(f"health says pacing {body['pacing']!r} in a {run.pacing} run")
    expected = len(run.invalid_sent) + len(run.hostile_sent)
    if body["invalid"] != expected:
        hostile = ""
        if run.hostile_sent:
            hostile = (f" and {len(run.hostile_sent)} schema-valid ones the trust rules drop (PROTOCOL.md 2.3; "
                       f"kinds {', '.join(run.hostile_sent)})")
        failures.append(f"health counts {body['invalid']} invalid messages; it was sent {expected}: "
                        f"{len(run.invalid_sent)} bad inputs ({', '.join(run.invalid_sent)}){hostile}")
    if body["msgs_in"] != run.sent:
        failures.append(f"health counts msgs_in {body['msgs_in']}; it was sent {run.sent} on the keys it subscribes")
    if body["dropped"]:
        failures.append(f"health counts {body['dropped']} dropped messages")
    return failures


def lockstep(plan: Plan, run: Run, heard: Heard, done: Liveliness) -> list[str]:
    """Lockstep: outputs, watermarks and manifests exactly as recorded; the done token at the end."""
    failures = []
    for channel, recorded in sorted(plan.outputs.items()):
        got = [m for _, m in heard.by_channel.get(channel, [])]
        failures += _compare_messages(channel, got, recorded)
    watermarks = [m for _, m in heard.by_channel.get("watermark", [])]
    failures += _compare_messages("watermark", watermarks, plan.watermarks)
    manifests = [m for _, m in heard.by_channel.get("manifest", [])]
    failures += _compare_messages("manifest", manifests, plan.manifests)
    if watermarks and not watermarks[-1].body["final"]:
        failures.append(f"no final watermark (the last promised through {watermarks[-1].body['through']})")
    if not plan.is_clock and plan.module not in done.put:
        failures.append(f"no {plan.prefix}/done/{plan.module} token after the final watermark")
    return failures


def _compare_messages(channel: str, got: list[Message], recorded: list[Message]) -> list[str]:
    """The first difference between two message lists: tick, seq and body."""
    for index, (g, w) in enumerate(zip(got, recorded, strict=False)):
        if (g.tick, g.seq) != (w.tick, w.seq):
            promise = ""
            if channel == "watermark":
                promise = f" (through {g.body.get('through')}, recorded through {w.body.get('through')})"
            return [f"{channel}[{index}]: tick {g.tick} seq {g.seq}, recorded tick {w.tick} seq {w.seq}{promise}"]
        if g.body != w.body:
            return [f"{channel}[{index}] (tick {g.tick}): {_diff(g.body, w.body)}"]
    if len(got) != len(recorded):
        where = recorded[len(got)] if len(got) < len(recorded) else got[len(recorded)]
        return [f"{channel}: {len(got)} messages, recorded {len(recorded)} (first unmatched at tick {where.tick})"]
    return []


def realtime(plan: Plan, run: Run, heard: Heard) -> tuple[list[str], dict[str, Any]]:
    """Realtime: no watermarks, steps on the schedule, manifests of what was sent, outputs the core reproduces."""
    failures = []
    if heard.by_channel.get("watermark"):
        failures.append("watermarks in a realtime run (only lockstep has them)")
    runtime = ("health", "watermark", "clock", STEP)
    stepped = [m for c, ms in heard.by_channel.items() if c not in runtime for _, m in ms]
    off = [m for m in stepped if (m.tick - plan.phase) % plan.period]
    if off:
        schedule = f"period {plan.period}, phase {plan.phase}"
        failures.append(f"{off[0].key} at tick {off[0].tick}: not a step tick ({schedule})")
    failures += _manifests_name_what_was_sent(run, heard)
    failures += _within_the_clock(plan, run, heard)
    healths = [m.body for _, m in heard.by_channel.get("health", []) if isinstance(m.body, dict)]
    figures = {  # a field a candidate left out reads as 0 here; the health checks name it as a fault
        "steps": healths[-1].get("steps", 0) if healths else 0,
        "max tick_lag": max((h.get("tick_lag", 0) for h in healths), default=0),
        "skipped": healths[-1].get("skipped", 0) if healths else 0,
    }
    if not stepped:
        failures.append("it published nothing in realtime")
    if plan.mind[plan.module].core and not failures:
        failures += _reproduced(plan, run, heard, figures)
    return failures, figures


def _within_the_clock(plan: Plan, run: Run, heard: Heard) -> list[str]:
    """Realtime, the harness keeping time: nothing stamped past its clock + HORIZON (a forged clock was followed)."""
    if plan.is_clock or run.clock_tick < 0:
        return []
    limit = run.clock_tick + HORIZON
    for channel, messages in sorted(heard.by_channel.items()):
        for _, message in messages:
            if message.tick > limit:
                return [f"{channel} seq {message.seq} stamped tick {message.tick}, past the clock's last tick "
                        f"{run.clock_tick} + {HORIZON}: it followed a clock the trust rules drop (PROTOCOL.md 2.3)"]
    return []


def _manifests_name_what_was_sent(run: Run, heard: Heard) -> list[str]:
    sent = {(m.key, m.seq): m for m in run.inputs}
    consumed: set[tuple[str, int]] = set()
    for _, manifest in heard.by_channel.get("manifest", []):
        items = manifest.body["consumed"]
        if not items and "after" not in manifest.body:
            return [f"manifest at tick {manifest.tick} lists nothing and skipped nothing (publish one only on "
                    "steps that consumed or came after skipped ticks)"]
        for item in items:
            ident = (item["key"], item["seq"])
            original = sent.get(ident)
            if original is None or original.tick != item["tick"]:
                return [f"manifest at tick {manifest.tick}: {item['key']} seq {item['seq']} tick {item['tick']} "
                        "was never sent to it"]
            if ident in consumed:
                return [f"manifest at tick {manifest.tick}: {item['key']} seq {item['seq']} consumed twice"]
            consumed.add(ident)
    return []


def _reproduced(plan: Plan, run: Run, heard: Heard, figures: dict[str, Any]) -> list[str]:
    """Replay the module's Python core on what the candidate's manifests say it consumed."""
    by_key: dict[str, list[Message]] = defaultdict(list)
    for message in run.inputs:
        by_key[message.key].append(message)
    for _, messages in heard.by_channel.items():
        for _, message in messages:
            by_key[message.key].append(message)
    by_key_seq = {(m.key, m.seq): m for ms in by_key.values() for m in ms}
    meta = {**plan.run, "pacing": "realtime", "ticks": str(run.ticks)}
    recording = Recording(plan.path, meta, plan.files, by_key_seq, dict(by_key))
    result = replay_recording(recording, plan.module)
    figures["outputs reproduced by the Python core"] = f"{result.compared - len(result.mismatches)}/{result.compared}"
    if result.ok:
        return []
    if figures["skipped"]:
        # Behind the clock, a module steps only its latest due tick: a core stepped at every tick
        # (as replay steps it) need not give the same outputs, so only a punctual run is held to it.
        figures["outputs reproduced by the Python core"] += f" (not required: {figures['skipped']} steps skipped)"
        return []
    return [f"the Python core, fed what its manifests list, gives other outputs: {result.mismatches[0]}"]
