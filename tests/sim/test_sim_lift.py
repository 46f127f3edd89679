"""Chapter 5's lift world: velocity-driven arm, object mass, the lift experimenter."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from services.runtime.declarations import DeclarationError, build
from services.runtime.envelope import Message
from services.runtime.schemas import registry
from services.sms.kinematics import Arm, move
from sim.core import SimCore, SimParams
from sim.experimenter import LiftProtocol, LiftTrials, Stimulus, Trials
from sim.kinematics import ik_hand_down
from sim.sensors import CHAPTER5_JOINT_NOISE, SensorSuite
from sim.world import ARM_BODIES, ARM_JOINTS, WORLDS_DIR, ArmDrive, GripWorld, ObjectOverrides, build_model

GRIP = WORLDS_DIR / "grip.xml"
VELOCITY = ArmDrive(drive="velocity", gravity_compensation=True)
START = (0.26, 0.028)  # fingertips around the default box: the grip centre at its centre height
LIFT = LiftTrials(enabled=True, masses=[0.1, 0.2, 0.3], stops=[100, 150], stop_duration=30, tail=60, first=20)


def start_pose(world: GripWorld, aperture: float = 0.04) -> dict[str, float]:
    """The lift's start pose, as ``GripWorld.reset`` takes it."""
    q = ik_hand_down(world.geometry, *START)
    return {"joint1": q[0], "joint2": q[1], "joint3": q[2], "gripper": aperture}


def tips_z(world: GripWorld) -> float:
    """Height of the fingertips' midpoint, m."""
    return float(np.mean([tip[2] for tip in world.truth()["tips"]]))


def grip_and_lift(world: GripWorld, grip_ticks: int = 300, lift_frames: int = 40) -> tuple[dict[str, Any], float]:
    """Close on the object, then the same commanded lift whatever it weighs; (truth, rise of the tips).

    The lift is the SMS's: 0.008 rad "lift" moves every 10 ticks, each sent as the speed
    (rad/s) that covers the step in those 10 ms, from the commanded pose (not the sensed one).
    """
    world.reset(start_pose(world))
    world.apply([{"motor": "gripper", "value": 0.0}])
    for _ in range(grip_ticks):
        world.step()
    g = world.geometry
    arm, pose = Arm(g.arm1L, g.arm2L), tuple(world.joint_angles().values())
    z0 = tips_z(world)
    for _ in range(lift_frames):
        nxt = move(arm, pose, "lift", (0.0, 0.0, 0.0), 0.008)
        world.apply([{"motor": j, "value": (b - a) / 0.01} for j, a, b in zip(ARM_JOINTS, pose, nxt, strict=True)])
        pose = nxt
        for _ in range(10):
            world.step()
    return world.truth(), tips_z(world) - z0


def run(core: SimCore, ticks: int) -> list[tuple[int, dict[str, Any], dict[str, Any]]]:
    """(tick, sensor frame, truth) of every sensing tick, no commands."""
    return run_from(core, 0, ticks)


def run_from(core: SimCore, first: int, end: int) -> list[tuple[int, dict[str, Any], dict[str, Any]]]:
    """(tick, sensor frame, truth) of every sensing tick in [first, end), no commands."""
    out = []
    for tick in range(first, end):
        step = core.step(tick, {})
        if step:
            out.append((tick, step["sensors"][0], step["truth"][0]))
    return out


# ---------------------------------------------------------------- the drive


def test_the_velocity_drive_and_gravity_compensation_are_built_into_the_model() -> None:
    m = build_model(GRIP, None, VELOCITY)
    for i, (joint, kv) in enumerate(zip(ARM_JOINTS, VELOCITY.velocity_gains, strict=True)):
        assert m.actuator(i).name == joint
        assert m.actuator_gainprm[i, 0] == kv and list(m.actuator_biasprm[i, :3]) == [0.0, 0.0, -kv]
        assert list(m.actuator_ctrlrange[i]) == [-5.0, 5.0]
    assert [list(r) for r in m.actuator_forcerange] == [[-12, 12], [-8, 8], [-4, 4], [-6, 6]]  # the file's
    stock = build_model(GRIP)
    assert list(m.actuator_gainprm[3]) == list(stock.actuator_gainprm[3])  # the gripper stays a position servo
    compensated = {m.body(b).name for b in range(m.nbody) if m.body_gravcomp[b] == 1.0}
    assert compensated == set(ARM_BODIES)  # never the base, never the object
    assert not stock.body_gravcomp.any()


