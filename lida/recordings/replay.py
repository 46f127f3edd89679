"""Replay: rebuild one module's core from a recording and check it does what it did.

The core is built from the declaration and seed stored in the recording (its long-term
memory in the process, never a live store), stepped at every tick of its schedule, and fed
at each step what it consumed: in a lockstep recording, what the lockstep rule gives
(`services.runtime.lockstep`, the same object the shell steps by), checked against the
recorded manifest; in a realtime one, exactly what the manifest lists, and the ticks it
was stepped at: a realtime module that fell behind skipped scheduled ticks, and the
manifest of the step after a skip says which step came before it (``after``). Its outputs are
compared with the recorded ones, tick by tick. A recording is therefore a regression
test of every module in it.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgpack

from services.runtime.core import Core, Inputs, module_seed
from services.runtime.declarations import build
from services.runtime.envelope import Message
from services.runtime.lockstep import Lockstep, Port, Promiser
from services.runtime.wiring import Wiring
from services.runtime.wiring import load as load_wiring

from .reader import metadata, read


class ReplayError(ValueError):
    """The recording cannot be replayed (missing metadata, unknown module...)."""


@dataclass
class ReplayResult:
    """What a replay found."""

    module: str
    steps: int = 0
    compared: int = 0
    mismatches: list[str] = field(default_factory=list)
    last_tick: int = -1

    @property
    def ok(self) -> bool:
        """True when every recorded output was reproduced."""
        return not self.mismatches

    def report(self, limit: int = 10) -> str:
        """A short human summary with the first differences."""
        head = (
            f"{self.module}: {self.steps} steps to tick {self.last_tick}, {self.compared} outputs compared, "
            f"{len(self.mismatches)} mismatches"
        )
        lines = [head, *self.mismatches[:limit]]
        if len(self.mismatches) > limit:
            lines.append(f"... and {len(self.mismatches) - limit} more")
        return "\n".join(lines)


@dataclass
class Recording:
    """A recording indexed for replay: messages by key and seq, outputs by module and tick."""

    path: Path
    run: dict[str, str]
    files: dict[str, str]
    by_key_seq: dict[tuple[str, int], Message]
    by_key: dict[str, list[Message]]

    @classmethod
    def open(cls, path: Path) -> Recording:
        """Read the whole file once."""
        meta = metadata(path)
        if "lida.run" not in meta or "lida.files" not in meta:
            raise ReplayError(f"{path}: no lida.run / lida.files metadata; was it written by the recorder?")
        by_key_seq: dict[tuple[str, int], Message] = {}
        by_key: dict[str, list[Message]] = defaultdict(list)
        for rec in read(path):
            by_key_seq[(rec.topic, rec.message.seq)] = rec.message
            by_key[rec.topic].append(rec.message)
        return cls(path, meta["lida.run"], meta["lida.files"], by_key_seq, dict(by_key))

    @property
    def prefix(self) -> str:
        """lida/<agent> of the recorded run."""
        return f"lida/{self.run['agent']}"

    def wiring(self) -> Wiring:
        """The recorded mind.toml."""
        return load_wiring(Path(f"{self.path}#mind.toml"), text=self.files["mind"])

    def declaration(self) -> dict[str, Any]:
        """The recorded scenario declaration."""
        if "declaration" in self.files:
            return json.loads(self.files["declaration"])
        return tomllib.loads(self.files["scenario"])


def _normal(body: Any) -> Any:
    """A body as it would come back off the wire (tuples become lists, and so on)."""
    return msgpack.unpackb(msgpack.packb(body, use_bin_type=True), raw=False)


def build_recorded_core(recording: Recording, module: str) -> Core:
    """The module's core exactly as the recorded run built it."""
    mind = recording.wiring()
    cls = mind[module].core_class()
    table = recording.declaration().get(module, {})
    params = build(cls.Params, table, Path(f"{recording.path}#scenario"), module)
    return cls(params, module_seed(int(recording.run["seed"]), module))


def replay(path: Path, module: str) -> ReplayResult:
    """Replay one module of a recording; see the module docstring."""
    return replay_recording(Recording.open(path), module)


