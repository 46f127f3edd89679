"""Chapter 5's lift in the whole mind (real processes over Zenoh, lockstep): the stop travels the
conscious path in order (lines 1213-1215), the SMS estimates at every step, and the memory of
errors grows by one error a lift."""

from __future__ import annotations

import pytest

from recorder.reader import in_tick_order
from tests.e2e.conftest import run_mind

pytestmark = pytest.mark.e2e

STOPS = [600, 700]  # ticks after each trial's start at which the experimenter says stop
TAIL = 1200


@pytest.fixture(scope="module")
def lift_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lift")
    variant = folder / "lift_e2e.toml"
    variant.write_text(
        '[agent]\nextends = "lift"\n\n[sim]\n'
        f"lift = {{ enabled = true, masses = [0.3, 0.1], stops = {STOPS}, tail = {TAIL} }}\n"
    )
    ticks = sum(s + TAIL for s in STOPS)
    run = run_mind(folder, ticks=ticks, LIDA_SCENARIO=str(variant), LIDA_STORE=str(folder / "store"))
    assert run.returncode == 0, run.output[-3000:]
    return in_tick_order(run.recording)


def _first(messages, channel, after, predicate):
    return next((m for m in messages if m.tick >= after and m.key.endswith(channel) and predicate(m.body)), None)


def _has(nodes, node):
    return any(n.get("id") == node for n in nodes)


def test_the_stop_goes_the_conscious_way_to_the_sms_in_every_trial(lift_run):
    start = 0
    for stop in STOPS:
        onset = start + stop
        path = [
            _first(lift_run, "/sim/sensors", onset, lambda b: "stop" in b.get("stimuli", [])),
            _first(lift_run, "/sensory_memory/features", onset, lambda b: b["features"].get("stop", 0) > 0),
            _first(lift_run, "/perception/percept", onset, lambda b: _has(b["nodes"], "stop")),
            _first(lift_run, "/workspace/situation", onset, lambda b: _has(b["nodes"], "stop")),
            _first(lift_run, "/global_workspace/broadcast", onset, lambda b: _has(b["coalition"]["nodes"], "stop")),
            _first(lift_run, "/procedural/behavior", onset, lambda b: b.get("action") == "stop"),
            _first(lift_run, "/sms/estimate", onset, lambda b: "stop" in b),
        ]
        names = ["stimulus", "feature", "percept", "CSM node", "broadcast", "behavior", "SMS stops"]
        assert None not in path, dict(zip(names, path, strict=True))
        ticks = [m.tick for m in path]
        assert ticks == sorted(ticks) and ticks[0] < ticks[-1], dict(zip(names, ticks, strict=True))
        start += stop + TAIL


def test_the_sms_estimates_every_step_of_a_lift_and_remembers_each_error(lift_run):
    estimates = [m.body for m in lift_run if m.key.endswith("/sms/estimate")]
    stops = [e["stop"] for e in estimates if "stop" in e]
    assert len(stops) == len(STOPS)
    assert all(s["moves"] > 5 and s["error"] is not None for s in stops), stops  # lifted, then shown the hand
    assert [s["memory"]["n"] for s in stops] == [1, 2]  # one error remembered per lift, in the store
    moving = [e for e in estimates if e["moves"] > 0 and not e["stopped"]]
    frames = [e["frame_tick"] for e in moving]
    assert all(b - a == 10 for a, b in zip(frames, frames[1:], strict=False) if b - a < 100)  # every 10 ms step
    assert {e["estimation"] for e in estimates} == {"memory"}
