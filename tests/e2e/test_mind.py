"""The whole mind as real processes under honcho: the loop, the recording, determinism, replay.

Recipes run: none as written: `lida run` (what `bin/run` starts after its set-up) with its own ports, ticks
and recording.
"""

from __future__ import annotations

from collections import defaultdict

import pytest

from lida.recordings.reader import metadata
from lida.recordings.replay import replay
from services.runtime.schemas import registry
from services.runtime.wiring import wiring
from tests.e2e.conftest import E2E_TICKS

pytestmark = pytest.mark.e2e


def test_the_run_ends_by_itself_with_a_finished_recording(lockstep_runs):
    for run in lockstep_runs:
        assert run.recording.is_file(), run.output[-3000:]
        meta = metadata(run.recording)
        assert meta["lida.gaps"]["complete"] == "true", meta["lida.gaps"]
        assert meta["lida.run"]["pacing"] == "lockstep"


def test_every_module_ran_to_the_end_tick(lockstep_runs):
    messages = lockstep_runs[0].messages()
    finals = {m.src for m in messages if m.key.endswith("/watermark") and m.body["final"]}
    assert finals == set(wiring().names)
    sim = [m for m in messages if m.key.endswith("/sim/sensors")]
    assert sim[-1].tick == E2E_TICKS - E2E_TICKS % 10


def test_the_loop_is_closed_through_the_conscious_path(lockstep_runs):
    """The arm moves because motor commands crossed Zenoh after a broadcast selected a behavior."""
    messages = lockstep_runs[0].messages()
    first = {}
    for m in messages:
        channel = m.key.split("/", 2)[2]
        first.setdefault(channel, m.tick)
    order = ["sim/sensors", "sensory_memory/features", "perception/percept", "workspace/situation",
             "global_workspace/broadcast", "procedural/behavior", "sms/motor"]
    ticks = [first.get(c) for c in order]
    assert None not in ticks, dict(zip(order, ticks, strict=True))
    assert ticks == sorted(ticks)
    frames = [m for m in messages if m.key.endswith("/sim/sensors")]
    joints = {round(f.body["joints"]["joint3"], 3) for f in frames if f.tick > ticks[-1]}
    assert len(joints) > 3, "the arm did not move after the first motor command"


def test_every_recorded_message_fits_its_schema_and_no_schema_is_unused(lockstep_runs):
    schemas = registry()
    seen = set()
    for m in lockstep_runs[0].messages():
        assert schemas[m.schema].errors(m) is None, (m.key, schemas[m.schema].errors(m))
        seen.add(m.schema)
    runtime = {"watermark", "manifest", "health", "clock"}  # and "step", which recordings hold as what it carries
    used = runtime | {s for mod in wiring().modules.values() for s in mod.publishes.values()}
    assert set(schemas.names()) == used | {"step"}
    assert "step" not in seen
    assert seen >= {"sensor_frame", "ground_truth", "features", "dorsal", "percept", "situation", "broadcast",
                    "behavior", "motor_commands", "watermark", "manifest", "health"}


def test_two_lockstep_runs_are_identical(lockstep_runs):
    def channels(run):
        out = defaultdict(list)
        for m in run.messages():
            if not m.key.endswith("/health"):
                out[m.key].append((m.tick, m.body))
        return out

    a, b = (channels(r) for r in lockstep_runs)
    assert a.keys() == b.keys()
    for key in a:
        assert a[key] == b[key], key


@pytest.mark.parametrize("module", wiring().names)
def test_replay_reproduces_every_module(lockstep_runs, module):
    result = replay(lockstep_runs[0].recording, module)
    assert result.ok, result.report()
    assert result.steps > 0


def test_replay_catches_a_changed_core(lockstep_runs, monkeypatch):
    from services.sms import core as sms_core

    original = sms_core.SmsCore._online_control

    def nudged(self, *args):
        outputs = original(self, *args)
        for body in outputs.get("motor", []):
            body["commands"][0]["value"] += 1e-6
        return outputs

    monkeypatch.setattr(sms_core.SmsCore, "_online_control", nudged)
    result = replay(lockstep_runs[0].recording, "sms")
    assert not result.ok
    assert "motor" in result.mismatches[0] and "commands[0].value" in result.mismatches[0]


def test_the_distributed_lockstep_mind_records_what_the_in_process_mind_computes(lockstep_runs):
    from services.runtime.declarations import read as read_declaration
    from services.runtime.inprocess import InProcessMind
    from services.runtime.paths import SCENARIOS

    mind = InProcessMind.build(wiring(), read_declaration(SCENARIOS / "grip.toml"), seed=0)
    local = defaultdict(list)
    for m in mind.run(E2E_TICKS):
        local[m.key].append((m.tick, m.body))
    recorded = defaultdict(list)
    for m in lockstep_runs[0].messages():
        channel = m.key.rsplit("/", 1)[1]
        if channel not in ("health", "watermark", "manifest"):
            recorded[m.key].append((m.tick, m.body))
    assert recorded.keys() == local.keys()
    for key in local:
        assert recorded[key] == local[key], key


def test_the_command_line_inspects_and_replays_a_recording(lockstep_runs):
    import subprocess
    import sys
    from pathlib import Path

    lida = str(Path(sys.executable).with_name("lida"))
    rec = str(lockstep_runs[0].recording)
    out = subprocess.run([lida, "inspect", rec], capture_output=True, text=True, check=True).stdout
    assert "lida/a1/sms/motor" in out and "complete" in out
    done = subprocess.run([lida, "replay", rec, "--module", "procedural"], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "0 mismatches" in done.stdout
