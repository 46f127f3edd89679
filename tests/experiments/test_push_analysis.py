"""The push experiment's measures and tests, without running the mind."""

from __future__ import annotations

import pytest

from lida.experiments import push
from lida.experiments.box_moves import Trace


def test_the_average_reward_is_the_rewards_so_far_over_the_steps_so_far():
    rewards = [1.0, -3.0, 0.0, 1.0, 1.0, 0.0]
    assert push.average_reward(rewards, 2) == [pytest.approx(-1.0), pytest.approx(-0.25), pytest.approx(0.0)]


def test_every_condition_runs_with_every_seed_for_the_whole_protocol():
    runs = push.conditions(push.Size(trials=10, steps=500, seeds=2), seed=3)
    assert len(runs) == 5 * 2 * 6 * 2 and {r.ticks for r in runs} == {10 * 500 * push.STEP}  # layouts, readings
    assert [r.seed for r in runs[:6]] == [3] * 6 and runs[6].name == "random_commanded_fig23_seed4"
    dynamic = next(r for r in runs if r.name == "dynamic_commanded_fig23_seed3")
    assert dynamic.overlay["sms"]["learning"] == {"mode": "learned", "beta": "dynamic"}
    assert dynamic.overlay["sms"]["values"] == {"push": {"measured": 0.0}} and dynamic.base == "push"
    measured = next(r for r in runs if r.name == "dynamic_measured_walls_seed3")
    assert measured.overlay["sms"]["values"] == {"push": {"measured": 1.0}} and measured.seed == 3
    assert measured.base == "push_walls" and {r.base for r in runs} == set(push.LAYOUTS.values())
    assert dynamic.overlay["sim"]["push"] == {"enabled": True, "steps": 500, "step_ticks": 50}


def test_welch_is_one_sided_and_needs_two_seeds():
    assert push.welch([3.0, 3.1, 2.9], [1.0, 1.1, 0.9]) < 0.01
    assert push.welch([1.0, 1.1, 0.9], [3.0, 3.1, 2.9]) > 0.99
    assert push.welch([1.0], [0.0]) is None


def test_a_claim_holds_only_if_every_comparison_does():
    values = {name: [1.0, 1.2] for name in push.CONDITIONS}
    values["random"] = [0.0, 0.1]
    values["dynamic"] = [2.0, 2.2]
    rows = {(c["claim"], c["criterion"]): c for c in push.claims(values, values)}
    assert rows[("learning beats random", "average reward")]["holds"]
    assert rows[("dynamic is best", "box distance")]["holds"]
    assert not rows[("handcoded is second (beats the constant rates)", "average reward")]["holds"]  # ties are no win


def test_each_reading_gets_its_own_table_figures_and_claims(tmp_path, monkeypatch):
    """Runs of both readings are told apart by name; the measured reading's boxes are its own."""
    size = push.Size(trials=2, steps=20, seeds=2, sample=5, layouts=("fig23", "dense"))
    runs = [push.Run(c, tmp_path / f"{c.name}.mcap", 1.0, 0) for c in push.conditions(size)]
    moved = {("commanded", "fig23"): 0.5, ("measured", "fig23"): 0.1, ("commanded", "dense"): 0.7,
             ("measured", "dense"): 0.3}

    def fake(recording):
        name, reading, layout = recording.stem.rsplit("_seed", 1)[0].rsplit("_", 2)
        trace = Trace()
        for k, x in enumerate((0.0, 0.0, 0.01, 0.02) if layout == "fig23" else (0.0,) * 4):  # a box pushed in fig23
            trace.add_truth(50 * k, {"trial": 0, "robot": [x, 0.0, 0.0], "boxes": [[x, 0.0]]},
                            "pusher" if name.startswith(("constant", "dynamic")) else "finder")
        return push.PushRun([1.0, -3.0] * 20, [moved[(reading, layout)]] * 2, trace)

    monkeypatch.setattr(push, "read_run", fake)
    summary = push.analyse(runs, tmp_path, size)
    for (reading, layout), distance in moved.items():
        table = summary["layouts"][layout]["readings"][reading]["table3"]
        assert table["dynamic"]["distance_m"] == pytest.approx(2 * distance) and table["dynamic"]["seeds"] == 2
        for name in (f"fig24_{layout}_{reading}.png", f"table3_{layout}_{reading}.png", f"push_{layout}_{reading}.csv"):
            assert (tmp_path / name).is_file(), name
    fig23 = summary["layouts"]["fig23"]["readings"]["measured"]
    assert fig23["table3"]["handcoded"]["moved_by_m"] == {"finder": 0.02}  # its finder drove the push
    assert fig23["learned_push"]["pushes_by_pusher"] == 8 and (tmp_path / "box_push_fig23_measured.png").is_file()
    assert "its pusher moved a box 20 mm" in fig23["learned_push"]["answer"]
    assert summary["layouts"]["dense"]["readings"]["commanded"]["learned_push"]["answer"].startswith("no learned")
    text = (tmp_path / "summary.txt").read_text()
    assert "layout dense (push_dense), forward movement measured" in text
    assert "density check: the random agent moved the boxes 1.4000 m" in text
