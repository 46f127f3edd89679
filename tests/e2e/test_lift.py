"""Chapter 5's lift in the whole mind (real processes over Zenoh, lockstep): the stop travels the
conscious path in order (lines 1213-1215), the SMS estimates at every step, and the memory of
errors grows by one error a lift.

Recipes run:
    .venv/bin/lida experiment lift --quick
"""

from __future__ import annotations

import pytest

from lida.recordings.reader import in_tick_order
from tests.e2e.conftest import lida_experiment, run_mind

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


def test_the_lift_experiment_runs_at_a_reduced_size_and_keeps_the_chapter_s_directions(tmp_path):
    """`lida experiment lift --quick`: every output, and the direction of each of the chapter's statements.

    The directions are what the quick size can show (one block of ten stops, two sequences of eight
    lifts per rate, at 10 % and 90 %); exact values are the full run's (README).
    """
    out = tmp_path / "lift"
    summary = lida_experiment("lift", out)
    for name in ("fig19.png", "fig20.png", "lifts.csv", "summary.json", "summary.txt"):
        assert (out / name).is_file(), name
    f19, f20 = summary["fig19"], summary["fig20"]
    assert f19["pairs"] >= 8 and f19["mean_error_mm"] > 0  # overestimated (measured: the physics and the model)
    assert f19["shown_minus_truth_max_mm"] < 1e-6  # the memory got exactly the error the figures show
    shape = f19["shape"]  # the chapter's shape (a rise to an early peak, then a decline): judged, not assumed
    assert shape["chapter_peak_units"] == 23 and ("peak_units" in shape or not shape["holds"])
    rows = {r["chapter"]: r for r in summary["statements"]}
    assert rows["the error rises to an early peak (at unit 23) and then goes down"]["holds"] == shape["holds"]
    low, high = f20["rate10"], f20["rate90"]
    assert low["eta_mean"] > 1.4 and high["eta_mean"] < 0.6  # Eq. 17-18 on the signs the physics gave
    assert low["error_sign_follows_mass"] > 0.8 and high["error_sign_follows_mass"] > 0.8  # heavier: over
    assert low["mean_abs_error_mm"] < high["mean_abs_error_mm"]  # the steadier world, the smaller the error
    assert high["last_mm"] >= 0.9 * high["peak_mm"]  # at 90 % it rises without the later decline
    none, kalman = f20["none"], f20["kalman"]
    assert none["last_mm"] > 2 * kalman["last_mm"] > 0  # dead reckoning drifts; the correction bounds it
    causes = summary["causes"]  # the internal model given the world's inertia, damping and tilt errs less
    assert 0 < causes["all"]["mean_mm"] < causes["chapter"]["mean_mm"] and causes["all"]["share"] > 0
    assert lida_experiment("lift", out, "--replot") == summary
