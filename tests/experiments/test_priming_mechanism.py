"""Chapter 7's priming made by the mechanism, on the in-process mind (every core, stepped by the lockstep rule).

What the chapter states, measured from the finger: inconsistent trials first go the wrong way, the more so the
longer the blank; consistent trials go straight; the prime's plan was made before the mask's and has the more
tension when the behavior starts both; the longer blank's inconsistent movement reaches a higher peak speed, and the
arrival period brings the finger to rest on the target. And the ablations: no tension growth, no wrong way; a
slower conscious path, a later onset and (as said in ``ABLATIONS`` before it was run) a smaller amplitude at a long
blank; a fixed maximal force, the same peak speed at every blank.
"""

from __future__ import annotations

import functools
import statistics
import tempfile
from pathlib import Path

import pytest

from lida.experiments.priming import condition, in_process

FOLDER = Path(tempfile.mkdtemp(prefix="lida-priming-mechanism-"))  # the conditions' declaration files


@functools.cache
def trials(consistent: bool, blank: int, ablation: str | None = None):
    return in_process(condition(consistent, blank, trials=2, ablation=ablation), FOLDER).trials


def amplitude_mm(consistent: bool, blank: int, ablation: str | None = None) -> float:
    return statistics.mean(t.amplitude() * 1000 for t in trials(consistent, blank, ablation))


def peak(consistent: bool, blank: int, ablation: str | None = None) -> float:
    return statistics.mean(t.peak_speed() for t in trials(consistent, blank, ablation))


def onset(consistent: bool, blank: int, ablation: str | None = None) -> float:
    return statistics.mean(t.start - t.mask_onset for t in trials(consistent, blank, ablation))


def test_inconsistent_trials_go_the_wrong_way_more_with_a_longer_blank():
    amplitudes = [amplitude_mm(False, blank) for blank in (0, 20, 50)]
    assert amplitudes[0] > 0.5  # the wrong way, even at blank 0 (SOA 10)
    assert amplitudes[0] < amplitudes[1] < amplitudes[2]
    assert all(t.arrived >= 0 for t in trials(False, 50))  # then corrected: every trial arrives


def test_the_prime_plan_waits_longer_and_has_the_more_tension_when_the_behavior_starts_both():
    for t in trials(False, 30):
        assert t.prime_onset <= t.prime_plan < t.mask_onset <= t.mask_plan < t.start
        own = [p for p in t.plans if p["own"]]
        other = [p for p in t.plans if not p["own"]]
        assert len(own) == 1 and len(other) == 1  # two plans, both started by the behavior
        assert other[0]["tension"] > own[0]["tension"] > 0


def test_consistent_trials_run_two_plans_and_go_straight():
    for t in trials(True, 30):
        assert len(t.plans) == 2 and all(p["plan"].startswith(t.plans[0]["plan"].split("#")[0]) for p in t.plans)
        assert t.amplitude() * 1000 < 0.5 and t.arrived >= 0


def test_without_tension_growth_the_wrong_way_vanishes():
    assert amplitude_mm(False, 50) > 5.0
    assert amplitude_mm(False, 50, "no_tension") < 0.5
    assert amplitude_mm(False, 0, "no_tension") < 0.5


@pytest.mark.parametrize("blank", [0, 50])
def test_a_slower_conscious_path_starts_later(blank):
    assert onset(False, blank, "slow_conscious") > onset(False, blank) + 3


def test_a_slower_conscious_path_gives_less_wrong_way_at_a_long_blank():
    """Both plans wait longer; with the rise of tension slowing, their difference shrinks (ABLATIONS' prediction)."""
    assert amplitude_mm(False, 50, "slow_conscious") < amplitude_mm(False, 50)


def test_a_movement_that_went_further_the_wrong_way_corrects_faster():
    """Line 1609: inconsistent, the longer blank's movement has the higher peak speed; consistent ones do not differ."""
    assert peak(False, 0) < peak(False, 20) < peak(False, 50)
    assert peak(False, 50) > 1.05 * peak(True, 50)
    assert abs(peak(True, 50) - peak(True, 0)) < 0.005 * peak(True, 0)


def test_with_a_fixed_maximal_force_the_peak_speed_does_not_depend_on_the_blank():
    assert abs(peak(False, 50, "fixed_limit") - peak(False, 0, "fixed_limit")) < 0.005 * peak(False, 0, "fixed_limit")
    assert peak(False, 50, "fixed_limit") < peak(False, 50)


def test_the_arrival_period_brings_the_finger_to_rest_on_the_target():
    """Line 1611: after its arrival (10 mm) the finger slows linearly and rests on the target; then the trial ends."""
    for t in trials(False, 30):
        assert t.arrived >= 0 and 20 <= t.rest - t.arrived <= 60
        assert t.at(t.rest - t.prime_onset) < 0.001
