"""The step message (protocol 2): what a module's outbox makes of its steps, and what a recording makes of it."""

from __future__ import annotations

from services.runtime.envelope import Message
from services.runtime.schemas import registry
from services.runtime.step import STEP, Expander, Outbox

KEY = "lida/a1/tick/step"


def frame(seq: int, tick: int) -> Message:
    return Message("features", 1, "sim", seq, tick, {"features": {"n": float(tick)}}, "lida/a1/sim/out")


def step_message(body: dict, tick: int, seq: int = 0, src: str = "tick") -> Message:
    return Message(STEP, registry()[STEP].version, src, seq, tick, body, KEY)


def test_each_channel_counts_its_own_outputs_and_the_outbox_empties_into_the_body():
    box = Outbox()
    box.add_output("out", "features", 1, {"features": {"n": 1.0}})
    box.add_output("echo", "features", 1, {"features": {"n": 2.0}})
    box.add_output("out", "features", 1, {"features": {"n": 3.0}})
    body = box.body({"through": 9, "seqs": dict(box.seqs), "final": False})
    assert [(o["channel"], o["seq"]) for o in body["out"]] == [("out", 0), ("echo", 0), ("out", 1)]
    assert body["promise"]["seqs"] == {"out": 1, "echo": 0}
    assert box.body() == {"out": [], "consumed": []}  # emptied; no promise unless one is given
    box.add_output("out", "features", 1, {"features": {"n": 4.0}})
    assert box.body()["out"][0]["seq"] == 2  # seqs go on across step messages


def test_a_step_that_consumed_nothing_notes_nothing_and_consumed_lists_wait_in_order():
    box = Outbox()
    box.add_consumed(5, {})
    box.add_consumed(7, {"ticks": [frame(0, 5), frame(1, 6)]})
    box.add_consumed(9, {"ticks": [frame(2, 8)]})
    consumed = box.body()["consumed"]
    assert [c["tick"] for c in consumed] == [7, 9]
    assert consumed[0]["inputs"] == [
        {"port": "ticks", "key": "lida/a1/sim/out", "seq": 0, "tick": 5},
        {"port": "ticks", "key": "lida/a1/sim/out", "seq": 1, "tick": 6},
    ]


def test_the_recordings_view_is_protocol_1s_messages_in_protocol_1s_order():
    box = Outbox()
    box.add_consumed(3, {"ticks": [frame(0, 2)]})  # a step that published nothing: its list waited
    box.add_consumed(13, {"ticks": [frame(1, 12)]})
    box.add_output("out", "features", 1, {"features": {"n": 13.0}})
    body = box.body({"through": 22, "seqs": {"out": 0}, "final": False})
    expander = Expander("lida/a1")
    view = expander.view(step_message(body, 13))
    assert [(m.key.rsplit("/", 1)[-1], m.schema, m.seq, m.tick) for m in view] == [
        ("manifest", "manifest", 0, 3),
        ("out", "features", 0, 13),
        ("manifest", "manifest", 1, 13),
        ("watermark", "watermark", 0, 22),
    ]
    assert all(registry()[m.schema].errors(m) is None for m in view)
    assert view[1].key == "lida/a1/tick/out" and view[1].body == {"features": {"n": 13.0}}
    assert view[3].body == {"through": 22, "seqs": {"out": 0}, "final": False}
    # the next step message's manifests and watermarks go on numbering per key
    again = expander.view(step_message({"out": [], "consumed": [], "promise": {"through": 32, "seqs": {"out": 0},
                                                                                "final": True}}, 32, seq=1))
    assert [(m.schema, m.seq, m.tick) for m in again] == [("watermark", 1, 32)]


def test_the_view_keeps_to_the_step_keys_module_and_leaves_what_is_no_step_message_alone():
    expander = Expander("lida/a1")
    body = {"out": [{"channel": "out", "schema": "features", "version": 1, "seq": 0,
                     "body": {"features": {"n": 1.0}}}], "consumed": []}
    forged = expander.view(step_message(body, 4, src="intruder"))
    assert [m.key for m in forged] == ["lida/a1/tick/out"] and forged[0].src == "intruder"  # recorded where it came
    broken = step_message({"out": "nothing"}, 4)
    assert expander.view(broken) == [broken]  # not the step schema: itself, as it came
    health = Message("health", 1, "tick", 0, 0, {}, "lida/a1/tick/health")
    assert expander.view(health) == [health]


def test_a_step_after_skipped_ticks_is_noted_with_the_step_before_it_even_with_nothing_consumed():
    """A realtime module that fell behind steps only its latest due tick; the entry's `after` lets a
    replay step where it stepped (PROTOCOL.md 2.4), and the recording's manifest keeps it."""
    box = Outbox()
    box.add_consumed(12, {}, after=2)  # ticks 7 skipped, nothing consumed
    box.add_consumed(17, {"ticks": [frame(0, 16)]})
    body = box.body()
    assert body["consumed"][0] == {"tick": 12, "inputs": [], "after": 2}
    assert "after" not in body["consumed"][1]
    view = Expander("lida/a1").view(step_message(body, 17))
    assert [(m.tick, m.body.get("after")) for m in view] == [(12, 2), (17, None)]
    assert all(registry()[m.schema].errors(m) is None for m in view)
    assert registry()[STEP].errors(step_message(body, 17)) is None