def test_the_default_drive_builds_the_stock_model_to_the_byte() -> None:
    def saved(model: mujoco.MjModel) -> bytes:
        buffer = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
        mujoco.mj_saveModel(model, None, buffer)
        return buffer.tobytes()

    assert saved(build_model(GRIP, None, ArmDrive())) == saved(build_model(GRIP))
    assert saved(build_model(GRIP, ObjectOverrides(), ArmDrive())) == saved(build_model(GRIP))


def test_a_velocity_command_turns_the_unloaded_joint_at_about_that_speed() -> None:
    """Speed kv/(kv + joint damping) of the command: 98 % (joint1), 98 % (joint2), 95 % (joint3)."""
    world = GripWorld(GRIP, ObjectOverrides(absent=True), VELOCITY)
    q = ik_hand_down(world.geometry, 0.22, 0.08)
    for joint in ARM_JOINTS:
        world.reset({"joint1": q[0], "joint2": q[1], "joint3": q[2]})
        world.apply([{"motor": joint, "value": 0.3}])
        for _ in range(100):  # spin up
            world.step()
        before = world.joint_angles()[joint]
        for _ in range(200):
            world.step()
        assert (world.joint_angles()[joint] - before) / 0.2 == pytest.approx(0.3, rel=0.06), joint


def test_with_gravity_compensated_the_arm_holds_still_at_zero_speed() -> None:
    world = GripWorld(GRIP, ObjectOverrides(absent=True), VELOCITY)
    q = ik_hand_down(world.geometry, 0.22, 0.08)
    world.reset({"joint1": q[0], "joint2": q[1], "joint3": q[2]})
    assert [world.data.ctrl[i] for i in range(3)] == [0.0, 0.0, 0.0]  # reset: speeds, not angles
    before = world.joint_angles()
    for _ in range(500):
        world.step()
    after = world.joint_angles()
    assert all(abs(after[j] - before[j]) < 1e-9 for j in ARM_JOINTS)


# ----------------------------------------------------------------- the load


def test_a_heavier_object_is_lifted_less_far_by_the_same_commands() -> None:
    """The physical fact chapter 5 rests on: a velocity servo's speed droops under load.

    The same 40 lift commands (54 mm of fingertip rise if they were followed exactly) lift
    the held box about 47 mm at 0.1 kg, 42 mm at 0.2 kg and 37 mm at 0.3 kg.
    """
    rise = {}
    for mass in (0.1, 0.2, 0.3):
        truth, rise[mass] = grip_and_lift(GripWorld(GRIP, ObjectOverrides(mass=mass), VELOCITY))
        assert truth["object_held"] and truth["object_lifted"], mass
        assert truth["object_rise"] == pytest.approx(rise[mass], abs=0.001), mass  # it rose with the hand
    assert rise[0.1] > rise[0.2] > rise[0.3] > 0.02
    assert rise[0.1] - rise[0.2] > 0.003 and rise[0.2] - rise[0.3] > 0.003  # millimetres, not noise


def test_a_mass_set_at_run_time_gives_the_physics_of_a_world_compiled_with_it() -> None:
    compiled = GripWorld(GRIP, ObjectOverrides(mass=0.3), VELOCITY)
    changed = GripWorld(GRIP, None, VELOCITY)
    assert changed.object_mass() == pytest.approx(0.07)
    changed.set_object_mass(0.3)
    assert changed.object_mass() == 0.3
    assert np.allclose(changed.model.body_inertia[-1], compiled.model.body_inertia[-1], rtol=1e-12, atol=0)
    a = grip_and_lift(compiled, grip_ticks=200, lift_frames=10)
    b = grip_and_lift(changed, grip_ticks=200, lift_frames=10)
    assert a == b
    with pytest.raises(ValueError, match="mass"):
        changed.set_object_mass(0.0)
    with pytest.raises(KeyError, match="object"):
        GripWorld(GRIP, ObjectOverrides(absent=True)).set_object_mass(0.1)


# ------------------------------------------------------------ the experimenter


