"""Sensory Memory: declared detectors, the dorsal stream, declarations."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services.runtime.declarations import DeclarationError, build
from services.sensory_memory import Detector, SensoryMemoryCore, SensoryMemoryParams
from tests.support.declared import declared

from .harness import frame, message, schema_errors

SMALL = [{"id": "box", "width": 0.025, "height": 0.05, "distance": 0.3}]


def features(body, detectors=None):
    params = declared("sensory_memory") if detectors is None else SensoryMemoryParams(detectors=detectors)
    return SensoryMemoryCore(params, 0).features(body)


def one(detector: Detector, body) -> float | None:
    return features(body, [detector]).get(detector.name)


# On a first frame the arm is where it started (the initial situation), and nothing to compare with yet.
POSE = {"arm_home": 1.0, "arm_away": 0.0, "arm_still": 0.0}


def test_the_grip_detectors_on_a_quiet_frame():
    assert features(frame()) == {
        "object_seen": 0.0,
        "object_ahead": 0.0,
        "touching": 0.0,
        "wrist_bump": 0.0,
        "beam_broken": 0.0,
        "beam_squeezed": 0.0,
        "fingers_apart": 1.0,
        "stop": 0.0,
        **POSE,
    }


def test_the_grip_detectors_see_the_object_the_touch_the_beam_and_the_stop():
    body = frame(vision=SMALL, stimuli=["stop"], beam=0.025, touch=(0.0, 0.3), ir=(-1.0, 0.1), wrist_force=(0, 0, 40))
    assert features(body) == {
        "object_seen": 1.0,
        "object_width": 0.025,
        "object_ahead": 1.0,
        "touching": 1.0,
        "wrist_bump": 1.0,
        "beam_broken": 1.0,
        "beam_squeezed": 0.0,
        "fingers_apart": 1.0,
        "stop": 1.0,
        **POSE,
    }


def test_gt_and_lt_are_strict():
    gt, lt = Detector("f", "touch.left", "gt", [0.1]), Detector("f", "touch.left", "lt", [0.1])
    assert one(gt, frame(touch=(0.1, 0))) == 0.0 and one(gt, frame(touch=(0.10001, 0))) == 1.0
    assert one(lt, frame(touch=(0.1, 0))) == 0.0 and one(lt, frame(touch=(0.09999, 0))) == 1.0


def test_between_is_half_open_and_a_threshold_may_refer_to_another_source():
    ahead = Detector("f", "ir.*", "between", [0.0, 0.15])
    assert one(ahead, frame(ir=(-1.0, -1.0))) == 0.0
    assert one(ahead, frame(ir=(0.0, -1.0))) == 1.0
    assert one(ahead, frame(ir=(-1.0, 0.1499))) == 1.0
    assert one(ahead, frame(ir=(0.15, 0.2))) == 0.0
    beam = Detector("f", "beam", "between", [0.0, "aperture - 0.003"])
    assert one(beam, frame(aperture=0.03, beam=0.0269)) == 1.0
    assert one(beam, frame(aperture=0.03, beam=0.0271)) == 0.0
    assert one(beam, frame(aperture=0.03, beam=-1.0)) == 0.0


def test_outside_is_the_complement_of_between():
    far = Detector("f", "joints.joint1", "outside", [0.4, 0.8])
    assert [one(far, frame() | {"joints": {"joint1": v}}) for v in (0.3999, 0.4, 0.7999, 0.8)] == [1.0, 0, 0, 1.0]
    assert one(far, frame() | {"joints": {}}) == 0.0  # nothing to read: nothing outside


def test_steady_compares_each_value_with_the_previous_frame():
    core = SensoryMemoryCore(SensoryMemoryParams(detectors=[Detector("still", "joints.*", "steady", [0.002])]), 0)
    poses = [(0.6, 1.6), (0.6, 1.6), (0.6015, 1.599), (0.6015, 1.595), (0.6015, 1.595)]
    got = [core.features(frame() | {"joints": {"joint1": a, "joint2": b}})["still"] for a, b in poses]
    assert got == [0.0, 1.0, 1.0, 0.0, 1.0]  # the first frame has nothing to compare with


def test_initial_and_moved_compare_with_the_first_frame():
    detectors = [Detector("home", "joints.*", "initial", [0.02]), Detector("away", "joints.*", "moved", [0.2])]
    core = SensoryMemoryCore(SensoryMemoryParams(detectors=detectors), 0)
    poses = [(0.6, 1.6), (0.61, 1.59), (0.62, 1.6), (0.81, 1.6), (0.6, 1.3), (0.6, 1.6)]
    got = [core.features(frame() | {"joints": {"joint1": a, "joint2": b}}) for a, b in poses]
    assert [(f["home"], f["away"]) for f in got] == [(1, 0), (1, 0), (0, 0), (0, 1), (0, 1), (1, 0)]
    assert SensoryMemoryCore(SensoryMemoryParams(detectors=detectors), 0).features(frame() | {"joints": {}}) == {
        "home": 0.0, "away": 0.0,
    }  # fmt: skip  # nothing to read: the initial situation is taken from the first frame that has it


def test_present_value_count_and_magnitude():
    assert one(Detector("f", "stimuli:stop", "present"), frame(stimuli=["go", "stop"])) == 1.0
    assert one(Detector("f", "stimuli:stop", "present"), frame(stimuli=["go"])) == 0.0
    assert one(Detector("f", "stimuli:stop", "present"), frame()) == 0.0
    two = [{"id": "a", "width": 0.05, "height": 0.1, "distance": 0.4}, *SMALL]
    assert one(Detector("f", "vision.count", "value"), frame(vision=two)) == 2.0
    assert one(Detector("f", "vision.nearest.width", "value"), frame(vision=two)) == 0.025
    assert one(Detector("f", "vision.nearest.width", "value"), frame(vision=[])) is None
    assert one(Detector("f", "vision.nearest.width", "value"), frame()) is None
    assert one(Detector("f", "wrist_force", "value"), frame(wrist_force=(3.0, 0.0, 4.0))) == 5.0
    assert one(Detector("f", "wrist_force.2", "value"), frame(wrist_force=(3.0, 0.0, 4.0))) == 4.0
    assert one(Detector("f", "touch.*", "value"), frame(touch=(0.2, 0.7))) == 0.7


def test_missing_or_non_finite_readings_count_as_absent():
    body = frame(ir=(math.nan, math.inf))
    assert one(Detector("f", "ir.*", "present"), body) == 0.0
    assert one(Detector("f", "ir.*", "lt", [1.0]), body) == 0.0
    assert one(Detector("f", "joints.joint9", "value"), body) is None


def test_one_features_and_one_dorsal_message_per_frame():
    core = SensoryMemoryCore(declared("sensory_memory"), 0)
    assert core.step(5, {}) == {}
    frames = [message("sensor_frame", frame(), tick=0), message("sensor_frame", frame(vision=SMALL), tick=3, seq=1)]
    out = core.step(5, {"frame": frames})
    assert [f["features"]["object_seen"] for f in out["features"]] == [0.0, 1.0]
    assert [d["frame_tick"] for d in out["dorsal"]] == [0, 3]
    values = out["dorsal"][1]["values"]
    assert set(values) == {
        "joint1", "joint2", "joint3", "aperture", "wrist_force", "wrist_fx", "wrist_fy", "wrist_fz",
        "touch_left", "touch_right", "beam", "ir_upper", "ir_lower", "object_width", "object_height",
        "object_distance",
    }  # fmt: skip
    assert values["wrist_force"] == pytest.approx(3.3) and values["object_distance"] == 0.3
    assert "object_width" not in out["dorsal"][0]["values"]
    for body in out["features"]:
        assert schema_errors("features", body) is None
    for body in out["dorsal"]:
        assert schema_errors("dorsal", body) is None


def test_declarations_build_detectors_and_reject_bad_ones():
    path = Path("scenarios/test.toml")
    table = {"detectors": [{"name": "near", "source": "ir.lower", "op": "between", "thresholds": [0, 0.1]}]}
    params = build(SensoryMemoryParams, table, path, "sensory_memory")
    assert params.detectors == [Detector("near", "ir.lower", "between", [0.0, 0.1])]
    bad = [
        ({"detectors": [{"name": "x", "source": "beam", "op": "between", "thresholds": [0]}]}, "thresholds"),
        ({"detectors": [{"name": "x", "source": "beam", "op": "near"}]}, "op"),
        ({"detectors": [{"name": "x", "source": "beam", "op": "lt", "thresholds": ["aperture * 2"]}]}, "thresholds"),
        ({"detectors": [{"name": "x", "source": "a b", "op": "present"}]}, "source"),
        ({"detectors": [{"name": "x", "source": "beam", "op": "present"}] * 2}, "detectors[1].name"),
    ]
    for table, key in bad:
        with pytest.raises(DeclarationError, match=key.replace("[", r"\[").replace("]", r"\]")):
            build(SensoryMemoryParams, table, path, "sensory_memory")


numbers = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.integers(-5, 5)
objects = st.lists(
    st.fixed_dictionaries({"id": st.text(max_size=3), "width": numbers, "height": numbers, "distance": numbers}),
    max_size=3,
)
frames = st.fixed_dictionaries(
    {
        "joints": st.dictionaries(st.sampled_from(["joint1", "joint2", "joint3"]), numbers),
        "aperture": numbers,
        "wrist_force": st.lists(numbers, min_size=3, max_size=3),
        "touch": st.dictionaries(st.sampled_from(["left", "right"]), numbers),
        "beam": numbers,
        "ir": st.dictionaries(st.sampled_from(["upper", "lower"]), numbers),
    },
    optional={
        "stimuli": st.lists(st.sampled_from(["stop", "go"])),
        "vision": st.fixed_dictionaries({"objects": objects}),
    },
)


@settings(max_examples=60, deadline=None)
@given(st.lists(frames, max_size=4))
def test_any_frames_give_valid_features_and_dorsal_values(bodies):
    core = SensoryMemoryCore(declared("sensory_memory"), 0)
    out = core.step(10, {"frame": [message("sensor_frame", b, tick=i) for i, b in enumerate(bodies)]})
    assert len(out.get("features", [])) == len(bodies) == len(out.get("dorsal", []))
    for body in out.get("features", []):
        assert schema_errors("features", body) is None
        for name, value in body["features"].items():
            assert math.isfinite(value)
            if name != "object_width":
                assert value in (0.0, 1.0)
    for body in out.get("dorsal", []):
        assert schema_errors("dorsal", body) is None
        assert all(math.isfinite(v) for v in body["values"].values())
