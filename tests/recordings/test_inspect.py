"""inspect: the summary of a recording and its text table."""

from __future__ import annotations

from pathlib import Path

from lida.recordings.inspect import format_channels, summary
from recorder.writer import RecordingWriter
from services.runtime.schemas import registry
from tests.support.envelopes import BODIES, message, payload

CLOCK = "lida/a1/sim/clock"
HEALTH = "lida/a1/sim/health"


def test_test_bodies_fit_their_schemas() -> None:
    for name in BODIES:
        assert registry()[name].errors(message(name, 0, 0)) is None


def test_summary_counts_channels_ticks_and_gaps(mcap_path: Path) -> None:
    with RecordingWriter(mcap_path, {"lida.run": {"agent": "a1"}}) as writer:
        for seq in (0, 1, 2, 5):
            writer.write(CLOCK, payload("clock", seq, 100 + seq), seq)
        writer.write(HEALTH, payload("health", 0, 1000), 9)
        writer.write(HEALTH, b"junk", 10)
    s = summary(mcap_path)
    assert s["finished"] is True
    assert s["complete"] is False
    assert s["channels"] == [
        {"topic": CLOCK, "schema": "clock", "count": 4, "first_tick": 100, "last_tick": 105, "gaps": 2, "reordered": 0},
        {
            "topic": HEALTH,
            "schema": "health",
            "count": 1,
            "first_tick": 1000,
            "last_tick": 1000,
            "gaps": 0,
            "reordered": 0,
        },
    ]
    assert s["totals"] == {
        "messages": 5, "channels": 2, "gaps": 2, "reordered": 0, "restarts": 0, "unconfirmed": 0,
        "undecodable": 1, "dropped": 0,
    }
    assert (s["first_tick"], s["last_tick"], s["duration_ticks"]) == (100, 1000, 900)
    assert s["metadata"] == ["lida.counts", "lida.gaps", "lida.run"]
    text = format_channels(s)
    assert CLOCK in text and HEALTH in text and "INCOMPLETE" in text and "undecodable 1" in text
    assert "900 ticks = 0.900 s" in text
    print(text)


def test_a_publisher_started_again_counts_as_a_restart_not_a_reordering(mcap_path: Path) -> None:
    with RecordingWriter(mcap_path, {"lida.run": {"agent": "a1"}}) as writer:
        for at, seq in enumerate((0, 1, 2, 0, 1, 1, 3)):  # a new incarnation at the second 0; a repeat; a gap
            writer.write(CLOCK, payload("clock", seq, 100 + at), at)
    s = summary(mcap_path)
    assert s["totals"]["restarts"] == 1
    assert s["totals"]["reordered"] == 1
    assert s["totals"]["gaps"] == 1
    assert "restarts 1" in format_channels(s)


def test_forged_next_seqs_then_a_forged_0_are_strays_not_a_restart() -> None:
    from recorder.stats import KeyStats

    stats = KeyStats()
    for seq in (*range(600), 600, 601, 0, 600, 601, 602):  # forged 600, 601 and 0, then the real 600...
        stats.observe(seq, 0)
    assert (stats.missing, stats.restarts, stats.unconfirmed, stats.reordered) == (0, 0, 1, 2)


def test_one_stray_or_forged_seq_does_not_make_a_complete_recording_incomplete() -> None:
    from recorder.stats import SEQ_JUMP, KeyStats

    stats = KeyStats()
    for seq in (0, 1, 2, 3, 0, 4, 5, 2**40, 6, 7, 8 + SEQ_JUMP + 1, 8 + SEQ_JUMP + 2, 0, 1, 2):
        stats.observe(seq, 0)
    # the 0 after 3 and the 2**40 were strays (the old run went on); the jump past SEQ_JUMP was a loss
    # (the next followed it); the last 0 began a new incarnation
    assert (stats.unconfirmed, stats.missing, stats.restarts, stats.reordered) == (2, SEQ_JUMP + 1, 1, 0)


def test_a_clean_recording_is_complete(mcap_path: Path) -> None:
    with RecordingWriter(mcap_path, {}) as writer:
        for seq in range(3):
            writer.write(CLOCK, payload("clock", seq, seq), seq)
    s = summary(mcap_path)
    assert s["complete"] is True
    assert "complete" in format_channels(s).splitlines()[0]


def test_an_empty_recording(mcap_path: Path) -> None:
    RecordingWriter(mcap_path, {}).close()
    s = summary(mcap_path)
    assert s["totals"]["messages"] == 0 and s["duration_ticks"] == 0 and s["complete"] is True
    assert "ticks -..-" in format_channels(s)