def test_the_lift_schedule_starts_trials_shows_stop_and_cycles_masses() -> None:
    assert [LIFT.trial_start(k) for k in range(4)] == [20, 180, 390, 550]  # T_k+1 = T_k + stops[k] + tail
    protocol = LiftProtocol(LIFT)
    starts = [t for t in range(600) if protocol.begin(t)]
    assert starts == [20, 180, 390, 550] and protocol.index == 3 and protocol.mass == 0.1
    frames = run(SimCore(SimParams(arm=VELOCITY, lift=LIFT), seed=0), 600)
    by_tick = {tick: (frame, truth) for tick, frame, truth in frames}
    assert by_tick[10][1]["trial"] == -1 and by_tick[10][1]["trial_start"] == -1  # before the first trial
    assert by_tick[10][1]["object_mass"] == pytest.approx(0.07)  # the file's until the first trial sets its own
    for k, (start, stop) in enumerate([(20, 120), (180, 330), (390, 490), (550, 650)]):
        ticks = [t for t in by_tick if start <= t < LIFT.trial_start(k + 1)]
        for t in ticks:
            frame, truth = by_tick[t]
            assert (truth["trial"], truth["trial_start"]) == (k, start), t
            assert truth["object_mass"] == [0.1, 0.2, 0.3][k % 3], t
            stop_shown = stop <= t < stop + 30
            assert truth["stop_shown"] is stop_shown and (frame.get("stimuli") == ["stop"]) is stop_shown, t
            assert ("feedback" in frame) is (t >= stop), t  # from the stop until the trial ends


def test_the_feedback_is_the_exact_fingertip_midpoint() -> None:
    core = SimCore(SimParams(arm=VELOCITY, lift=LIFT, sensors=SensorSuite(joints=CHAPTER5_JOINT_NOISE)), seed=3)
    shown = 0
    for tick in range(400):
        command = {"body": {"commands": [{"motor": "joint3", "value": -0.2}]}}
        out = core.step(tick, {"motor": [command]} if tick % 10 == 5 else {})
        if out and "feedback" in out["sensors"][0]:
            x, _, z = out["truth"][0]["tips_mid"]
            assert out["sensors"][0]["feedback"] == {"hand_x": x, "hand_z": z}
            shown += 1
    assert shown > 10


def test_a_trial_start_puts_the_arm_and_the_object_back_at_rest() -> None:
    core = SimCore(SimParams(arm=VELOCITY, lift=LIFT), seed=0)
    first = run(core, 30)[-1][2]  # tick 20: trial 0 has just started (one step after the reset)
    assert first["tips_mid"][0] == pytest.approx(START[0], abs=1e-4)
    assert first["tips_mid"][2] == pytest.approx(START[1], abs=1e-4)
    assert first["aperture"] == pytest.approx(0.04, abs=1e-4)
    world = core.world
    world.apply([{"motor": "joint1", "value": 0.5}, {"motor": "gripper", "value": 0.0}])  # the agent moves away
    world.data.qpos[world.model.jnt_qposadr[world.model.body_jntadr[world._object_id]]] += 0.03  # and shoves it
    moved = run_from(core, 30, 180)[-1][2]
    assert math.dist(moved["tips_mid"], first["tips_mid"]) > 0.01 and moved["object"][0] > first["object"][0] + 0.02
    restarted = core.step(180, {})["truth"][0]
    assert restarted["trial"] == 1
    assert restarted["tips_mid"] == pytest.approx(first["tips_mid"], abs=1e-6)
    assert restarted["object"] == pytest.approx(first["object"], abs=1e-6)
    assert restarted["base"] == pytest.approx([0.0, 0.0, 0.0], abs=1e-6)
    assert list(world.data.ctrl[:3]) == [0.0, 0.0, 0.0]  # the experimenter's reset stops the motors
    assert world.data.ctrl[3] == pytest.approx(0.04)
    assert np.abs(world.data.qvel).max() < 0.05  # at rest but for one step of settling


def test_the_lift_starts_at_its_pose_and_keeps_declared_stimuli() -> None:
    lift = LiftTrials(enabled=True, masses=[0.2], stops=[200], first=50)
    core = SimCore(SimParams(arm=VELOCITY, lift=lift, stimuli=[Stimulus("go", start=0, duration=20)]), seed=0)
    frames = run(core, 300)
    tick0 = frames[0][2]
    assert tick0["tips_mid"][0] == pytest.approx(START[0], abs=1e-4)  # home at tick 0 is the start pose
    assert frames[0][1]["stimuli"] == ["go"] and frames[1][1]["stimuli"] == ["go"] and "stimuli" not in frames[2][1]
    assert next(t for t, f, _ in frames if f.get("stimuli") == ["stop"]) == 250


