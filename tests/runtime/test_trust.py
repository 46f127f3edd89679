"""PROTOCOL.md rules 5-9: what a schema-valid message must also be (services/runtime/trust.py)."""

from __future__ import annotations

from services.runtime.envelope import Message
from services.runtime.lockstep import Lockstep, Port, Promiser
from services.runtime.trust import HORIZON, SEQ_JUMP, ClockWatch, Trust

KEY = "lida/a1/sim/sensor_frame"
CLOCK = "lida/a1/sim/clock"


def msg(seq: int, tick: int, src: str = "sim", body: dict | None = None) -> Message:
    return Message("sensor_frame", 1, src, seq, tick, body or {})


def clock(seq: int, tick: int, rate: float = 1.0) -> Message:
    return Message("clock", 1, "sim", seq, tick, {"rate": rate, "every": 50})


def take(trust: Trust, message: Message, reference: int | None = 0) -> str | None:
    verdict = trust.check(KEY, message, reference)
    if verdict is None:
        trust.accept(KEY, message)
        return None
    return verdict[0]


def test_src_must_be_the_module_of_the_key():
    trust = Trust({KEY: "sim"})
    assert take(trust, msg(0, 0, src="sms")) == "src"
    assert take(trust, msg(0, 0)) is None


def test_seq_must_move_forward_and_a_repeat_is_dropped():
    trust = Trust({KEY: "sim"})
    assert [take(trust, msg(s, 0)) for s in (0, 1, 1, 0, 3)] == [None, None, "seq", "seq", None]


def test_a_big_seq_jump_is_taken_only_when_the_next_message_follows_it():
    trust = Trust({KEY: "sim"})
    take(trust, msg(0, 0))
    far = SEQ_JUMP + 5
    assert take(trust, msg(10**12, 0)) == "seq"  # one forged message...
    assert take(trust, msg(1, 0)) is None  # ...does not stop the real stream
    assert take(trust, msg(far, 0)) == "seq"  # a real loss of many messages:
    assert take(trust, msg(far + 1, 0)) is None  # confirmed by the next one
    assert take(trust, msg(far + 2, 0)) is None


def test_ticks_far_past_the_receivers_time_are_dropped():
    trust = Trust({KEY: "sim"})
    assert take(trust, msg(0, 2**40), reference=500) == "tick"
    assert take(trust, msg(1, 500 + HORIZON + 1), reference=500) == "tick"
    assert take(trust, msg(2, 500 + HORIZON), reference=500) is None
    assert take(trust, msg(3, 0), reference=500) is None  # late is not forged: a lagging module stamps late


def test_a_dropped_message_moves_no_seq():
    trust = Trust({KEY: "sim"})
    take(trust, msg(0, 0))
    assert take(trust, msg(5, 2**40), reference=0) == "tick"
    assert take(trust, msg(1, 1), reference=0) is None


def test_forgetting_a_module_lets_its_next_incarnation_start_at_seq_0():
    trust = Trust({KEY: "sim", "lida/a1/sms/motor": "sms"})
    take(trust, msg(7, 0))
    trust.forget("sms")
    assert take(trust, msg(0, 0)) == "seq"  # another module's key keeps its seqs
    trust.forget("sim")
    assert take(trust, msg(0, 0)) is None


def test_a_starting_run_trusts_its_first_clock_and_then_only_a_clock_at_its_pace():
    watch = ClockWatch()
    assert watch.hear(clock(0, 0), wall=10.0)[0] == "trusted"
    assert watch.hear(clock(1, 2**40), wall=10.05)[0] == "clock"
    assert watch.trusted.tick == 0
    assert watch.hear(clock(2, 50), wall=10.05)[0] == "trusted"
    assert watch.hear(clock(3, 50), wall=10.1)[0] == "clock"  # no going back or standing still
    # 50 ms after the clock at 50: twice its pace (100 ticks) and two messages (100) is the reach
    assert watch.hear(clock(4, 251), wall=10.1)[0] == "clock"
    assert watch.hear(clock(5, 250), wall=10.1)[0] == "trusted"
    assert watch.trusted.now(10.1) == 250


def test_a_module_that_joins_late_waits_for_a_second_agreeing_clock():
    watch = ClockWatch()
    assert watch.hear(clock(0, 2**40), wall=5.0)[0] == "pending"  # a forged first clock...
    assert watch.reference(5.0) == 2**40
    assert watch.hear(clock(900, 60_000), wall=5.01)[0] == "clock"  # ...is not confirmed and is dropped
    assert watch.trusted.tick == -1
    assert watch.hear(clock(901, 60_050), wall=5.06)[0] == "trusted"
    assert watch.trusted.tick == 60_050 and watch.pending is None


def test_the_clocks_pace_bounds_how_far_the_next_may_be():
    watch = ClockWatch()
    watch.hear(clock(0, 1000), wall=0.0)
    # after 2 s at rate 1 the clock may have moved 2000 ticks; twice that plus two messages is the reach
    assert watch.trusted.reaches(1000 + 4100, wall=2.0)
    assert not watch.trusted.reaches(1000 + 4101, wall=2.0)


PORTS = [Port("p", "out", "in")]


def test_a_forgotten_producer_announces_no_seqs_but_keeps_its_promise():
    lockstep = Lockstep(PORTS)
    lockstep.promise("p", 9, {"out": 4})
    assert not lockstep.ready(10)  # out 0..4 not here
    lockstep.forget("p")
    assert lockstep.ready(10)  # they will never come: the promise through 9 stands
    assert not lockstep.ready(11)


def test_a_late_joiner_adopts_what_its_producers_announced_and_resumes_where_they_are():
    lockstep = Lockstep([*PORTS, Port("q", "out", "other")])
    lockstep.promise("p", 1209, {"out": 120})
    assert lockstep.unheard() == ["q"]
    lockstep.promise("q", 1199, {"out": 40})
    assert lockstep.joined_late() and lockstep.resume_tick() == 1200
    assert not lockstep.ready(1200)
    lockstep.adopt()
    assert lockstep.ready(1200)


def test_a_mind_that_starts_is_not_a_late_joiner():
    lockstep = Lockstep(PORTS)
    lockstep.promise("p", -1, {"out": -1})
    assert not lockstep.joined_late()


def test_the_last_promise_is_made_again_with_the_seqs_since():
    promiser = Promiser()
    assert promiser.again({"out": -1}) is None
    promiser.watermark(-1, {"out": -1})
    promiser.watermark(19, {"out": 3})
    assert promiser.again({"out": 4}) == (19, {"through": 19, "seqs": {"out": 4}, "final": False})
    promiser.watermark(200, {"out": 9}, final=True)
    assert promiser.again({"out": 9})[1]["final"] is True
