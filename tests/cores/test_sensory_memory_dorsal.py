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


def test_the_finger_s_position_display_and_places_go_on_in_the_dorsal_stream() -> None:
    frame = {
        "finger": {"x": 0.01, "y": -0.02},
        "display": {"fixation": 1.0, "red_disk_ur": 0.0, "red_ring_ur": 1.0, "green_ring_dl": 1.0},
        "places": {"ur_x": 0.07, "ur_y": 0.07, "dl_x": -0.07, "dl_y": -0.07},
    }
    values = dorsal_values(frame)
    assert (values["finger_x"], values["finger_y"]) == (0.01, -0.02)
    assert (values["display_fixation"], values["display_red_disk_ur"], values["display_red_ring_ur"]) == (1.0, 0.0, 1.0)
    assert (values["places_ur_x"], values["places_dl_y"]) == (0.07, -0.07)
    assert not any(key.startswith(("finger_", "display_", "places_")) for key in dorsal_values({"bump": 0}))


def test_detectors_read_the_finger_s_display_by_dotted_path() -> None:
    from services.sensory_memory.core import Detector, SensoryMemoryCore, SensoryMemoryParams, resolve

    view = {"display": {"red_ring_ur": 1.0, "red_ring_dl": 0.0, "red_disk_dl": 1.0}, "finger": {"x": 0.03, "y": 0.03}}
    assert resolve(view, "display.red_ring_ur") == [1.0] and resolve(view, "finger.x") == [0.03]
    assert sorted(resolve(view, "display.red_*")) == [0.0, 1.0, 1.0]
    detectors = [
        Detector(name="red_ring_ur", source="display.red_ring_ur", op="gt", thresholds=[0.5]),
        Detector(name="red_ring_dl", source="display.red_ring_dl", op="gt", thresholds=[0.5]),
        Detector(name="finger_x", source="finger.x", op="value"),
    ]
    core = SensoryMemoryCore(SensoryMemoryParams(detectors=detectors), 0)
    assert core.features(view) == {"red_ring_ur": 1.0, "red_ring_dl": 0.0, "finger_x": 0.03}
