"""The expectation codelet's path through the whole mind (in process, as the lockstep mind runs it).

Action selection makes the codelet with the grip behavior; the global workspace runs it on the
situation (what perception recognised and the workspace holds); its findings compete and, once
broadcast, reach procedural memory, where a final or a stuck result ends the grip behavior
(Dong 2016, ch. 4, lines 977-985). Without that ending no second grip is ever selected.
"""

from __future__ import annotations

import pytest

from services.runtime.declarations import overlay, read
from services.runtime.inprocess import InProcessMind
from services.runtime.paths import SCENARIOS
from services.runtime.wiring import wiring

TRIALS = {"sim": {"trials": {"enabled": True, "hold_ticks": 1000}}, "sms": {"restart": True}}


def run(changes: dict, ticks: int) -> list:
    declaration = overlay(read(SCENARIOS / "grip.toml"), changes)
    return InProcessMind.build(wiring(), declaration, seed=0, validate=True).run(ticks)


def on(messages, channel: str) -> list:
    return [m for m in messages if m.key.endswith(f"/{channel}")]


def points(messages) -> list[tuple[int, str, str, float]]:
    """(tick, check point, behavior, coalition activation) of every broadcast expectation finding."""
    return [
        (m.tick, n["id"], n["behavior"], m.body["coalition"]["activation"])
        for m in on(messages, "global_workspace/broadcast")
        for n in m.body["coalition"]["nodes"]
        if m.body["coalition"]["codelet"] == "expectation:grip"
    ]


def test_stuck_is_recognised_from_perception_wins_and_ends_the_grip_behavior():
    messages = run({"sim": {"take_away_at": 400}}, 4000)
    (behavior,) = on(messages, "procedural/behavior")  # one grip, never selected again
    (codelet,) = on(messages, "procedural/expectation")
    assert codelet.tick == behavior.tick and codelet.body["behavior"] == behavior.body["id"] == "grip-0"
    found = points(messages)
    assert [(p, b) for _, p, b, _ in found] == [("initial", "grip-0"), ("stuck", "grip-0")]
    # the activation comes from the codelet (base-level 1.0) and what it found (the point's node), less the
    # decay while the coalition waited: not a fixed 0.9
    nodes = [n["activation"] for m in on(messages, "global_workspace/broadcast") for n in m.body["coalition"]["nodes"]
             if m.body["coalition"]["codelet"] == "expectation:grip"]  # fmt: skip
    assert all(a <= n for (*_, a), n in zip(found, nodes, strict=True)) and len({a for *_, a in found}) == 2
    percepts = on(messages, "perception/percept")
    recognised = next(m.tick for m in percepts if any(n["id"] == "stuck" for n in m.body["nodes"]))
    assert recognised < found[1][0]  # recognised by PAM first, then attended to
    modules = [m.body["module"] for m in on(messages, "sms/motor")]
    assert "egypt" in modules and modules[-1] == "home"  # the plan itself still retracts home


@pytest.fixture(scope="module")
def trials():
    return run(TRIALS, 4500)


def test_in_consecutive_trials_each_grip_follows_the_final_result_of_the_last(trials):
    behaviors = [(m.tick, m.body["id"]) for m in on(trials, "procedural/behavior")]
    found = points(trials)
    assert [b for _, b in behaviors] == ["grip-0", "grip-1", "grip-2"]
    assert [(p, b) for _, p, b, _ in found][:6] == [
        ("initial", "grip-0"), ("holding", "grip-0"), ("final", "grip-0"),
        ("initial", "grip-1"), ("holding", "grip-1"), ("final", "grip-1"),
    ]  # fmt: skip
    finals = [t for t, p, _, _ in found if p == "final"]
    assert finals[0] < behaviors[1][0] and finals[1] < behaviors[2][0]  # the end came first
    assert sum(1 for m in on(trials, "sim/truth") if m.body.get("trial") == 2) > 0  # two grips completed


def test_without_an_end_result_the_grip_is_never_selected_again(trials):
    """The same run with a grip scheme whose expectation has no ends: the behavior stays under way."""
    declaration = read(SCENARIOS / "grip.toml")
    schemes = [
        {**s, "expectation": {**s["expectation"], "ends": []}} if s["id"] == "grip" else s
        for s in declaration["procedural"]["schemes"]
    ]
    messages = run({**TRIALS, "procedural": {"schemes": schemes}}, 4500)
    assert [m.body["id"] for m in on(messages, "procedural/behavior")] == ["grip-0"]
    assert "final" in [p for _, p, _, _ in points(messages)]  # it was aware of the final result all the same
