"""The push experiment's measures and tests, without running the mind."""

from __future__ import annotations

import pytest

from lida.experiments import push


def test_the_average_reward_is_the_rewards_so_far_over_the_steps_so_far():
    rewards = [1.0, -3.0, 0.0, 1.0, 1.0, 0.0]
    assert push.average_reward(rewards, 2) == [pytest.approx(-1.0), pytest.approx(-0.25), pytest.approx(0.0)]


def test_every_condition_runs_with_every_seed_for_the_whole_protocol():
    runs = push.conditions(push.Size(trials=10, steps=500, seeds=2), seed=3)
    assert len(runs) == 12 and {r.ticks for r in runs} == {10 * 500 * push.STEP}
    assert [r.seed for r in runs[:6]] == [3] * 6 and runs[6].name == "random_seed4"
    dynamic = next(r for r in runs if r.name == "dynamic_seed3")
    assert dynamic.overlay["sms"]["learning"] == {"mode": "learned", "beta": "dynamic"}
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
