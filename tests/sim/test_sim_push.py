"""The push world of chapter 6: the wheeled robot, its sensors, its five commands, the trials."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import pytest

from services.runtime.envelope import Message
from services.runtime.schemas import registry
from sim.core import SimCore, SimParams
from sim.experimenter import PushTrials
from sim.push_world import COMMANDS, DISTANCE_SENSORS, AdvanceSensor, PushWorld, StuckSensor
from sim.sensors import SensorSpec, SensorSuite
from sim.world import WORLDS_DIR

PUSH = SimParams(robot="wheeled", world="push.xml")
STEP = 50  # ticks per agent step (chapter 6: 50 time units)
START = (-0.45, 0.0, 0.0)  # the robot's initial pose in push.xml
FRONT = START[0] + 0.045  # x of its front plane, where the front sensors measure from
HALF_BOX = 0.04


def motor(left: float, right: float) -> SimpleNamespace:
    """A motor message setting both wheel speeds."""
    return SimpleNamespace(body={"commands": [{"motor": "left_wheel", "value": left},
                                              {"motor": "right_wheel", "value": right}]})


def drive(world: PushWorld, speeds: tuple[float, float], ticks: int) -> None:
    """Hold the wheel speeds for ``ticks`` physics steps."""
    world.apply([{"motor": "left_wheel", "value": speeds[0]}, {"motor": "right_wheel", "value": speeds[1]}])
    for _ in range(ticks):
        world.step()


def step_change(world: PushWorld, speeds: tuple[float, float]) -> tuple[float, float]:
    """Displacement (mm) and heading change (degrees) over one 50-tick step of ``speeds``."""
    x0, y0, yaw0 = world.pose()
    drive(world, speeds, STEP)
    x, y, yaw = world.pose()
    return 1000 * math.hypot(x - x0, y - y0), math.degrees(math.remainder(yaw - yaw0, math.tau))


@pytest.fixture
def world() -> PushWorld:
    return PushWorld(WORLDS_DIR / "push.xml")


def test_model_builds_and_the_robot_stands_still(world: PushWorld) -> None:
    assert world.model.opt.timestep == 0.001
    assert set(world.motors) == {"left_wheel", "right_wheel"}
    g = world.geometry
    assert (g.body_radius, g.body_height, g.sensor_range) == pytest.approx((0.045, 0.08, 0.3))
    assert world.pose() == pytest.approx(START, abs=1e-9)
    boxes = world.box_positions()
    drive(world, (0.0, 0.0), 1000)
    x, y, yaw = world.pose()
    assert math.hypot(x - START[0], y - START[1]) < 1e-4
    assert abs(math.degrees(yaw)) < 0.01
    assert abs(world.box_positions() - boxes).max() < 1e-4  # the boxes do not move by themselves


# (command, measured quantity, its range over a step in a run of the same command)
EXPECTED = {
    "forward": ("advance", 8.0, 12.0),  # mm, about 1 cm
    "left13": ("turn", 11.0, 15.0),
    "right13": ("turn", -15.0, -11.0),
    "left22": ("turn", 19.0, 25.0),
    "right22": ("turn", -25.0, -19.0),
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_the_five_commands_over_one_step(world: PushWorld, command: str) -> None:
    """Each command's step in a run of it; from rest the first step does less, the same way."""
    speeds = COMMANDS[command]
    drive(world, (0.0, 0.0), 100)
    first = step_change(world, speeds)
    moved, turned = step_change(world, speeds)
    kind, lo, hi = EXPECTED[command]
    if kind == "advance":
        assert lo <= moved <= hi and abs(turned) < 0.5
        assert 0.5 * moved < first[0] < moved
    else:
        assert lo <= turned <= hi and moved < 1.0  # in place: the centre stays within a millimetre
        assert 0.4 * abs(turned) < abs(first[1]) < abs(turned)
        assert math.copysign(1, first[1]) == math.copysign(1, turned)


@pytest.mark.parametrize(("gap", "near"), [(0.1, True), (0.2, False)])
def test_a_front_box_reads_near_or_far(world: PushWorld, gap: float, near: bool) -> None:
    world.place_box(0, FRONT + gap + HALF_BOX, 0.0)
    distance = world.sensors()["distance"]
    assert set(distance) == set(DISTANCE_SENSORS)
    for name in ("front_left", "front_center_left", "front_center_right", "front_right"):
        assert distance[name] == pytest.approx(gap, abs=0.002)
        assert (0.0 <= distance[name] < 0.15) if near else (0.15 <= distance[name] < 0.25)
    for name in ("left_front", "left_back", "right_front", "right_back"):
        assert distance[name] == -1.0


