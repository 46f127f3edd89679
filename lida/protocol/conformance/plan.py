"""What a reference recording says one module must do: the inputs to play, the outputs to expect.

The recording is of the whole mind in lockstep, the module under test run by its original
implementation. Its producers' messages and watermarks are what the candidate is fed; its own
recorded outputs, watermarks and manifests are what the candidate must publish, exactly, since
lockstep makes them a function of the inputs alone.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lida.recordings.reader import Recorded, metadata, read
from services.runtime import declarations
from services.runtime.envelope import Message, encode
from services.runtime.paths import ROOT
from services.runtime.schemas import registry
from services.runtime.step import STEP
from services.runtime.wiring import Wiring
from services.runtime.wiring import load as load_wiring


class PlanError(ValueError):
    """The recording cannot serve as a reference for this module (the message says why)."""


@dataclass(frozen=True)
class Event:
    """One recorded input of the candidate: released when the candidate's promise reaches `gate`."""

    gate: int  # a data message's tick; a watermark's producer's previous promise, plus one
    key: str
    payload: bytes
    message: Message
    carried: tuple[Message, ...] = ()  # a step message's consumed data, as the candidate will take it


@dataclass
class Plan:
    """The candidate's part of a recorded lockstep run."""

    module: str
    path: Path
    run: dict[str, str]
    files: dict[str, str]
    mind: Wiring
    scenario: str  # what to give the candidate as LIDA_SCENARIO
    period: int
    phase: int
    inputs: list[Event]  # data on the keys it consumes and its producers' watermarks, in arrival order
    outputs: dict[str, list[Message]]  # its data channels, recorded
    watermarks: list[Message]
    manifests: list[Message]
    promised: dict[str, int] = field(default_factory=dict)  # each producer's last watermark through, while reading

    @property
    def prefix(self) -> str:
        return f"lida/{self.run['agent']}"

    @property
    def ticks(self) -> int:
        return int(self.run["ticks"])

    @property
    def is_clock(self) -> bool:
        return self.mind.clock == self.module

    def key(self, module: str, channel: str) -> str:
        return f"{self.prefix}/{module}/{channel}"

    def data_inputs(self, last_tick: int) -> list[Event]:
        """The data messages (no watermarks) stamped at or before `last_tick`, by tick then arrival."""
        data = [e for e in self.inputs if not e.key.endswith("/watermark") and e.message.tick <= last_tick]
        return sorted(data, key=lambda e: e.message.tick)

    def lockstep_steps(self) -> list[Event]:
        """The producers' step messages as the wire carries them (protocol 2), rebuilt from the recording.

        A producer's data since its previous watermark and that watermark make one step message,
        released when the watermark was due.
        """
        held: dict[str, list[Message]] = {}
        steps = []
        sent: Counter[str] = Counter()  # step messages made so far, per producer: the next one's seq
        for event in self.inputs:
            producer = event.message.src
            if not event.key.endswith("/watermark"):
                held.setdefault(producer, []).append(event.message)
                continue
            data, promise = held.pop(producer, []), event.message
            tick = data[-1].tick if data else promise.tick
            steps.append(self._step(event.gate, producer, tick, data, promise.body, sent[producer]))
            sent[producer] += 1
        return steps

    def realtime_steps(self, last_tick: int) -> list[Event]:
        """The producers' data stamped at or before `last_tick` as step messages, one per producer and tick."""
        steps: list[Event] = []
        sent: Counter[str] = Counter()
        for event in self.data_inputs(last_tick):
            last = steps[-1] if steps else None
            m = event.message
            if last is not None and (last.message.src, last.message.tick) == (m.src, m.tick):
                steps[-1] = self._step(m.tick, m.src, m.tick, [*last.carried, m], None, last.message.seq)
            else:
                steps.append(self._step(m.tick, m.src, m.tick, [m], None, sent[m.src]))
                sent[m.src] += 1
        return steps

    def _step(self, gate: int, producer: str, tick: int, data: list[Message], promise: dict | None,
              seq: int) -> Event:
        out = [{"channel": m.key.rsplit("/", 1)[-1], "schema": m.schema, "version": m.version, "seq": m.seq,
                "body": m.body} for m in data]
        body: dict[str, Any] = {"out": out, "consumed": []}
        if promise is not None:
            body["promise"] = promise
        key = self.key(producer, STEP)
        message = Message(STEP, registry()[STEP].version, producer, seq, tick, body, key)
        return Event(gate, key, encode(message), message, tuple(data))


