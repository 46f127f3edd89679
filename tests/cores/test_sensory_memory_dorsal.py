"""Sensory memory's dorsal stream carries the lift experimenter's feedback on to the SMS."""

from __future__ import annotations

from services.sensory_memory.core import dorsal_values

from .harness import frame


def test_the_feedback_of_the_hand_goes_on_in_the_dorsal_stream() -> None:
    values = dorsal_values({**frame(), "feedback": {"hand_x": 0.26, "hand_z": 0.07}})
    assert values["feedback_hand_x"] == 0.26 and values["feedback_hand_z"] == 0.07


def test_without_feedback_there_are_no_feedback_values() -> None:
    assert not any(key.startswith("feedback_") for key in dorsal_values(frame()))
    partial = dorsal_values({**frame(), "feedback": {"hand_x": float("nan"), "hand_z": 0.07}})
    assert "feedback_hand_x" not in partial and partial["feedback_hand_z"] == 0.07


def test_the_push_robot_s_distances_bump_and_stuck_go_on_in_the_dorsal_stream() -> None:
    frame = {"distance": {"front_left": 0.12, "right_back": -1.0}, "bump": 1, "stuck": 0}
    values = dorsal_values(frame)
    assert values["distance_front_left"] == 0.12 and values["distance_right_back"] == -1.0
    assert (values["bump"], values["stuck"]) == (1.0, 0.0)
    assert "bump" not in dorsal_values({"joints": {"joint1": 0.1}})  # the arm has no such switches


def test_a_key_ending_in_a_star_reads_every_key_with_that_prefix() -> None:
    from services.sensory_memory.core import resolve

    view = {"distance": {"front_left": 0.1, "front_right": -1.0, "left_front": 0.2}}
    assert sorted(resolve(view, "distance.front_*")) == [-1.0, 0.1]
    assert resolve(view, "distance.*") == [0.1, -1.0, 0.2]
