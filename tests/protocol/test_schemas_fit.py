"""The schemas fit every message the mind really sends, and what they were tightened to refuse is refused."""

from __future__ import annotations

import copy
import functools
import json
from collections import defaultdict
from pathlib import Path

import jsonschema_rs
import pytest

from lida.protocol import vectors
from services.runtime.core import module_seed
from services.runtime.declarations import read, section
from services.runtime.envelope import Message, decode
from services.runtime.inprocess import InProcessMind
from services.runtime.pacing import RealtimeClock
from services.runtime.paths import SCENARIOS, SCHEMAS
from services.runtime.schemas import registry
from services.runtime.settings import from_env
from services.runtime.shell import Shell
from services.runtime.step import Expander
from services.runtime.wiring import wiring

# Each scenario long enough for its first behaviors to reach the SMS (and the sim's trials to start).
RUNS = {"grip": 1400, "lift": 1000, "push": 1100, "priming": 1300, "stop": 1300}


@pytest.fixture(scope="module", params=sorted(RUNS))
def run(request) -> tuple[str, list[Message]]:
    scenario = request.param
    mind = InProcessMind.build(wiring(), read(SCENARIOS / f"{scenario}.toml"), seed=0, validate=True)
    return scenario, mind.run(RUNS[scenario])  # validate=True: feed() raises on the first body that does not fit


def test_every_message_of_an_in_process_run_fits_its_schema(run):
    scenario, log = run
    schemas = registry()
    assert log
    for m in log:
        assert schemas[m.schema].errors(m) is None, (scenario, m.key, m.tick)
    published = {m.key.rsplit("/", 2)[-2] + "/" + m.key.rsplit("/", 1)[-1] for m in log}
    assert {"sim/sensors", "sensory_memory/features", "sensory_memory/dorsal", "procedural/behavior"} <= published


def test_every_body_fits_the_bare_schema_file_too(run):
    """The files' $defs are named by $anchor, so a body schema file read alone (without the envelope)
    validates bodies as the composed one does: what an implementation in another language can use."""
    _, log = run
    bare = {}
    for m in log:
        if m.schema not in bare:
            bare[m.schema] = jsonschema_rs.validator_for(json.loads((SCHEMAS / f"{m.schema}.json").read_text()))
        assert bare[m.schema].is_valid(m.body), (m.key, m.tick)


class Publisher:
    def __init__(self, sent: list[tuple[str, bytes]], channel: str) -> None:
        self.sent, self.channel = sent, channel

    def put(self, payload: bytes) -> None:
        self.sent.append((self.channel, payload))


def _src(payload: bytes) -> str:
    return decode(payload).src


def _shell(module: str, sent: list[tuple[str, bytes]], **env: str) -> Shell:
    settings = from_env(env)
    core_cls = wiring()[module].core_class()
    core = core_cls(section(SCENARIOS / "grip.toml", module, core_cls.Params), module_seed(0, module))
    shell = Shell(module, core, settings, wiring(), registry(), required=[])
    shell._publishers = defaultdict(lambda: None)  # type: ignore[assignment]
    for channel in ["step", "health", "clock"]:
        shell._publishers[channel] = Publisher(sent, channel)  # type: ignore[assignment]
    return shell


def test_the_runtime_channels_fit_their_schemas():
    """Step messages (and the watermarks and manifests they carry: first, moved, final), health and the
    clock as the shell builds them."""
    frames = [
        m
        for m in InProcessMind.build(wiring(), read(SCENARIOS / "grip.toml"), seed=0).run(30)
        if m.key.endswith("/sim/sensors") and m.tick < 30
    ]
    sent: list[tuple[str, bytes]] = []
    shell = _shell("sensory_memory", sent, LIDA_PACING="lockstep", LIDA_TICKS="30")
    shell.promise(shell.core.first_tick() - 1)
    for frame in frames:
        tick = frame.tick + 1
        shell.step(tick, {"frame": [frame]})
        shell.promise(shell.core.next_output_tick(tick) - 1, tick=tick)
    shell.promise(30, final=True)
    shell.publish_health()
    clock: list[tuple[str, bytes]] = []
    sim = _shell("sim", clock, LIDA_RATE="2.5")
    clock_loop = RealtimeClock(sim)
    for tick in range(0, 101):
        clock_loop.step(tick, {})
    sim.publish_health()
    schemas, seen = registry(), defaultdict(list)
    expander = Expander("lida/a1")
    for channel, payload in [*sent, *clock]:
        m = decode(payload, f"lida/a1/{_src(payload)}/{channel}")
        assert schemas[wiring().schema_of(m.src, channel)].errors(m) is None, (channel, m)
        seen[(m.src, channel)].append(m)
        for carried in expander.view(m) if channel == "step" else []:
            carried_channel = carried.key.rsplit("/", 1)[-1]
            assert schemas[wiring().schema_of(m.src, carried_channel)].errors(carried) is None, carried
            seen[(m.src, carried_channel)].append(carried)
    assert len(seen[("sensory_memory", "step")]) == 5  # the first promise, three steps, the final promise
    for (src, channel), messages in seen.items():
        assert [m.seq for m in messages] == list(range(len(messages))), (src, channel)
    watermarks = [m.body for m in seen[("sensory_memory", "watermark")]]
    assert watermarks[0] == {"through": 0, "seqs": {"features": -1, "dorsal": -1}, "final": False}
    assert watermarks[-1] == {"through": 30, "seqs": {"features": 2, "dorsal": 2}, "final": True}
    assert [m.tick for m in seen[("sensory_memory", "watermark")]] == [0, 10, 20, 30, 30]
    assert [m.tick for m in seen[("sensory_memory", "manifest")]] == [1, 11, 21]
    assert [m.tick for m in seen[("sim", "clock")]] == [0, 50, 100]
    assert seen[("sim", "clock")][0].body == {"rate": 2.5, "every": 50}
    assert set(seen[("sensory_memory", "health")][0].body) == {
        "pacing",
        "tick",
        "steps",
        "msgs_in",
        "msgs_out",
        "invalid",
        "dropped",
        "tick_lag",
        "skipped",
        "wait_ms",
    }