def test_nothing_beyond_range_and_the_sides_see(world: PushWorld) -> None:
    world.place_box(0, FRONT + 0.32 + HALF_BOX, 0.0)
    assert all(v == -1.0 for v in world.sensors()["distance"].values())
    world.place_box(1, START[0], 0.045 + 0.1 + HALF_BOX)  # beside it, on the left
    distance = world.sensors()["distance"]
    assert distance["left_front"] == pytest.approx(0.1, abs=0.002)
    assert distance["left_back"] == pytest.approx(0.1, abs=0.002)
    assert distance["right_front"] == distance["right_back"] == -1.0


def test_driving_into_a_box_bumps_and_pushes_it(world: PushWorld) -> None:
    world.place_box(0, FRONT + 0.03 + HALF_BOX, 0.0)
    before = world.box_positions()[0].copy()
    bumps = []
    for _ in range(40):  # 0.4 s forward, a frame every 10 ticks
        drive(world, COMMANDS["forward"], 10)
        bumps.append(world.sensors()["bump"])
    assert bumps[0] == 0 and bumps[-1] == 1
    after = world.box_positions()[0]
    assert after[0] - before[0] > 0.02  # pushed ahead
    assert abs(after[1] - before[1]) < 0.01


def test_driving_into_a_wall_is_stuck_on_the_second_frame() -> None:
    core = SimCore(PUSH, seed=0)
    core.world.place_robot(-0.52, 0.0, math.pi)  # facing the west wall, bumper 29 mm from it
    frames = []
    for tick in range(600):
        out = core.step(tick, {"motor": [motor(*COMMANDS["forward"])]} if tick == 0 else {})
        if out:
            frames.append(out["sensors"][0])
    stuck = [f["stuck"] for f in frames]
    advance = [f["advance"] for f in frames]
    bumped = next(i for i, f in enumerate(frames) if f["bump"])
    assert advance[0] == 0.0 and all(a > 0.0005 for a in advance[3:bumped])  # going forward, measured
    assert all(abs(a) < 0.001 for a in advance[bumped + 1 :])  # pressing on the wall: commanded, not moving
    # Frames 1-2 still read stuck: from rest the robot moves under 1 mm in its first 10 ms.
    assert stuck[0] == 0 and bumped > 5 and not any(stuck[3 : bumped + 1])  # moving until it reaches the wall
    assert all(stuck[bumped + 1 :])  # against the wall: stuck from the second frame on
    assert all(f["bump"] for f in frames[bumped:])


def test_stuck_sensor_tolerances() -> None:
    s = StuckSensor()
    assert s.read((0.0, 0.0, 0.0)) == 0  # nothing to compare with yet
    assert s.read((0.0009, 0.0, math.radians(0.4))) == 1
    assert s.read((0.0009, 0.0011, math.radians(0.4))) == 0
    assert s.read((0.0009, 0.0011, math.radians(1.0))) == 0
    assert s.read((0.0009, 0.0011, math.radians(1.0) - math.tau)) == 1  # a full turn is no turn


def test_the_advance_is_the_displacement_along_the_last_heading() -> None:
    s = AdvanceSensor()
    assert s.read((0.0, 0.0, 0.0)) == 0.0
    assert s.read((0.01, 0.002, 0.3)) == pytest.approx(0.01)  # along yaw 0: x only
    assert s.read((0.01 - 0.005 * math.cos(0.3), 0.002 - 0.005 * math.sin(0.3), 0.3)) == pytest.approx(-0.005)


def test_trials_put_robot_and_boxes_back() -> None:
    params = SimParams(robot="wheeled", world="push.xml", push=PushTrials(enabled=True, steps=4, step_ticks=STEP))
    core = SimCore(params, seed=0)
    core.world.place_box(0, FRONT + 0.03 + HALF_BOX, 0.0)  # in its way, to be pushed
    truths = {}
    for tick in range(401):
        out = core.step(tick, {"motor": [motor(*COMMANDS["forward"])]} if tick % STEP == 0 else {})
        if out:
            truths[tick] = out["truth"][0]
    initial = [[-0.05, 0.15], [0.15, -0.2], [0.35, 0.25]]
    assert truths[190]["trial"] == 0 and truths[200]["trial"] == 1 and truths[400]["trial"] == 2
    assert truths[190]["robot"][0] - START[0] > 0.02 and truths[190]["boxes"][0][0] > FRONT + 0.07 + 0.005
    # At tick 200 the experimenter put everything back; the robot has since had one tick at the wheel speed.
    assert truths[200]["robot"] == pytest.approx(list(START), abs=1e-3)
    boxes = [v for box in truths[200]["boxes"] for v in box]
    assert boxes == pytest.approx([v for box in initial for v in box], abs=1e-6)
    assert truths[390]["robot"][0] - START[0] > 0.01  # driving again in the second trial