def test_lift_frames_and_truth_fit_the_wire_schemas() -> None:
    core = SimCore(SimParams(arm=VELOCITY, lift=LIFT, sensors=SensorSuite(joints=CHAPTER5_JOINT_NOISE)), seed=0)
    frames = run(core, 200)
    assert any("feedback" in f for _, f, _ in frames)
    reg = registry()
    for tick, frame, truth in frames:
        for schema, body in (("sensor_frame", frame), ("ground_truth", truth)):
            s = reg[schema]
            assert s.errors(Message(s.name, s.version, "sim", tick, tick, body)) is None, (tick, schema)


def test_joint_noise_of_a_tenth_of_a_degree_is_applied_in_the_lift() -> None:
    core = SimCore(SimParams(arm=VELOCITY, lift=LIFT, sensors=SensorSuite(joints=CHAPTER5_JOINT_NOISE)), seed=1)
    errors = [frame["joints"][j] - truth["joints"][j] for _, frame, truth in run(core, 2000) for j in ARM_JOINTS]
    assert float(np.std(errors)) == pytest.approx(math.radians(0.1), rel=0.15)
    assert abs(float(np.mean(errors))) < 0.0005


def test_the_truth_always_has_the_exact_joints_and_the_tips_midpoint() -> None:
    truth = SimCore(SimParams(), seed=0).step(0, {})["truth"][0]
    assert set(truth["joints"]) == set(ARM_JOINTS)
    assert truth["tips_mid"] == pytest.approx(np.mean(truth["tips"], axis=0).tolist())
    assert "trial_start" not in truth and "object_mass" not in truth and truth["trial"] == 0


# ------------------------------------------------------------ the declarations


@pytest.mark.parametrize(
    ("params", "field"),
    [
        (SimParams(arm=ArmDrive(drive="torque")), "arm.drive"),
        (SimParams(arm=ArmDrive(velocity_gains=(5.0, 0.0, 2.0))), "arm.velocity_gains"),
        (SimParams(arm=ArmDrive(velocity_gains=(5.0, 4.0))), "arm.velocity_gains"),  # type: ignore[arg-type]
        (SimParams(objects=ObjectOverrides(mass=-0.1)), "mass"),
        (SimParams(lift=LiftTrials(enabled=True, stops=[100])), "lift.masses"),
        (SimParams(lift=LiftTrials(enabled=True, masses=[0.2])), "lift.stops"),
        (SimParams(lift=LiftTrials(masses=[0.2, math.nan])), "lift.masses"),
        (SimParams(lift=LiftTrials(stops=[-1])), "lift.stops"),
        (SimParams(lift=LiftTrials(stop_duration=0)), "lift.stop_duration"),
        (SimParams(lift=LiftTrials(stop_duration=300, tail=200)), "lift.tail"),
        (SimParams(lift=LiftTrials(first=-5)), "lift.first"),
        (SimParams(lift=LiftTrials(aperture=-0.01)), "lift.aperture"),
        (SimParams(lift=LiftTrials(start=(0.26, math.inf))), "lift.start"),
        (SimParams(lift=LIFT, trials=Trials(enabled=True)), "lift.enabled"),
        (SimParams(lift=LIFT, objects=ObjectOverrides(absent=True)), "lift.enabled"),
    ],
)
def test_bad_lift_parameters_are_rejected_naming_the_field(params: SimParams, field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field}: expected"):
        params.check()


def test_a_lift_out_of_reach_or_in_a_world_without_object_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"^lift.start: expected fingertips the arm can reach"):
        SimCore(SimParams(lift=LiftTrials(enabled=True, start=(0.9, 0.03), masses=[0.2], stops=[10])))
    with pytest.raises(ValueError, match=r"^lift.enabled: expected a world with an object"):
        SimCore(SimParams(world="grip_none.xml", lift=LIFT))


def test_the_lift_world_is_declared_as_tables() -> None:
    table = {
        "arm": {"drive": "velocity", "velocity_gains": [5.0, 4.0, 2.0], "gravity_compensation": True},
        "objects": {"mass": 0.2},
        "lift": {"enabled": True, "start": [0.26, 0.028], "masses": [0.1, 0.2, 0.3], "stops": [700, 800]},
    }
    params = build(SimParams, table, Path("scenario.toml"), "sim")
    assert params.arm == VELOCITY and params.objects.mass == 0.2
    assert params.lift.masses == [0.1, 0.2, 0.3] and params.lift.start == START
    with pytest.raises(DeclarationError, match=r"sim.arm.drive: expected one of position, velocity"):
        build(SimParams, {"arm": {"drive": "speed"}}, Path("scenario.toml"), "sim")
