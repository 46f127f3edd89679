"""The lift experiment's schedules and statements, without running the mind."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from lida.experiments import lift, lift_causes


@pytest.mark.parametrize("rate", [0.1, 0.3, 0.5, 0.7, 0.9])
def test_a_sequence_switches_its_mass_at_the_declared_rate(rate):
    masses = lift.switching_masses(rate, 30, np.random.default_rng(4))
    switches = sum(a != b for a, b in zip(masses, masses[1:], strict=False))
    assert switches == round(rate * 29) and set(masses) <= {lift.LIGHT, lift.HEAVY}


def test_the_experimenter_aims_each_stop_at_a_duration_and_never_before_the_trial():
    assert lift.stop_after(65) - lift.stop_after(64) == lift.UNIT
    assert lift.stop_after(6) == 0  # a stop takes longer than six units to go the conscious way


def test_the_conditions_cover_both_figures_and_the_two_beyond_them():
    size = lift.Size(blocks=2, durations=[6, 30, 65], repetitions=3, building=5, rates=(0.9, 0.1), causes=0)
    runs = lift.conditions(size, seed=1)
    names = [c.name for c in runs]
    assert names[:2] == ["fig19_block00", "fig19_block01"] and names[-2:] == ["fig20_kalman", "fig20_none"]
    sequences = [c for c in runs if c.name.startswith("fig20_rate")]
    assert len(sequences) == 6 and all(c.base == "lift" for c in runs)
    one = sequences[0].overlay
    assert one["sms"]["estimation"]["kind"] == "memory" and one["sim"]["lift"]["masses"][-1] == lift.HEAVY
    assert len(one["sim"]["lift"]["masses"]) == len(one["sim"]["lift"]["stops"]) == 6
    assert runs[0].overlay["sms"]["estimation"]["kind"] == "kalman"  # Fig. 19: no memory of errors
    assert runs[0].overlay["sim"]["lift"]["masses"] == [lift.BELIEVED]


def test_a_statement_that_does_not_hold_says_so():
    units = list(range(6, 66))
    f19 = {"mean_error_mm": -0.2, "share_overestimated": 0.3, "peak_units": 50, "peak_mm": 0.1, "last_mm": 0.1,
           "shape": lift.early_peak(units, [0.1] * len(units))}
    rows = lift.statements(f19, {})
    assert [r["holds"] for r in rows] == [False, False]
    assert "NO" in lift.table({"statements": rows})


def test_the_band_is_the_mean_s_95_percent_interval():
    mean, half, n = lift.mean_band([1.0, 2.0, 3.0, 4.0])
    assert (mean, n) == (2.5, 4) and half == pytest.approx(1.96 * np.std([1, 2, 3, 4], ddof=1) / 2)
    assert lift.mean_band([])[2] == 0


UNITS = list(range(6, 66))


def test_the_shape_check_takes_a_rise_to_an_early_peak_then_a_decline():
    hump = [1.0 + 2.0 * math.exp(-((u - 23) / 8) ** 2) - 0.01 * u for u in UNITS]
    shape = lift.early_peak(UNITS, hump)
    assert shape["holds"] and 20 <= shape["peak_units"] <= 26 and shape["chapter_peak_units"] == 23


@pytest.mark.parametrize(
    ("name", "curve"),
    [
        ("rising", [0.5 + 0.02 * u for u in UNITS]),
        ("flat", [1.0 + 0.02 * math.sin(u) for u in UNITS]),
        ("starts high and falls", [3.0 - 0.03 * u for u in UNITS]),  # no rise to the peak
        ("late peak", [1.0 + 2.0 * math.exp(-((u - 50) / 6) ** 2) for u in UNITS]),
        ("peak with no decline", [1.0 + min(u, 23) * 0.05 for u in UNITS]),
    ],
)
def test_the_shape_check_rejects_curves_without_the_chapters_shape(name, curve):
    assert not lift.early_peak(UNITS, curve)["holds"], name


def _message(key: str, tick: int, body: dict):
    return SimpleNamespace(key=f"lida/a1/{key}", tick=tick, body=body)


def test_the_stop_s_way_is_timed_stage_by_stage():
    stop = {"id": "stop", "activation": 1.0}
    messages = [
        _message("sim/truth", 100, {"stop_shown": False}),
        _message("sim/truth", 110, {"stop_shown": True}),
        _message("perception/percept", 111, {"nodes": [stop]}),  # before sensory memory: not yet its stage
        _message("sensory_memory/features", 111, {"features": {"stop": 1.0}}),
        _message("perception/percept", 150, {"nodes": [stop]}),
        _message("workspace/situation", 151, {"nodes": [stop]}),
        _message("global_workspace/broadcast", 300, {"coalition": {"nodes": [{"id": "object"}]}}),
        _message("global_workspace/broadcast", 400, {"coalition": {"nodes": [stop]}}),
        _message("procedural/behavior", 480, {"action": "stop"}),
        _message("sms/motor", 482, {"module": "stop"}),
        _message("sim/truth", 600, {"stop_shown": True}),  # still shown: no new stop
        _message("sim/truth", 700, {"stop_shown": False}),
        _message("sim/truth", 800, {"stop_shown": True}),  # a stop whose way never finished
        _message("sensory_memory/features", 801, {"features": {"stop": 1.0}}),
    ]
    paths = lift.stop_paths(messages)
    assert paths == [{"shown": 110, "sensory_memory": 111, "perception": 150, "workspace": 151,
                      "global_workspace": 400, "procedural": 480, "sms": 482}]
    latency = lift.stop_latency(paths)
    assert latency["mean"] == 372 and latency["stages"]["global_workspace"] == 249 and latency["stops"] == 1


def test_each_cause_of_the_overestimation_gives_the_model_one_part_of_the_world_s_arm():
    size = lift.Size(blocks=1, durations=[30], repetitions=1, building=2, rates=(0.5,), causes=4)
    causes = {c.name: c for c in lift.conditions(size) if c.name.startswith("cause_")}
    assert sorted(causes) == sorted(f"cause_{c}" for c in lift_causes.CAUSES)
    servos = {name: c.overlay["sms"]["estimation"]["servos"] for name, c in causes.items()}
    assert servos["cause_chapter"] == {} and set(servos["cause_all"]) == {"inertia", "damping", "tilt"}
    assert servos["cause_tilt"] == {"tilt": True}
    world = lift_causes.world_servos()  # the world's own arm: armature 0.005 kg m^2 and damping 0.1 in arm.xml
    assert servos["cause_acceleration"]["inertia"] == world["inertia"] and world["damping"] == [0.1, 0.1, 0.1]
    assert all(i > 0.005 for i in world["inertia"]) and world["inertia"][0] > world["inertia"][2]
    for c in causes.values():
        assert c.overlay["sms"]["estimation"]["kind"] == "kalman"
        assert c.overlay["sim"]["lift"]["masses"] == [lift.BELIEVED]
        assert len(c.overlay["sim"]["lift"]["stops"]) == 4


def test_a_cause_s_share_is_the_part_of_the_chapter_model_s_error_it_removes():
    def run(name, errors):
        return SimpleNamespace(condition=SimpleNamespace(name=name), recording=errors)

    def read(errors):
        return [SimpleNamespace(errors={u: e for u in range(6, 66)}, stop_error=e) for e in errors]

    out = lift_causes.analyse([run("cause_chapter", [0.002]), run("cause_tilt", [0.0015])], read, 65)
    assert out["chapter"]["mean_mm"] == 2.0 and out["tilt"]["share"] == 0.25
    assert "removes 25%" in "\n".join(lift_causes.lines(out))


def test_with_the_author_s_unit_the_sms_steps_every_32_ticks_and_the_stops_are_aimed_by_it():
    size = lift.Size(blocks=1, durations=[6, 65], repetitions=1, building=2, rates=(0.5,), causes=1, unit=32)
    runs = lift.conditions(size)
    assert all(c.overlay["sms"]["period"] == 32 for c in runs)
    assert all("period" not in c.overlay["sms"] for c in lift.conditions(lift.Size(1, [6], 1, 2, (0.5,), 1)))
    assert lift.stop_after(65, 32) - lift.stop_after(64, 32) == 32
    assert lift.stop_after(6, 32) > 0  # with this unit a stop said after the start can still be aimed at 6 units
