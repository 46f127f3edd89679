"""Chapter 6's box pushing in the whole mind (real processes over Zenoh, lockstep): the push scheme's
behavior reaches the SMS, each conscious broadcast cues one update of the learning FSMs' rewards, and the
robot moves.

Recipes run:
    .venv/bin/lida experiment push --quick
"""

from __future__ import annotations

import math

import pytest

from lida.recordings.reader import in_tick_order
from tests.e2e.conftest import lida_experiment, run_mind

pytestmark = pytest.mark.e2e


@pytest.fixture(scope="module")
def push_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("push")
    run = run_mind(folder, ticks=2500, LIDA_SCENARIO="push", LIDA_STORE=str(folder / "store"))
    assert run.returncode == 0, run.output[-3000:]
    return in_tick_order(run.recording)


def test_the_push_behavior_drives_the_wheels_by_learned_choices(push_run):
    behaviors = [m for m in push_run if m.key.endswith("/procedural/behavior")]
    assert behaviors and behaviors[0].body["action"] == "push"
    motor = [m.body for m in push_run if m.key.endswith("/sms/motor")]
    assert motor and {c["motor"] for c in motor[-1]["commands"]} == {"left_wheel", "right_wheel"}
    truths = [m.body for m in push_run if m.key.endswith("/sim/truth")]
    (x0, y0, _), (x1, y1, _) = truths[0]["robot"], truths[-1]["robot"]
    assert math.hypot(x1 - x0, y1 - y0) > 0.01 or abs(truths[-1]["robot"][2]) > 0.1  # it moved


def test_each_broadcast_cues_an_update_and_none_comes_without_one(push_run):
    learning = [m.body for m in push_run if m.key.endswith("/sms/learning")]
    assert len(learning) > 20
    assert all(b["cued"] for b in learning if b["updates"])  # no update without a broadcast
    updated = [u for b in learning for u in b["updates"] if u["learned"]]
    assert len(updated) > 10 and any(u["q_after"] != u["q_before"] for u in updated)
    assert all(len({u["fsm"] for u in b["updates"]}) == len(b["updates"]) for b in learning)  # one per FSM


def test_the_push_experiment_runs_at_a_reduced_size(tmp_path):
    """`lida experiment push --quick`: every output, all six conditions under both readings, and the claims.

    At this size (two trials of 100 steps, one seed) nothing is learned yet; what it can show is that
    the hand-coded pusher, which goes forward on every bump, earns more than the random one.
    """
    out = tmp_path / "push"
    summary = lida_experiment("push", out, "--jobs", "2", ports=40)
    for name in ("fig24_fig23_commanded.png", "table3_fig23_commanded.png", "push_fig23_commanded.csv",
                 "fig24_fig23_measured.png", "table3_fig23_measured.png", "push_fig23_measured.csv", "summary.json",
                 "summary.txt"):
        assert (out / name).is_file(), name
    assert set(summary["layouts"]) == {"fig23"}  # the quick size runs the chapter's layout only
    readings = summary["layouts"]["fig23"]["readings"]
    assert set(readings) == {"commanded", "measured"}
    for result in readings.values():
        table = result["table3"]
        assert set(table) == {"random", "handcoded", "constant_0.1", "constant_0.5", "constant_0.9", "dynamic"}
        assert len(result["claims"]) == 6 and all(c["tests"] for c in result["claims"])
    commanded = readings["commanded"]["table3"]
    assert commanded["handcoded"]["average_reward"] > commanded["random"]["average_reward"]
    assert lida_experiment("push", out, "--replot") == summary
