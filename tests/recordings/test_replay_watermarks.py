"""Replay checks a lockstep module's watermarks against the shell's rule, not only its data."""

from __future__ import annotations

from lida.recordings.replay import Promises, ReplayResult, _compare_watermarks
from services.runtime.envelope import Message


def watermark(tick: int, through: int, seq: int, final: bool = False) -> Message:
    return Message("watermark", 1, "m", 0, tick, {"through": through, "seqs": {"out": seq}, "final": final})


def stepped() -> Promises:
    """A module of period 10, phase 1, publishing once at tick 1, to its end at tick 30."""
    promises = Promises(["out"])
    promises.promise(0)
    promises.count({"out": [{}]})
    for tick in (1, 11, 21):
        promises.promise(tick + 9)
    promises.promise(30, final=True)
    return promises


def test_the_rule_gives_the_first_each_moved_and_the_final_promise():
    assert stepped().published == [(0, 0, {"out": -1}, False), (10, 10, {"out": 0}, False),
                                   (20, 20, {"out": 0}, False), (30, 30, {"out": 0}, False), (30, 30, {"out": 0}, True)]


def test_a_missing_or_wrong_watermark_is_a_mismatch():
    want = stepped().published
    good = [watermark(t, th, s["out"], f) for t, th, s, f in want]
    result = ReplayResult("m")
    _compare_watermarks(result, want, good)
    assert result.ok
    missing = ReplayResult("m")
    _compare_watermarks(missing, want, [*good[:1], *good[2:]])
    assert "watermark[1]: recorded tick 20 through 20" in missing.mismatches[0]
    stale = ReplayResult("m")
    _compare_watermarks(stale, want, [*good[:1], watermark(10, 10, -1), *good[2:]])
    assert "seqs {'out': -1}" in stale.mismatches[0]


def test_a_recording_cut_short_is_compared_as_far_as_it_goes():
    want = stepped().published
    result = ReplayResult("m")
    _compare_watermarks(result, want, [watermark(t, th, s["out"], f) for t, th, s, f in want[:2]])
    assert result.ok


def test_outputs_are_the_same_to_the_last_bits_of_a_float_only():
    from lida.recordings.replay import same

    assert same({"a": [0.25, 1, "x"]}, {"a": [0.2500000000000001, 1, "x"]})  # one ulp: the same output
    assert not same({"a": [0.25]}, {"a": [0.2500001]})  # a change of behavior is not
    assert not same({"a": 1}, {"a": 1, "b": 2}) and not same([1.0, 2.0], [1.0]) and not same(True, 1.0)