def replay_recording(recording: Recording, module: str) -> ReplayResult:
    """Replay one module of a recording already read (or gathered by a conformance run)."""
    path = recording.path
    mind = recording.wiring()
    if module not in mind.modules:
        raise ReplayError(f"{path}: no module {module!r} in the recorded mind; modules: {', '.join(mind.names)}")
    core = build_recorded_core(recording, module)
    prefix = recording.prefix
    manifests = {m.tick: m for m in recording.by_key.get(f"{prefix}/{module}/manifest", [])}
    outputs: dict[int, dict[str, list[Any]]] = defaultdict(lambda: defaultdict(list))
    for channel in mind[module].publishes:
        for m in recording.by_key.get(f"{prefix}/{module}/{channel}", []):
            outputs[m.tick][channel].append(m.body)
    last = max([*manifests, *outputs, -1])
    for wm in recording.by_key.get(f"{prefix}/{module}/watermark", []):
        if wm.body["final"]:
            last = max(last, min(wm.body["through"], int(recording.run.get("ticks", 0)) or wm.body["through"]))
    result = ReplayResult(module)
    lockstep = recording.run.get("pacing") == "lockstep"
    rule = _lockstep(recording, mind, module) if lockstep else None
    promises = Promises(list(mind[module].publishes))
    jumps = {m.body["after"]: m.tick for m in manifests.values() if "after" in m.body}  # previous step: next
    tick = jumps.get(-1, core.first_tick())
    promises.promise(core.first_tick() - 1)
    while tick <= last:
        inputs = _inputs(recording, manifests.get(tick), result)
        if rule is not None:
            inputs = _by_rule(rule, tick, inputs, result)
        produced = {c: [_normal(b) for b in bodies] for c, bodies in core.step(tick, inputs).items() if bodies}
        expected = {c: bodies for c, bodies in outputs.get(tick, {}).items()}
        _compare(result, tick, produced, expected)
        promises.count(produced)
        promises.promise(core.next_output_tick(tick) - 1)
        result.steps += 1
        result.last_tick = tick
        tick = jumps.get(tick, core.next_step_tick(tick))
    recorded = recording.by_key.get(f"{prefix}/{module}/watermark", [])
    if lockstep:
        ticks = int(recording.run.get("ticks", 0))
        if ticks:
            promises.promise(ticks, final=True)
        _compare_watermarks(result, promises.published, recorded)
    elif recorded:
        result.mismatches.append(f"{len(recorded)} watermarks in a realtime recording (only lockstep has them)")
    return result


@dataclass
class Promises:
    """The watermarks the shell would publish for a module stepped as replay steps it (`Promiser`)."""

    channels: list[str]
    seqs: dict[str, int] = field(default_factory=dict)
    rule: Promiser = field(default_factory=Promiser)
    published: list[tuple[int, int, dict[str, int], bool]] = field(default_factory=list)  # tick, through, seqs, final

    def count(self, produced: dict[str, list[Any]]) -> None:
        for channel, bodies in produced.items():
            self.seqs[channel] = self.seqs.get(channel, -1) + len(bodies)

    def promise(self, through: int, final: bool = False) -> None:
        made = self.rule.watermark(through, {c: self.seqs.get(c, -1) for c in self.channels}, final)
        if made is not None:
            tick, body = made
            self.published.append((tick, body["through"], body["seqs"], body["final"]))


def _compare_watermarks(result: ReplayResult, expected: list[tuple], recorded: list[Message]) -> None:
    """The recorded watermarks against the shell's rule (all of them, or as many as a cut recording holds)."""
    got = [(m.tick, m.body["through"], m.body["seqs"], m.body["final"]) for m in recorded]
    finished = bool(got) and got[-1][3]
    want = expected if finished else expected[: len(got)]
    result.compared += len(want)
    for index, (g, w) in enumerate(zip(got, want, strict=False)):
        if g != w:
            result.mismatches.append(
                f"watermark[{index}]: recorded tick {g[0]} through {g[1]} seqs {g[2]} final {g[3]}, "
                f"the rule gives tick {w[0]} through {w[1]} seqs {w[2]} final {w[3]}"
            )
            return
    if len(got) != len(want):
        result.mismatches.append(f"{len(got)} watermarks recorded, the rule gives {len(want)}")


