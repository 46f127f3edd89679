"""The cognitive cycle's timing, read from recordings of the whole mind (1 tick = 1 ms).

LIDA's timing model (Madl, Baars & Franklin 2011): a stimulus is recognised 80-100 ms after
onset, the conscious broadcast follows 200-280 ms after onset, action selection takes
60-110 ms from the broadcast, one cycle takes 260-390 ms. The dorsal path to the SMS takes a
few ticks. The timing is calibrated to those ranges, not emergent: no module waits, but these
declared parameters of scenarios/grip.toml are set to put each event there (PAM's binding
weight 0.1 with node decay 0.002, the workspace's integration_rate 0.005, procedural memory's
candidate_threshold 1.0 with threshold_decay 0.0035). With the LIDA Framework's defaults in
their place the same mechanisms give recognition 2 ms, broadcast 4 ms, behavior 5 ms after the
onset: a tick per hop (tests/cores/test_cycle_timing.py measures both in the in-process mind).

Recipes run: none as written: `lida run` of the stop scenario in lockstep, 1300 ticks; `lida timing` on its recording is
the README's stop-timing recipe (tests/docs/test_recipes.py runs that one).
"""

from __future__ import annotations

import pytest

from lida.recordings.timing import cycle_timing
from tests.e2e.conftest import run_mind

pytestmark = pytest.mark.e2e


@pytest.fixture(scope="module")
def stop_run(tmp_path_factory):
    run = run_mind(tmp_path_factory.mktemp("stop"), ticks=1300, LIDA_SCENARIO="stop")
    assert run.returncode == 0, run.output[-3000:]
    return run


def test_the_stop_signal_goes_the_conscious_way_to_the_sms(stop_run):
    timing = cycle_timing(stop_run.recording, "stop")
    assert timing.onset == 500
    assert None not in (timing.recognised, timing.broadcast, timing.behavior, timing.behavior_at_sms), timing
    assert timing.recognised < timing.broadcast < timing.behavior < timing.behavior_at_sms


def test_the_cycle_keeps_lida_s_published_timing(stop_run):
    timing = cycle_timing(stop_run.recording, "stop")
    assert 80 <= timing.recognised <= 100, timing.report()
    assert 200 <= timing.broadcast <= 280, timing.report()
    assert 60 <= timing.selection_after_broadcast <= 110, timing.report()
    assert 260 <= timing.behavior <= 390, timing.report()


def test_the_dorsal_path_takes_a_few_ticks(stop_run):
    timing = cycle_timing(stop_run.recording, "stop")
    assert timing.dorsal_at_sms is not None and timing.dorsal_at_sms <= 5, timing.report()


def test_the_grip_goes_through_the_whole_cycle_in_order(lockstep_runs):
    """Perceived, attended, broadcast, the grip scheme's behavior selected, received by the SMS."""
    messages = lockstep_runs[0].messages()

    def first(channel, predicate):
        return next(m for m in messages if m.key.endswith(channel) and predicate(m.body))

    frame = first("/sim/sensors", lambda b: b["vision"]["objects"])
    percept = first("/perception/percept", lambda b: any(n["id"] == "object" for n in b["nodes"]))
    situation = first("/workspace/situation", lambda b: any(n["id"] == "object" for n in b["nodes"]))
    broadcast = first("/global_workspace/broadcast", lambda b: b["coalition"]["codelet"] == "attend_object")
    behavior = first("/procedural/behavior", lambda b: b["scheme"] == "grip")
    received = first("/sms/manifest", lambda b: any(i["port"] == "behavior" for i in b["consumed"]))
    motor = first("/sms/motor", lambda b: True)
    ticks = [frame.tick, percept.tick, situation.tick, broadcast.tick, behavior.tick, received.tick]
    assert ticks == sorted(ticks) and len(set(ticks)) == len(ticks), ticks
    assert motor.tick == received.tick  # the SMS acts in the step it receives the behavior
    assert behavior.body["bindings"]["size"] == "small"
    assert 80 <= percept.tick - frame.tick <= 100
