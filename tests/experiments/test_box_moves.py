"""Who moved a box: the stretches of a push run in which a box moved, credited to the FSM out during each step."""

from __future__ import annotations

from lida.experiments.box_moves import Trace, driver_of, moved_by, pushes


def trace(frames: list[tuple[int, float, str]]) -> Trace:
    """A run of one box, a frame every 50 ticks: (trial, the box's x, the FSM out during the step to it)."""
    out = Trace()
    for k, (trial, x, driver) in enumerate(frames):
        out.add_truth(50 * k, {"trial": trial, "robot": [x - 0.1, 0.0, 0.0], "boxes": [[x, 0.0]]}, driver)
    return out


def test_a_push_is_a_stretch_of_moving_steps_credited_to_whoever_drove_each():
    run = trace([(0, 0.0, "none"), (0, 0.0, "finder"), (0, 0.005, "pusher"), (0, 0.010, "pusher"),
                 (0, 0.012, "finder"), (0, 0.012, "finder"), (0, 0.012, "finder"), (0, 0.012, "finder"),
                 (0, 0.0125, "unwedger")])
    (push,) = pushes(run)  # the creep of 0.5 mm at the end is no push
    assert (push.trial, push.start, push.end) == (0, 50, 200)
    assert abs(push.distance - 0.012) < 1e-9 and push.driver == "pusher"
    assert abs(push.by["pusher"] - 0.010) < 1e-9 and abs(push.by["finder"] - 0.002) < 1e-9
    assert abs(moved_by(run)["unwedger"] - 0.0005) < 1e-9  # every step counts in moved_by


def test_the_experimenters_reset_is_no_move_and_ends_a_push():
    run = trace([(0, 0.0, "none"), (0, 0.005, "pusher"), (1, 0.0, "none"), (1, 0.004, "finder")])
    found = pushes(run)
    assert [(p.trial, p.driver) for p in found] == [(0, "pusher"), (1, "finder")]
    assert abs(sum(moved_by(run).values()) - 0.009) < 1e-9  # not the 5 mm jump back at the reset


def test_a_short_loss_of_contact_does_not_split_a_push_a_long_one_does():
    moving = [(0, 0.0, "none"), (0, 0.005, "pusher")]
    one = trace([*moving, (0, 0.005, "pusher"), (0, 0.010, "pusher")])
    two = trace([*moving, (0, 0.005, "pusher"), (0, 0.005, "pusher"), (0, 0.005, "pusher"), (0, 0.010, "pusher")])
    assert len(pushes(one)) == 1 and len(pushes(two)) == 2


def test_the_driver_is_the_choice_that_got_out():
    assert driver_of({"choices": [{"fsm": "finder", "out": False}, {"fsm": "unwedger", "out": True}]}) == "unwedger"
    assert driver_of({"choices": []}) == "none"
