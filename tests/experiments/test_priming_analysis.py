"""The priming experiment's analysis on made-up trials: Table 4's cleaning, the amplitude, the trend, the claims,
and the runner's resumption (a finished configuration is not run again, one declared differently is)."""

from __future__ import annotations

from pathlib import Path

import pytest

from lida.experiments import runner
from lida.experiments.priming import Trial, claims, configuration, kept, speed_claim, trajectory, trend


def trial(index: int, arrive_after: int, wrong: float = 0.0, consistent: bool = False, blank: int = 30) -> Trial:
    """A trial: still until 200 ticks after mask onset, `wrong` m the wrong way, then straight to the target.

    Its speed at each frame is the change of the distance since the frame before (5 ticks, m/s).
    """
    prime, mask = 1000, 1010 + blank
    ticks = list(range(prime, mask + arrive_after + 1, 5))
    distance = []
    for t in ticks:
        s = t - mask
        if s < 200:
            d = 0.1
        elif s < 240:
            d = 0.1 + wrong * (s - 200) / 40
        else:
            d = max(0.0, 0.1 + wrong - (0.1 + wrong - 0.01) * (s - 240) / (arrive_after - 240))
        distance.append(d)
    speed = [0.0] + [abs(b - a) / 0.005 for a, b in zip(distance, distance[1:], strict=False)]
    return Trial(index, consistent, blank, "ur", prime, mask, mask + arrive_after, mask + arrive_after, ticks, distance,
                 speed, start=mask + 190)


def test_table4_discards_trials_more_than_one_std_from_the_mean_running_time():
    times = [400, 410, 420, 430, 440, 600]
    trials = [trial(k, t) for k, t in enumerate(times)]
    clean = kept(trials)
    assert [t.running_time for t in clean] == [400, 410, 420, 430, 440]  # the 600 is > 1 std from the mean
    no_arrival = trial(9, 420)
    no_arrival.arrived = -1
    assert no_arrival not in kept([*trials, no_arrival])


def test_an_early_start_is_not_kept():
    early = trial(0, 420)
    early.early = True
    assert [t.index for t in kept([early, trial(1, 420)])] == [1]


def test_the_amplitude_is_the_largest_distance_after_mask_onset_minus_the_distance_then():
    assert trial(0, 420, wrong=0.015).amplitude() == pytest.approx(0.015, abs=1e-4)
    assert trial(0, 420).amplitude() == pytest.approx(0.0)


def test_the_trajectory_starts_at_mask_onset_and_holds_the_arrival():
    t = trial(0, 420, blank=30)
    curve = trajectory([t])
    assert curve["t"][0] == 40 and curve["t"][-1] == 460  # mask onset and arrival, since prime onset
    assert curve["mean"][0] == pytest.approx(100.0)
    assert t.at(10_000) == t.at(460)  # after arrival: the distance at arrival


def test_the_trend_of_the_amplitude_with_the_blank():
    rising = trend({0: [1.0, 1.2], 20: [5.0, 5.3], 40: [9.0, 9.4]})
    assert rising["slope_mm_per_10_ticks"] == pytest.approx(2.0, abs=0.1) and rising["p"] < 0.01
    flat = trend({0: [5.0, 6.0], 20: [6.0, 5.0], 40: [5.0, 6.0]})
    assert flat["p"] > 0.2


def test_the_claims_hold_or_fail_on_the_data():
    """Consistent straight, inconsistent a growing detour: all three hold; a consistent detour breaks the first."""
    by_config, amplitudes = {}, {}
    for b, wrong in ((0, 0.004), (20, 0.010), (40, 0.016)):
        for consistent in (True, False):
            ts = [trial(k, 420 + k, wrong=0.0 if consistent else wrong + 0.0002 * k, consistent=consistent, blank=b)
                  for k in range(6)]
            by_config[(consistent, b)] = configuration(ts)
            amplitudes[(consistent, b)] = [t.amplitude() * 1000 for t in kept(ts)]
    slope = trend({b: amplitudes[(False, b)] for b in (0, 20, 40)})
    assert [c["holds"] for c in claims(by_config, amplitudes, slope)] == [True, True, True]
    by_config[(True, 20)]["straight"] = 0
    assert claims(by_config, amplitudes, slope)[0]["holds"] is False


def test_a_finished_configuration_is_not_run_again_but_one_declared_differently_is(tmp_path: Path, monkeypatch):
    done = runner.Condition("a", {"sim": {"priming": {"trials": 3}}}, ticks=100, base="priming")
    other = runner.Condition("b", {}, ticks=100, base="priming")
    runner.write_variant(done, tmp_path / "scenarios")
    (tmp_path / "recordings").mkdir()
    (tmp_path / "recordings" / "a.mcap").write_bytes(b"x")
    (tmp_path / "recordings" / "a.done").write_text(runner.variant_text(done))  # it went to its last tick
    monkeypatch.setattr(runner, "finished", lambda path: True)
    ran: list[str] = []

    def fake_run(condition, out, port):
        ran.append(condition.name)
        return runner.Run(condition, out / "recordings" / f"{condition.name}.mcap", 1.0, 0)

    monkeypatch.setattr(runner, "run_condition", fake_run)
    runs = runner.run_all([done, other], tmp_path, resume=True)
    assert ran == ["b"] and [r.condition.name for r in runs] == ["a", "b"]
    bigger = runner.Condition("a", {"sim": {"priming": {"trials": 30}}}, ticks=1000, base="priming")
    ran.clear()
    runner.run_all([bigger], tmp_path, resume=True)
    assert ran == ["a"]


def test_a_run_stopped_short_is_run_again_though_its_recording_was_closed(tmp_path: Path, monkeypatch):
    """A killed experiment's recorder closes the recording cleanly: only the run's end marks it done."""
    cut = runner.Condition("a", {}, ticks=100, base="priming")
    runner.write_variant(cut, tmp_path / "scenarios")
    (tmp_path / "recordings").mkdir()
    (tmp_path / "recordings" / "a.mcap").write_bytes(b"x")
    monkeypatch.setattr(runner, "finished", lambda path: True)
    ran: list[str] = []
    monkeypatch.setattr(runner, "run_condition", lambda c, out, port: ran.append(c.name) or runner.Run(c, out, 1.0, 0))
    runner.run_all([cut], tmp_path, resume=True)
    assert ran == ["a"]


def test_the_peak_speed_is_the_fastest_frame_before_arrival_and_its_claim_follows_the_trend():
    slow, fast = trial(0, 420), trial(1, 300)
    assert slow.peak_speed() == pytest.approx((0.1 - 0.01) / 0.180, rel=0.05)  # 90 mm in 180 ticks (ms)
    assert fast.peak_speed() > slow.peak_speed()
    rising = {False: trend({0: [600.0, 601.0], 20: [620.0, 621.0], 40: [640.0, 639.0]}),
              True: trend({0: [600.0, 601.0], 20: [601.0, 600.0], 40: [600.0, 601.0]})}
    assert speed_claim(rising)["holds"] is True
    assert speed_claim({False: rising[True], True: rising[True]})["holds"] is False
