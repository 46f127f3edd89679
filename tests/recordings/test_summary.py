"""`lida summary` and the summary `lida run` prints at its end: the outcome of a run, from its recording.

The e2e tests run the mind with `lida run` (a grip that succeeds, and one whose object the
experimenter takes away, Fig. 14's "none") and compare the summary with what the recording's own
messages say, computed here from the messages; the unit tests check the wording on hand-made facts.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest

from lida.recordings.reader import metadata, read
from lida.recordings.summary import Summary, facts, format_outcome, main, outcome
from services.runtime.paths import SCENARIOS
from tests.e2e.conftest import MindRun, run_mind

GRIP_TICKS = 1500


@pytest.fixture(scope="module")
def grip_run(tmp_path_factory) -> MindRun:
    folder = tmp_path_factory.mktemp("summary_grip")
    return run_mind(folder, ticks=GRIP_TICKS, LIDA_STORE=str(folder / "store"))


@pytest.fixture(scope="module")
def failed_run(tmp_path_factory) -> MindRun:
    """The grip scenario with the object taken away at tick 400: the grip gets stuck."""
    folder = tmp_path_factory.mktemp("summary_none")
    text = (SCENARIOS / "grip.toml").read_text().replace("[sim]\n", "[sim]\ntake_away_at = 400\n", 1)
    scenario = folder / "grip_none.toml"
    scenario.write_text(text)
    return run_mind(folder, ticks=2000, LIDA_SCENARIO=str(scenario), LIDA_STORE=str(folder / "store"))


def _recorded(path: Path) -> dict:
    """The facts the summary should state, straight from the recorded messages."""
    out: dict = {"behaviors": [], "broadcasts": [], "points": [], "truths": []}
    for rec in read(path, tolerate_truncation=True):
        body, tick = rec.message.body, rec.message.tick
        if rec.topic.endswith("/procedural/behavior"):
            out["behaviors"].append((tick, body["scheme"]))
        elif rec.topic.endswith("/global_workspace/broadcast"):
            ids = [n["id"] for n in body["coalition"]["nodes"]]
            out["broadcasts"].append((body["coalition"]["codelet"], ids))
            if body["coalition"]["codelet"].startswith("expectation:"):
                out["points"] += [(i, tick) for i in ids]
        elif rec.topic.endswith("/sim/truth"):
            out["truths"].append((tick, body))
    return out


def _lines(output: str) -> list[str]:
    """The summary's lines at the end of `lida run`'s output (after honcho's last line)."""
    lines = output.splitlines()
    last = max(i for i, line in enumerate(lines) if " | " in line)
    return [line for line in lines[last + 1 :] if line and not line.startswith("lida run:")]


@pytest.mark.e2e
def test_lida_run_ends_with_the_summary_of_a_grip_that_succeeds(grip_run):
    assert grip_run.returncode == 0, grip_run.output[-3000:]
    assert "recorder.1         | INFO recorder: recorded" in grip_run.output  # honcho's output comes first
    lines = _lines(grip_run.output)
    assert lines == format_outcome(facts(grip_run.recording)).splitlines()  # the same as `lida summary`
    want = _recorded(grip_run.recording)
    lifted = [t for t, b in want["truths"] if b["object_lifted"] and b["object_held"]]
    last_tick, last = want["truths"][-1]
    assert lifted and last["object_lifted"]
    assert lines[0].startswith("GRIP SUCCEEDED: object lifted")
    assert f"{last['object_rise']:.3f} m" in lines[0] and f"tick {lifted[0]}" in lines[0]
    run = metadata(grip_run.recording)["lida.run"]
    assert lines[1].startswith(f"run: {run['scenario']} scenario, {run['pacing']} pacing") and "finished" in lines[1]
    schemes = Counter(s for _, s in want["behaviors"])
    for scheme, n in schemes.items():
        ticks = [t for t, s in want["behaviors"] if s == scheme]
        assert f"{scheme} x{n} at {ticks[0]}" in lines[2]
    contents = Counter("+".join(ids) for codelet, ids in want["broadcasts"] if not codelet.startswith("expectation"))
    top, n = contents.most_common(1)[0]
    assert lines[3].startswith(f"broadcasts ({len(want['broadcasts'])}): {top} x{n}")
    sms = next(line for line in lines if line.startswith("SMS: "))
    assert "plan 'grip'" in sms
    points = next(line for line in lines if "expectation of" in line)
    for point, tick in want["points"]:
        assert f"{point} at tick {tick}" in points
    assert ("holding", next(t for p, t in want["points"] if p == "holding")) in want["points"]
    assert f"object lifted yes, {last['object_rise']:.3f} m up at tick {last_tick}" in lines[-2]
    assert lines[-1].startswith("health: max lag") and "0 invalid, 0 dropped" in lines[-1]


@pytest.mark.e2e
def test_a_failed_grip_says_failed_in_its_first_line(failed_run, capsys):
    assert failed_run.returncode == 0, failed_run.output[-3000:]
    want = _recorded(failed_run.recording)
    assert not any(b["object_lifted"] and b["object_held"] for _, b in want["truths"])
    stuck = [t for p, t in want["points"] if p == "stuck"]
    assert stuck and "holding" not in [p for p, _ in want["points"]]
    assert main([str(failed_run.recording)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("GRIP FAILED: the object was never lifted")
    assert f"'stuck' at tick {stuck[0]}" in lines[0]
    assert "object lifted NO" in next(line for line in lines if line.startswith("sim: "))
    assert _lines(failed_run.output)[0] == lines[0]


@pytest.mark.e2e
def test_a_recording_cut_short_before_the_lift_is_summarised_as_incomplete(grip_run, tmp_path, capsys):
    data = grip_run.recording.read_bytes()
    for tenth in range(1, 10):  # the first cut that keeps messages from before the lift
        cut = tmp_path / f"cut{tenth}.mcap"
        cut.write_bytes(data[: len(data) * tenth // 10])
        want = _recorded(cut)
        if want["truths"]:
            break
    assert want["truths"] and not any(b["object_lifted"] for _, b in want["truths"]), "no cut before the lift"
    assert main([str(cut), "--json"]) == 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    assert first.startswith("NOT LIFTED") and "recording incomplete" in first
    assert "INCOMPLETE" in out.splitlines()[1]
    as_json = json.loads(out[out.index("\n{") :])
    assert as_json["finished"] is False and as_json["outcome"] == first
    assert as_json["last_tick"] == max(r.message.tick for r in read(cut, tolerate_truncation=True))


# ---------------------------------------------------------------------------- fast: no mind


def _object(**sim) -> Summary:
    base = {"lifted": False, "held": False, "rise_m": 0.0, "max_rise_m": 0.0, "first_lifted": None, "at_tick": 3000}
    return Summary("x.mcap", finished=True, scenario="grip", pacing="lockstep", world="object", messages=10,
                   last_tick=3000, sim={**base, **sim},
                   plans={"grip": {"first": 342, "last": 2992, "commands": 266, "modules": ["engarde", "home"]}})


def test_the_first_line_says_the_outcome():
    assert outcome(_object(lifted=True, held=True, rise_m=0.12, first_lifted=1040)).startswith(
        "GRIP SUCCEEDED: object lifted 0.120 m (first off the ground at tick 1040)")
    stuck = _object()
    stuck.expectations = [{"tick": 335, "codelet": "expectation:grip", "behavior": "grip-0",
                           "points": ["initial", "holding", "stuck", "final"], "ends": ["final", "stuck"]}]
    stuck.checkpoints = [{"tick": 1504, "codelet": "expectation:grip", "point": "stuck", "behavior": "grip-0"}]
    assert outcome(stuck).startswith("GRIP FAILED: the object was never lifted")
    assert "'stuck' at tick 1504" in outcome(stuck)
    stuck.checkpoints[0]["point"] = "initial"  # not ended: the run stopped while the grip was under way
    assert outcome(stuck).startswith("NOT LIFTED")
    dropped = _object(first_lifted=900)
    assert outcome(dropped).startswith("GRIP FAILED: the object was lifted at tick 900 but is down again")
    cut = _object()
    cut.finished = False
    assert outcome(cut).startswith("NOT LIFTED") and "recording incomplete: it ends at tick 3000" in outcome(cut)
    push = Summary("p.mcap", finished=True, world="robot", messages=5,
                   sim={"robot_path_m": 0.42, "boxes_moved_m": [0.0, 0.05], "at_tick": 3000})
    assert outcome(push) == "PUSHED: the robot went 0.42 m, the boxes up to 0.050 m by tick 3000"
    finger = Summary("f.mcap", finished=True, world="finger", messages=5,
                     sim={"trials": 4, "ended": 3, "arrived": 2, "at_tick": 3000})
    assert outcome(finger).startswith("POINTED: 2 of 3 finished trials reached the target")


def test_the_lines_leave_out_what_the_recording_does_not_have():
    lines = format_outcome(_object(lifted=True, held=True, rise_m=0.05, first_lifted=800)).splitlines()
    assert lines[2] == "behaviors (0): none selected" and lines[3] == "broadcasts (0): none"
    assert lines[4].startswith("SMS: plan 'grip' ticks 342..2992 (266 commands, engarde > home)")
    assert not any("expectation of" in line for line in lines)
    assert lines[-1].startswith("health: no health reports")


def test_files_that_are_no_recording_do_not_crash_it(tmp_path, capsys):
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all")
    assert main([str(garbage)]) == 1
    assert capsys.readouterr().out.startswith("UNREADABLE:")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    assert main([str(empty)]) == 1
    assert main([str(tmp_path / "missing.mcap")]) == 2