def _schedule(mind: Wiring, module: str, table: dict[str, Any]) -> tuple[int, int]:
    """The module's period and phase: its Python core's parameters if it has one, else the table's."""
    if mind[module].core:
        params = declarations.build(mind[module].core_class().Params, table, Path("<recording>"), module)
        return params.period, params.phase
    return int(table.get("period", 1)), int(table.get("phase", 0))


def _scenario_for(run: dict[str, str], declaration: dict[str, Any], folder: Path, text: str) -> str:
    """A LIDA_SCENARIO that gives the candidate the recorded declaration (the checkout's file, or a copy)."""
    shipped = ROOT / run.get("scenario_file", "")
    if shipped.is_file() and declarations.read(shipped) == declaration:
        return str(shipped)
    copy = folder / "scenario.toml"
    copy.write_text(text)
    if declarations.read(copy) == declaration:
        return str(copy)
    raise PlanError(
        f"the recorded declaration of {run.get('scenario')!r} is not what its file gives now; "
        "record the reference again"
    )


def load(path: Path, module: str, folder: Path) -> Plan:
    """Read the recording and pick out the module's part; `folder` may receive a scenario copy."""
    meta = metadata(path)
    if "lida.run" not in meta or "lida.files" not in meta:
        raise PlanError(f"{path}: no lida.run / lida.files metadata; was it written by the recorder?")
    run, files = meta["lida.run"], meta["lida.files"]
    if run.get("pacing") != "lockstep":
        raise PlanError(f"{path}: a {run.get('pacing')} recording; the reference must be a lockstep one")
    mind = load_wiring(Path(f"{path}#mind.toml"), text=files["mind"])
    if module not in mind.modules:
        raise PlanError(f"{path}: no module {module!r} in the recorded mind; modules: {', '.join(mind.names)}")
    if (ROOT / "mind.toml").read_text() != files["mind"]:
        raise PlanError(f"{path}: recorded with another mind.toml than this checkout's; record the reference again")
    declaration = json.loads(files["declaration"])
    scenario = _scenario_for(run, declaration, folder, files["scenario"])
    period, phase = _schedule(mind, module, declaration.get(module, {}))
    prefix = f"lida/{run['agent']}"
    wiring = mind[module]
    data_keys = {f"{prefix}/{i.module}/{i.channel}" for i in wiring.inputs}
    watermark_keys = {f"{prefix}/{m}/watermark" for m in wiring.producers}
    own = {f"{prefix}/{module}/{c}": c for c in wiring.publishes}
    plan = Plan(module, path, run, files, mind, scenario, period, phase, [], {c: [] for c in wiring.publishes}, [], [])
    for rec in read(path):
        _take(plan, rec, data_keys, watermark_keys, own)
    if not plan.watermarks:
        raise PlanError(f"{path}: {module} published no watermark in the recording")
    return plan


def _take(plan: Plan, rec: Recorded, data: set[str], watermarks: set[str], own: dict[str, str]) -> None:
    message = rec.message
    if rec.topic in data:
        plan.inputs.append(Event(message.tick, rec.topic, encode(message), message))
    elif rec.topic in watermarks:
        # A producer promises through T once it has stepped the tick after its previous promise:
        # that step is when the watermark is due, however far ahead T lies.
        previous = plan.promised.get(rec.topic, -2)
        plan.promised[rec.topic] = max(previous, message.body["through"])
        plan.inputs.append(Event(previous + 1, rec.topic, encode(message), message))
    elif rec.topic in own:
        plan.outputs[own[rec.topic]].append(message)
    elif rec.topic == plan.key(plan.module, "watermark"):
        plan.watermarks.append(message)
    elif rec.topic == plan.key(plan.module, "manifest"):
        plan.manifests.append(message)