# ----- ground_truth v2: what the experiments' analyses read unconditionally is required ---------------
@functools.cache
def _truths(scenario: str, ticks: int) -> tuple[Message, ...]:
    log = InProcessMind.build(wiring(), read(SCENARIOS / f"{scenario}.toml"), seed=0).run(ticks)
    return tuple(m for m in log if m.key.endswith("/sim/truth"))


def _truth(scenario: str, ticks: int, wanted) -> dict:
    return copy.deepcopy(next(m.body for m in _truths(scenario, ticks) if wanted(m.body)))


def _fits(body: dict, version: int | None = None) -> str | None:
    schema = registry()["ground_truth"]
    return schema.errors(Message("ground_truth", schema.version if version is None else version, "sim", 0, 0, body))


def test_ground_truth_is_version_2():
    assert registry()["ground_truth"].version == 2
    reason = _fits(_truth("grip", 10, lambda b: True), version=1)
    assert reason == "schema ground_truth v1, expected ground_truth v2"


def test_a_push_truth_needs_its_trial():
    body = _truth("push", 100, lambda b: "boxes" in b)
    assert _fits(body) is None
    del body["trial"]  # lida/experiments/push.py reads int(body["trial"]) of every push truth
    assert _fits(body) == 'body: "trial" is a required property'


FINGER_TRIAL = [
    "trial",
    "phase",
    "blank",
    "consistent",
    "target",
    "prime_place",
    "trial_start",
    "prime_onset",
    "mask_onset",
    "arrived",
    "ended",
]


@pytest.mark.parametrize("field", FINGER_TRIAL)
def test_a_finger_truth_needs_every_field_of_its_trial(field):
    body = _truth("priming", 600, lambda b: "finger" in b and b["trial"] >= 0)
    assert _fits(body) is None
    del body[field]  # lida/experiments/priming.py reads them all once a trial has begun
    assert _fits(body) == f'body: "{field}" is a required property'


def test_an_arm_truth_needs_no_trial_fields():
    body = _truth("grip", 10, lambda b: True)
    assert _fits({k: v for k, v in body.items() if k not in ("trial", "joints", "tips_mid", "base")}) is None


@pytest.mark.parametrize(
    ("schema", "body", "path"),
    [
        ("ground_truth", {"tips": [[0.0, 0.0]], "hand": [0.0, 0.0, 0.0], "aperture": 0.0}, "body/tips/0"),
        (
            "estimate",
            {
                "frame_tick": 0,
                "plan": "lift",
                "estimation": "none",
                "eta": 1.0,
                "estimate": [0.1, 1.6],
                "hand": [0.0, 0.0],
                "moves": 0,
                "stopped": False,
            },
            "body/estimate",
        ),
        (
            "estimate",
            {
                "frame_tick": 0,
                "plan": "lift",
                "estimation": "none",
                "eta": 1.0,
                "estimate": [0.1, 1.6, 1.4],
                "hand": [0.0, 0.0, 0.0],
                "moves": 0,
                "stopped": False,
            },
            "body/hand",
        ),
        (
            "behavior",
            {"id": "b", "scheme": "s", "action": "a", "context": [1], "bindings": {}, "activation": 0.5},
            "body/context/0",
        ),
        (
            "broadcast",
            {
                "coalition": {"codelet": "c", "nodes": [{"id": "n", "activation": 2}], "activation": 1},
                "trigger": "individual",
            },
            "body/coalition/nodes/0/activation",
        ),
        (
            "expectation_codelet",
            {
                "id": "e",
                "behavior": "b",
                "base_activation": 1.0,
                "refractory": 0,
                "threshold": 0.0,
                "points": [{"id": "p", "looks_for": ["x"], "seen": [0]}],
                "ends": [],
            },
            "body/points/0/seen/0",
        ),
    ],
)
def test_the_shapes_moved_into_defs_still_refuse_what_they_refused(schema, body, path):
    reason = registry()[schema].errors(Message(schema, registry()[schema].version, "t", 0, 0, body))
    assert reason is not None and reason.startswith(f"{path}: "), reason


def test_the_vectors_fit_the_schemas():
    """Every message in the committed vectors, inputs and outputs, fits the schema it names."""
    schemas = registry()
    for path in sorted(vectors.DEFAULT_OUT.glob("*/*.json")):
        data = json.loads(Path(path).read_text())
        publishes = wiring()[data["module"]].publishes
        for step in data["steps"]:
            for messages in step["inputs"].values():
                for m in messages:
                    message = Message(m["schema"], m["version"], m["src"], m["seq"], m["tick"], m["body"])
                    assert schemas[m["schema"]].errors(message) is None, (path.name, step["tick"])
            for channel, bodies in step["outputs"].items():
                schema = schemas[publishes[channel]]
                for body in bodies:
                    message = Message(schema.name, schema.version, data["module"], 0, step["tick"], body)
                    assert schema.errors(message) is None, (path.name, step["tick"], channel)