def test_push_frames_fit_the_schemas_and_runs_are_deterministic() -> None:
    reg = registry()
    params = SimParams(robot="wheeled", world="push.xml", sensors=SensorSuite(distance=SensorSpec(0.005, 20)))

    def run(seed: int) -> list[dict[str, Any]]:
        core = SimCore(params, seed=seed)
        core.world.place_box(0, FRONT + 0.1 + HALF_BOX, 0.0)
        outs = []
        for tick in range(0, 300):
            out = core.step(tick, {"motor": [motor(*COMMANDS["forward"])]} if tick == 0 else {})
            if out:
                outs.append(out)
        return outs

    outs = run(3)
    assert outs == run(3)
    for out in outs:
        for channel, schema in (("sensors", "sensor_frame"), ("truth", "ground_truth")):
            s = reg[schema]
            assert s.errors(Message(s.name, s.version, "sim", 0, 0, out[channel][0])) is None
    frame = outs[5]["sensors"][0]
    assert set(frame) == {"distance", "bump", "stuck", "advance"}
    assert 0.0 < frame["distance"]["front_center_left"] < 0.15
    assert set(outs[5]["truth"][0]) == {"robot", "boxes", "trial"}


@pytest.mark.parametrize(
    ("params", "field"),
    [
        (SimParams(robot="wheeled"), "world"),
        (SimParams(world="push.xml"), "world"),
        (SimParams(robot="legged"), "robot"),
        (SimParams(push=PushTrials(enabled=True)), "push.enabled"),
        (SimParams(robot="wheeled", world="push.xml", push=PushTrials(steps=0)), "push.steps"),
        (SimParams(robot="wheeled", world="push.xml", take_away_at=5), "take_away_at"),
        (SimParams(robot="wheeled", world="push.xml", sensors=SensorSuite(bump=SensorSpec(0.1))), "bump.noise_std"),
    ],
)
def test_params_that_do_not_fit_the_robot_are_rejected(params: SimParams, field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field}"):
        params.check()


def test_unknown_motor_is_dropped_and_recorded() -> None:
    core = SimCore(PUSH, seed=0)
    core.step(0, {"motor": [SimpleNamespace(body={"commands": [{"motor": "joint1", "value": 0.1}]})]})
    assert len(core.rejected) == 1 and "joint1" in core.rejected[0]


# ---------------------------------------------------------------- declared layouts of boxes
def test_a_declared_layout_replaces_the_world_files_boxes() -> None:
    layout = [[0.0, 0.3], [0.2, -0.1]]
    params = SimParams(robot="wheeled", world="push.xml", push=PushTrials(enabled=True, steps=2, boxes=layout))
    core = SimCore(params, seed=0)
    flat = [v for box in layout for v in box]
    assert [v for box in core.world.truth()["boxes"] for v in box] == pytest.approx(flat)
    core.world.place_box(1, 0.4, 0.4)
    core.world.restart()  # the experimenter puts them back where the layout says
    assert [v for box in core.world.truth()["boxes"] for v in box] == pytest.approx(flat)
    heights = [float(core.world.data.xpos[b][2]) for b in core.world._boxes]
    assert heights == pytest.approx([0.04, 0.04], abs=1e-6)  # resting on the floor


@pytest.mark.parametrize(
    ("boxes", "message"),
    [
        ([], "boxes: expected a list"),
        ([[0.0, 0.7]], r"boxes\[0\]: \[0.0, 0.7\] is not inside the arena"),
        ([[0.0, 0.0], [0.05, 0.05]], r"boxes\[1\]: .* is within 0.12 m of boxes\[0\]"),
        ([[-0.40, 0.0]], r"boxes\[0\]: .* is on the robot's start"),
        ([[0.1]], r"boxes\[0\]: expected \[x, y\]"),
    ],
)
def test_a_layout_that_does_not_fit_is_refused_naming_the_box(boxes, message) -> None:
    with pytest.raises(ValueError, match=message):
        PushTrials(enabled=True, boxes=boxes).check()
