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