def _lockstep(recording: Recording, mind: Wiring, module: str) -> Lockstep:
    """The module's lockstep state holding every recorded message of its inputs."""
    rule = Lockstep(Port(i.module, i.channel, i.port) for i in mind[module].inputs)
    for i in mind[module].inputs:
        for message in recording.by_key.get(f"{recording.prefix}/{i.module}/{i.channel}", []):
            rule.receive(i.module, i.channel, message)
    return rule


def _by_rule(rule: Lockstep, tick: int, manifested: dict[str, list[Message]], result: ReplayResult) -> Inputs:
    """What the lockstep rule feeds at `tick`; a recorded manifest that says otherwise is a mismatch."""
    inputs = rule.take(tick)

    def ids(given: dict[str, list[Message]]) -> list[tuple[str, str, int]]:
        return sorted((port, m.src, m.seq) for port, messages in given.items() for m in messages)

    if ids(inputs) != ids(manifested):
        result.mismatches.append(f"tick {tick}: the manifest lists other inputs than the lockstep rule gives")
    return inputs


def _inputs(recording: Recording, manifest: Message | None, result: ReplayResult) -> dict[str, list[Message]]:
    inputs: dict[str, list[Message]] = {}
    if manifest is None:
        return inputs
    for item in manifest.body["consumed"]:
        message = recording.by_key_seq.get((item["key"], item["seq"]))
        if message is None:
            result.mismatches.append(
                f"tick {manifest.tick}: consumed {item['key']} seq {item['seq']} is not in the recording"
            )
            continue
        inputs.setdefault(item["port"], []).append(message)
    return inputs


#: How far apart two floats may be and still be the same output: the last bits only. A realtime module may
#: reach a value by another order of the same float operations than its replay (a 1-ulp difference was seen
#: in a behavior's activation, 0.25 against 0.2500000000000001); anything a change of behavior makes is larger.
FLOAT_TOLERANCE = 1e-12


def same(got: Any, want: Any) -> bool:
    """Equal bodies, floats equal to within ``FLOAT_TOLERANCE`` (relative)."""
    if isinstance(got, float) or isinstance(want, float):
        both = isinstance(got, (int, float)) and isinstance(want, (int, float))
        return both and not isinstance(got, bool) and math.isclose(got, want, rel_tol=FLOAT_TOLERANCE, abs_tol=1e-15)
    if isinstance(got, dict) and isinstance(want, dict):
        return got.keys() == want.keys() and all(same(got[k], want[k]) for k in got)
    if isinstance(got, list) and isinstance(want, list):
        return len(got) == len(want) and all(same(g, w) for g, w in zip(got, want, strict=True))
    return got == want


def _compare(result: ReplayResult, tick: int, produced: dict, expected: dict) -> None:
    for channel in sorted(set(produced) | set(expected)):
        got, want = produced.get(channel, []), expected.get(channel, [])
        result.compared += max(len(got), len(want))
        if same(got, want):
            continue
        if len(got) != len(want):
            result.mismatches.append(f"tick {tick} {channel}: {len(got)} messages, recorded {len(want)}")
            continue
        for index, (g, w) in enumerate(zip(got, want, strict=True)):
            if not same(g, w):
                result.mismatches.append(f"tick {tick} {channel}[{index}]: {_diff(g, w)}")
                break


def _diff(got: Any, want: Any, where: str = "") -> str:
    """The first differing path of two bodies."""
    if isinstance(got, dict) and isinstance(want, dict):
        for key in sorted(set(got) | set(want), key=str):
            if got.get(key) != want.get(key):
                return _diff(got.get(key), want.get(key), f"{where}.{key}")
    if isinstance(got, list) and isinstance(want, list) and len(got) == len(want):
        for index, (g, w) in enumerate(zip(got, want, strict=True)):
            if g != w:
                return _diff(g, w, f"{where}[{index}]")
    return f"{where or 'body'}: got {got!r:.80}, recorded {want!r:.80}"
