"""SimCore (ticks, frames, determinism, state) and the declared sensor imperfections."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from services.runtime.envelope import Message
from services.runtime.schemas import registry
from sim.core import HomePose, SimCore, SimParams
from sim.kinematics import step_keep_distance
from sim.sensors import CHAPTER5_JOINT_NOISE, SensorPipeline, SensorSpec, SensorSuite
from sim.world import ObjectOverrides


def motor(*pairs: tuple[str, float]) -> SimpleNamespace:
    """A message object whose ``.body`` carries motor commands."""
    return SimpleNamespace(body={"commands": [{"motor": m, "value": v} for m, v in pairs]})


def scripted_inputs(core: SimCore, tick: int) -> dict[str, list[Any]]:
    """A deterministic command stream: open at 0, three descend steps, close."""
    g, h = core.world.geometry, core.params.home
    if tick == 0:
        return {"motor": [motor(("gripper", 0.0656))]}
    if tick in (20, 30, 40):
        q = (h.joint1, h.joint2, h.joint3)
        for _ in range(tick // 10 - 1):
            q = step_keep_distance(g, q, -0.04)
        return {"motor": [motor(*zip(("joint1", "joint2", "joint3"), q, strict=True))]}
    if tick == 60:
        return {"motor": [motor(("gripper", 0.0))]}
    return {}


def run(core: SimCore, ticks: int, every_tick: bool = True) -> list[dict[str, list[dict[str, Any]]]]:
    """Step ``core`` through ``ticks`` ticks; collect non-empty outputs."""
    outs = []
    for tick in range(ticks):
        inputs = scripted_inputs(core, tick)
        if not every_tick and not inputs and tick % core.params.sensing_period:
            continue
        out = core.step(tick, inputs)
        if out:
            outs.append(out)
    return outs


def test_home_pose_satisfies_eq1_and_is_behind_object() -> None:
    h = HomePose()
    assert h.joint1 + h.joint2 + h.joint3 == pytest.approx(math.pi, abs=1e-12)
    core = SimCore(SimParams(), seed=0)
    truth = core.step(0, {})["truth"][0]
    tip_z = min(t[2] for t in truth["tips"])
    assert 0.09 < tip_z < 0.15
    assert truth["tips"][0][0] < truth["object"][0] - 0.05


def test_frames_only_on_sensing_ticks() -> None:
    core = SimCore(SimParams(sensing_period=10), seed=0)
    assert set(core.step(0, {})) == {"sensors", "truth"}
    for tick in range(1, 10):
        assert core.step(tick, {}) == {}
    out = core.step(10, {})
    assert set(out) == {"sensors", "truth"}
    assert core.next_output_tick(0) == 10
    assert core.next_output_tick(9) == 10
    assert core.next_output_tick(10) == 20
    assert core.world.time == pytest.approx(0.011)  # 11 ticks of 1 ms simulated


def test_bodies_are_json_like() -> None:
    out = SimCore(SimParams(), seed=0).step(0, {})
    for key in ("sensors", "truth"):
        body = out[key][0]
        assert json.loads(json.dumps(body)) == body
    sensors = out["sensors"][0]
    assert set(sensors) == {"joints", "aperture", "wrist_force", "touch", "beam", "ir", "vision"}
    assert set(sensors["joints"]) == {"joint1", "joint2", "joint3"}


def test_bodies_fit_the_wire_schemas() -> None:
    """sensor_frame and ground_truth, as the shell will validate them."""
    reg = registry()
    params = SimParams(world="grip_none.xml", sensors=SensorSuite(joints=CHAPTER5_JOINT_NOISE))
    out = SimCore(params, seed=0).step(0, {})
    for channel, schema in (("sensors", "sensor_frame"), ("truth", "ground_truth")):
        s = reg[schema]
        message = Message(s.name, s.version, "sim", 0, 0, out[channel][0])
        assert s.errors(message) is None


def test_deterministic_given_seed() -> None:
    params = SimParams(sensors=SensorSuite(joints=CHAPTER5_JOINT_NOISE, wrist_force=SensorSpec(0.05, 3)))
    a = run(SimCore(params, seed=7), 200)
    b = run(SimCore(params, seed=7), 200)
    assert a == b
    c = run(SimCore(params, seed=8), 200)
    assert [o["sensors"] for o in a] != [o["sensors"] for o in c]
    assert [o["truth"] for o in a] == [o["truth"] for o in c]  # noise never touches physics


def test_skipped_ticks_are_simulated() -> None:
    """Calling step only at input and output ticks gives the same frames."""
    a = run(SimCore(SimParams(), seed=0), 120, every_tick=True)
    b = run(SimCore(SimParams(), seed=0), 120, every_tick=False)
    assert a == b
    core = SimCore(SimParams(), seed=0)
    core.step(5, {})
    with pytest.raises(ValueError):
        core.step(5, {})


def test_motor_commands_reach_the_world() -> None:
    core = SimCore(SimParams(), seed=0)
    core.step(0, {"motor": [motor(("gripper", 0.0656))]})
    for tick in range(1, 201):
        out = core.step(tick, {})
    assert out["sensors"][0]["aperture"] == pytest.approx(0.0656, abs=5e-4)
    # a command for a motor this robot lacks is dropped and noted, never a crash of the simulator
    core.step(201, {"motor": [motor(("elbow", 1.0), ("gripper", 0.0))]})
    assert len(core.rejected) == 1 and "elbow" in core.rejected[0]
    for tick in range(202, 401):
        out = core.step(tick, {})
    assert out["sensors"][0]["aperture"] == pytest.approx(core.world.geometry.closed_gap, abs=5e-4)


def test_joint_noise_has_declared_std() -> None:
    std = 0.01
    params = SimParams(sensors=SensorSuite(joints=SensorSpec(noise_std=std)), sensing_period=1)
    noisy, exact = SimCore(params, seed=3), SimCore(SimParams(sensing_period=1), seed=3)
    diffs = []
    for tick in range(400):
        n = noisy.step(tick, {})["sensors"][0]
        e = exact.step(tick, {})["sensors"][0]
        diffs += [n["joints"][j] - e["joints"][j] for j in ("joint1", "joint2", "joint3")]
        assert n["aperture"] == e["aperture"]  # other groups untouched
    assert np.std(diffs) == pytest.approx(std, rel=0.1)
    assert abs(np.mean(diffs)) < 3 * std / math.sqrt(len(diffs))


def test_delay_replays_old_readings() -> None:
    params = SimParams(sensors=SensorSuite(joints=SensorSpec(delay_ticks=5)), sensing_period=1)
    delayed, exact = SimCore(params, seed=0), SimCore(SimParams(sensing_period=1), seed=0)
    got, ref = [], []
    for tick in range(80):
        inputs = scripted_inputs(delayed, tick)
        got.append(delayed.step(tick, inputs)["sensors"][0])
        ref.append(exact.step(tick, inputs)["sensors"][0])
    for t in range(5, 80):
        assert got[t]["joints"] == ref[t - 5]["joints"]
        assert got[t]["aperture"] == ref[t]["aperture"]
    assert got[2]["joints"] == ref[0]["joints"]  # before the latency elapsed: first reading


def test_noise_keeps_range_sentinels_and_signs() -> None:
    suite = SensorSuite(ir=SensorSpec(noise_std=0.5), touch=SensorSpec(noise_std=0.5))
    pipe = SensorPipeline(suite, np.random.default_rng(0))
    reading = {
        "joints": {"joint1": 0.1, "joint2": 0.2, "joint3": 0.3},
        "aperture": 0.01,
        "wrist_force": [0.0, 0.0, 1.0],
        "touch": {"left": 0.0, "right": 0.0},
        "beam": 0.02,
        "ir": {"upper": -1.0, "lower": 0.1},
        "vision": {"objects": [{"id": "object", "width": 0.025, "height": 0.05, "distance": 0.08}]},
    }
    for _ in range(50):
        pipe.observe(reading)
        frame = pipe.emit()
        assert frame["ir"]["upper"] == -1.0
        assert frame["ir"]["lower"] >= 0.0
        assert min(frame["touch"].values()) >= 0.0
        assert frame["joints"] == reading["joints"]


def test_params_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="noise_std"):
        SensorSpec(noise_std=-1.0).check()
    with pytest.raises(ValueError, match="joints.delay_ticks"):
        SensorSuite(joints=SensorSpec(delay_ticks=-1)).check()
    with pytest.raises(KeyError):
        SensorSuite().spec("sonar")
    with pytest.raises(ValueError, match="sensing_period"):
        SimCore(SimParams(sensing_period=0))
    with pytest.raises(ValueError, match="world"):
        SimCore(SimParams(world="nowhere.xml"))
    with pytest.raises(ValueError, match="width"):
        SimCore(SimParams(objects=ObjectOverrides(width=-0.01)))
    assert CHAPTER5_JOINT_NOISE.noise_std == pytest.approx(math.radians(0.1))


def test_geometry_published_for_sms() -> None:
    geo = SimCore(SimParams(), seed=0).geometry
    assert json.loads(json.dumps(geo)) == geo
    assert geo["arm1L"] == pytest.approx(0.155) and geo["arm2L"] == pytest.approx(0.135)
    assert geo["max_aperture"] == pytest.approx(0.0656)


def test_the_experimenter_shows_a_stimulus_in_the_frames_of_its_window() -> None:
    from sim.experimenter import Stimulus

    core = SimCore(SimParams(stimuli=[Stimulus("stop", start=30, duration=20)]), seed=0)
    shown = {t: core.step(t, {}).get("sensors", [{}])[0].get("stimuli") for t in range(0, 80)}
    assert [t for t, s in shown.items() if s] == [30, 40]
    assert shown[30] == ["stop"]


def test_the_experimenter_puts_the_object_back_after_a_held_grip() -> None:
    from sim.experimenter import TrialProtocol, Trials

    protocol = TrialProtocol(Trials(enabled=True, hold_ticks=30))
    held = {"object_lifted": True, "object_held": True}
    assert [protocol.observe_ticks(held, 10) for _ in range(3)] == [False, False, True]
    protocol.next_trial()
    assert protocol.completed == 1 and not protocol.observe_ticks({"object_lifted": False}, 10)
    core = SimCore(SimParams(), seed=0)
    start = core.world.truth()["object"]
    core.world.data.qpos[core.world.model.jnt_qposadr[core.world.model.body_jntadr[core.world._object_id]]] += 0.05
    core.world.replace_object()
    assert core.world.truth()["object"] == start
