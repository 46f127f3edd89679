"""The MJCF grip world: kinematic convention, Table 2 sensors, variants."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim.kinematics import distance_height, ik_hand_down, step_keep_distance, tip_position
from sim.world import WORLD_VARIANTS, WORLDS_DIR, GripWorld, ObjectOverrides

Angles = tuple[float, float, float]


@pytest.fixture(scope="module")
def world() -> GripWorld:
    """One compiled default world; each test resets it."""
    return GripWorld(WORLDS_DIR / "grip.xml")


def drive(w: GripWorld, q: Angles, aperture: float | None = None, ticks: int = 10) -> None:
    """Set joint (and gripper) targets, then run ``ticks`` physics steps."""
    cmds = [{"motor": f"joint{i + 1}", "value": v} for i, v in enumerate(q)]
    if aperture is not None:
        cmds.append({"motor": "gripper", "value": aperture})
    w.apply(cmds)
    for _ in range(ticks):
        w.step()


def move_to(w: GripWorld, start: Angles, goal: Angles, aperture: float | None = None) -> Angles:
    """Joint-space move in steps of at most 0.04 rad per 10 ms, then settle."""
    a, b = np.array(start), np.array(goal)
    n = max(1, math.ceil(float(np.max(np.abs(b - a))) / 0.04))
    for k in range(1, n + 1):
        drive(w, tuple(a + (b - a) * k / n), aperture)
    drive(w, goal, aperture, ticks=50)
    return goal


def reset_at(w: GripWorld, tip_x: float, tip_z: float, aperture: float | None = None) -> Angles:
    """Reset with the hand down and the fingertips at (tip_x, tip_z)."""
    q = ik_hand_down(w.geometry, tip_x, tip_z)
    home = {"joint1": q[0], "joint2": q[1], "joint3": q[2]}
    if aperture is not None:
        home["gripper"] = aperture
    w.reset(home)
    return q


def test_geometry_read_from_model(world: GripWorld) -> None:
    g = world.geometry
    assert g.arm1L == pytest.approx(0.155)
    assert g.arm2L == pytest.approx(0.135)
    assert g.hand_length == pytest.approx(0.2)
    assert g.max_aperture == pytest.approx(0.0656)
    assert 0.002 <= g.closed_gap <= 0.005
    assert world.motors == ("joint1", "joint2", "joint3", "gripper")


@pytest.mark.parametrize("a1,a3", [(0.2, 1.0), (0.7, 0.9), (1.0, 0.6), (0.45, 1.3), (-0.1, 1.2)])
def test_eq2_eq6_match_mujoco(world: GripWorld, a1: float, a3: float) -> None:
    """Distance/Height (Eq. 2, 6) are joint3 - joint1 along x and z."""
    world.reset({"joint1": a1, "joint2": math.pi - a1 - a3, "joint3": a3})
    m, d = world.model, world.data
    j1 = d.xanchor[m.joint("joint1").id]
    j3 = d.xanchor[m.joint("joint3").id]
    distance, height = distance_height(world.geometry, a1, a3)
    assert j3[0] - j1[0] == pytest.approx(distance, abs=1e-9)
    assert j3[2] - j1[2] == pytest.approx(height, abs=1e-9)
    assert j3[1] == pytest.approx(0.0, abs=1e-12)
    assert list(j1) == pytest.approx(list(world.geometry.joint1_pos), abs=1e-12)


def test_hand_vertical_when_sum_is_pi(world: GripWorld) -> None:
    a1, a3 = 0.6, 0.9
    world.reset({"joint1": a1, "joint2": math.pi - a1 - a3, "joint3": a3})
    m, d = world.model, world.data
    hand_axis = d.xmat[m.body("arm4").id].reshape(3, 3)[:, 2]  # local +z: along the hand
    assert hand_axis == pytest.approx([0.0, 0.0, -1.0], abs=1e-12)
    tips = world.truth()["tips"]
    x, z = tip_position(world.geometry, a1, a3)
    for tip in tips:
        assert tip[0] == pytest.approx(x, abs=1e-9)
        assert tip[2] == pytest.approx(z, abs=1e-9)
    # and not vertical when the sum is off pi
    world.reset({"joint1": a1, "joint2": math.pi - a1 - a3 - 0.2, "joint3": a3})
    assert d.xmat[m.body("arm4").id].reshape(3, 3)[2, 2] > -0.99


def test_positive_angle_pitches_forward(world: GripWorld) -> None:
    world.reset({"joint1": 0.3})
    j2 = world.data.xanchor[world.model.joint("joint2").id]
    assert j2[0] > world.geometry.joint1_pos[0]


def test_servos_track_a_step_within_20ms(world: GripWorld) -> None:
    q = reset_at(world, 0.22, 0.06)
    drive(world, q, ticks=100)
    nq = step_keep_distance(world.geometry, q, -0.04)
    drive(world, nq, ticks=20)
    sensed = world.sensors()["joints"]
    for i, name in enumerate(("joint1", "joint2", "joint3")):
        assert sensed[name] == pytest.approx(nq[i], abs=0.003)
    held = [world.data.qpos[world.model.jnt_qposadr[world.model.joint(j).id]] for j in ("joint0", "joint4")]
    assert held == pytest.approx([0.0, 0.0], abs=1e-4)


def test_gripper_opens_to_max_and_closes_to_gap(world: GripWorld) -> None:
    q = reset_at(world, 0.18, 0.10)
    drive(world, q, aperture=0.0656, ticks=150)
    s = world.sensors()
    assert s["aperture"] == pytest.approx(0.0656, abs=5e-4)
    assert s["beam"] == pytest.approx(s["aperture"], abs=1e-6)  # beam crosses to the other finger
    assert world.truth()["aperture"] == pytest.approx(s["aperture"])
    tips = world.truth()["tips"]
    assert tips[0][1] == pytest.approx(-tips[1][1])  # symmetric fingers
    drive(world, q, aperture=0.0, ticks=150)
    assert world.sensors()["aperture"] == pytest.approx(world.geometry.closed_gap, abs=5e-4)


def test_touch_registers_when_tips_pressed_on_floor(world: GripWorld) -> None:
    q = reset_at(world, 0.2, 0.03)
    drive(world, q, ticks=50)
    assert world.sensors()["touch"] == {"left": 0.0, "right": 0.0}
    q = move_to(world, q, ik_hand_down(world.geometry, 0.2, -0.004))
    touch = world.sensors()["touch"]
    assert touch["left"] > 0.1 and touch["right"] > 0.1
    tips = world.truth()["tips"]
    assert min(t[2] for t in tips) > -0.003  # pressed, not tunnelled


def test_beam_shorter_with_object_between(world: GripWorld) -> None:
    q = reset_at(world, 0.26, 0.08, aperture=0.0656)
    drive(world, q, aperture=0.0656, ticks=50)
    assert world.sensors()["beam"] == pytest.approx(0.0656, abs=5e-4)
    move_to(world, q, ik_hand_down(world.geometry, 0.26, 0.015), aperture=0.0656)
    s = world.sensors()
    # left inner face (0.0328 from the axis) to the object face (0.0125)
    assert s["beam"] == pytest.approx(0.0328 - 0.0125, abs=1e-3)
    assert s["touch"] == {"left": 0.0, "right": 0.0}


def test_ir_beams_see_object_ahead(world: GripWorld) -> None:
    q = reset_at(world, 0.18, 0.10)
    drive(world, q, ticks=20)
    assert world.sensors()["ir"] == {"upper": -1.0, "lower": -1.0}  # above the object
    q = reset_at(world, 0.18, 0.015)
    drive(world, q, ticks=20)
    ir = world.sensors()["ir"]
    # lower beam (1 cm above the tips) starts 0.02 m behind the gripper axis
    assert ir["lower"] == pytest.approx((0.26 - 0.0125) - (0.18 - 0.02), abs=2e-3)
    assert ir["upper"] == pytest.approx(ir["lower"], abs=2e-3)  # 4 cm above the tips = 5.5 cm: on the 8 cm box
    small = GripWorld(WORLDS_DIR / "grip_small.xml")
    drive(small, reset_at(small, 0.18, 0.015), ticks=20)
    assert small.sensors()["ir"]["upper"] == -1.0  # over the 2.5 cm cube
    q = reset_at(world, 0.18, 0.005)
    drive(world, q, ticks=20)
    ir = world.sensors()["ir"]
    assert ir["upper"] == pytest.approx(ir["lower"], abs=2e-3)


def test_ir_nothing_in_range_is_minus_one() -> None:
    w = GripWorld(WORLDS_DIR / "grip.xml", ObjectOverrides(absent=True))
    reset_at(w, 0.18, 0.015)
    w.step()
    assert w.sensors()["ir"] == {"upper": -1.0, "lower": -1.0}
    assert w.truth()["object"] is None
    # an object beyond the 0.3 m cutoff is not seen either
    w = GripWorld(WORLDS_DIR / "grip.xml", ObjectOverrides(pos=(0.5, 0.0, 0.025)))
    reset_at(w, 0.18, 0.015)
    w.step()
    assert w.sensors()["ir"]["lower"] == -1.0


def test_wrist_force_reads_weight_at_rest(world: GripWorld) -> None:
    q = reset_at(world, 0.2, 0.08)
    drive(world, q, ticks=200)
    fx, fy, fz = world.sensors()["wrist_force"]
    m = world.model
    hand = m.body("arm4").id
    weight = float(m.body_subtreemass[hand]) * -float(m.opt.gravity[2])
    assert fz == pytest.approx(weight, rel=0.02)
    assert abs(fx) < 0.05 and abs(fy) < 1e-6


def test_unknown_motor_raises_keyerror(world: GripWorld) -> None:
    with pytest.raises(KeyError, match="joint9.*joint1"):
        world.apply([{"motor": "joint9", "value": 0.0}])
    with pytest.raises(ValueError):
        world.apply([{"motor": "joint1", "value": float("nan")}])


def test_sensors_and_truth_are_plain(world: GripWorld) -> None:
    world.reset({})
    world.step()

    def plain(x: object) -> bool:
        if isinstance(x, dict):
            return all(isinstance(k, str) and plain(v) for k, v in x.items())
        if isinstance(x, list):
            return all(plain(v) for v in x)
        return x is None or type(x) in (float, int, bool, str)

    assert plain(world.sensors()) and plain(world.truth())


@pytest.mark.parametrize("variant", sorted(WORLD_VARIANTS))
def test_variants_compile_and_rest(variant: str) -> None:
    w = GripWorld(WORLDS_DIR / WORLD_VARIANTS[variant])
    assert w.model.opt.timestep == pytest.approx(0.001)
    obj0 = w.truth()["object"]
    for _ in range(200):
        w.step()
    obj = w.truth()["object"]
    if variant == "none":
        assert obj is None and obj0 is None
        return
    assert obj == pytest.approx(obj0, abs=5e-4)  # stands still where it was put
    assert not w.truth()["object_lifted"]


def test_object_overrides() -> None:
    w = GripWorld(WORLDS_DIR / "grip.xml", ObjectOverrides(width=0.04, height=0.03))
    geom = w.model.geom("object_geom")
    assert list(geom.size) == pytest.approx([0.0125, 0.02, 0.015])
    assert w.truth()["object"] == pytest.approx([0.26, 0.0, 0.015])
    w = GripWorld(WORLDS_DIR / "grip.xml", ObjectOverrides(pos=(0.28, 0.0, 0.025)))
    assert w.truth()["object"] == pytest.approx([0.28, 0.0, 0.025])
    assert (
        mujoco.mj_name2id(
            GripWorld(WORLDS_DIR / "grip.xml", ObjectOverrides(absent=True)).model, mujoco.mjtObj.mjOBJ_BODY, "object"
        )
        == -1
    )


def test_vision_reports_the_object_size_and_distance() -> None:
    world = GripWorld(WORLDS_DIR / "grip.xml", ObjectOverrides(width=0.04))
    world.reset({"joint1": 0.2114, "joint2": 1.9179926535897933, "joint3": 1.0122})
    world.step()
    (seen,) = world.sensors()["vision"]["objects"]
    assert seen["width"] == pytest.approx(0.04)
    assert 0.0 < seen["distance"] < 0.2
    assert GripWorld(WORLDS_DIR / "grip_none.xml").sensors()["vision"]["objects"] == []


def test_the_base_rolls_only_when_pushed_harder_than_its_wheels_hold() -> None:
    """The base stands on the floor on a joint along x: dry friction holds it, a harder push moves it."""
    w = GripWorld(WORLDS_DIR / "grip.xml")
    m, d = w.model, w.data
    joint = m.joint("base_x")
    assert joint.type == mujoco.mjtJoint.mjJNT_SLIDE and list(joint.axis) == [1.0, 0.0, 0.0]
    hold = float(m.dof_frictionloss[joint.dofadr[0]])
    assert hold > 0.0 and m.dof_damping[joint.dofadr[0]] > 0.0
    base = m.body("base").id
    start = w.truth()["base"]
    assert start == pytest.approx([0.0, 0.0, 0.0])
    d.xfrc_applied[base, 0] = 0.5 * hold  # held by its wheels
    for _ in range(200):
        w.step()
    assert w.truth()["base"][0] == pytest.approx(0.0, abs=2e-4)
    d.xfrc_applied[base, 0] = -3.0 * hold  # rolls back
    for _ in range(200):
        w.step()
    moved = w.truth()["base"]
    assert moved[0] < -0.005 and moved[1:] == pytest.approx([0.0, 0.0], abs=1e-9)  # only along x, on the floor
    d.xfrc_applied[base, 0] = 0.0
    for _ in range(300):
        w.step()
    stopped = w.truth()["base"][0]
    for _ in range(100):
        w.step()
    assert w.truth()["base"][0] == pytest.approx(stopped, abs=1e-5)  # friction stops it where it got to


def test_the_object_goes_back_exactly_where_it_was_and_the_base_stays() -> None:
    """The experimenter puts the object back at the same place of the world; the base is not reset."""
    w = GripWorld(WORLDS_DIR / "grip.xml")
    place = w.truth()["object"]
    w.take_object_away()
    w.data.qpos[w.model.jnt_qposadr[w.model.joint("base_x").id]] = -0.004  # the base rolled back 4 mm
    w.replace_object()
    truth = w.truth()
    assert truth["object"] == place  # exactly, not within a tolerance
    assert truth["base"][0] == pytest.approx(-0.004)
