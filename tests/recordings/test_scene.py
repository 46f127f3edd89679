"""lida.recordings.scene: posing a world's geometry at a tick's ground truth reproduces that truth."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from lida.recordings.scene import Geom, Scene, SceneError
from recorder.writer import RecordingWriter
from services.runtime import declarations
from sim.core import SimParams
from sim.experimenter import PushTrials
from sim.finger_world import FingerWorld
from sim.push_world import PushWorld
from sim.world import WORLDS_DIR, GripWorld, ObjectOverrides

MM = 1e-3


def _arm_truth(world: GripWorld) -> dict:
    truth = world.truth()
    truth["joints"] = world.joint_angles()
    return truth


def _moved_arm(world: GripWorld, base_dx: float = 0.0) -> dict:
    """The arm somewhere off its home pose, the gripper half open, the base rolled by base_dx."""
    world.reset({"joint1": 0.3, "joint2": 1.4, "joint3": 1.2, "gripper": 0.03})
    world.apply([
        {"motor": "joint1", "value": 0.45},
        {"motor": "joint3", "value": 1.0},
        {"motor": "gripper", "value": 0.02},
    ])
    for _ in range(150):
        world.step()
    world.data.qpos[world._base_qadr] += base_dx
    mujoco.mj_forward(world.model, world.data)
    world._stale = False
    return _arm_truth(world)


def _recording(path: Path, declaration: dict) -> Path:
    with RecordingWriter(path, {"lida.files": {"declaration": json.dumps(declaration)}}):
        pass
    return path


def _geom(geoms: list[Geom], name: str) -> Geom:
    (found,) = [g for g in geoms if g.name == name]
    return found


def _pad_tips(geoms: list[Geom]) -> list[np.ndarray]:
    """The fingertips as the geometry has them: the pads' centres, 0.5 mm inside the tip sites."""
    return [np.array(_geom(geoms, f"finger_{side}_pad").pos) for side in ("left", "right")]


@pytest.mark.parametrize("world_file", ["grip.xml", "grip_pedestal.xml", "grip_small.xml", "grip_wide.xml"])
def test_posing_the_arm_reproduces_hand_tips_and_object(world_file: str) -> None:
    world = GripWorld(WORLDS_DIR / world_file)
    truth = _moved_arm(world, base_dx=0.02)
    scene = Scene(world_file)
    geoms = scene.pose(truth)
    for got, want in zip(_pad_tips(geoms), truth["tips"], strict=True):
        assert np.linalg.norm(got - want) < MM
    assert np.linalg.norm(np.array(scene.site("grip_center")) - truth["hand"]) < MM
    for side, want in zip(("left", "right"), truth["tips"], strict=True):
        assert np.linalg.norm(np.array(scene.site(f"tip_{side}")) - want) < MM
    assert np.allclose(_geom(geoms, "object_geom").pos, truth["object"], atol=MM)
    assert np.allclose(_geom(geoms, "base_platform").pos[0], truth["base"][0] - 0.1, atol=MM)


def test_geoms_are_well_formed_and_sites_are_left_out() -> None:
    scene = Scene()
    geoms = scene.pose(_arm_truth(GripWorld(WORLDS_DIR / "grip.xml")))
    names = {g.name for g in geoms}
    assert {"floor", "base_platform", "arm1_geom", "palm", "finger_left_geom", "object_geom"} <= names
    for g in geoms:
        assert g.kind in {"box", "sphere", "capsule", "cylinder", "ellipsoid", "plane", "mesh"}
        assert len(g.pos) == 3 and len(g.quat) == 4 and len(g.rgba) == 4
        assert abs(np.linalg.norm(g.quat) - 1.0) < 1e-9
    assert _geom(geoms, "object_geom").body == "object"
    assert _geom(geoms, "arm1_geom").kind == "capsule"


def test_an_object_that_is_gone_is_left_out() -> None:
    truth = _arm_truth(GripWorld(WORLDS_DIR / "grip.xml"))
    truth["object"] = None
    assert "object_geom" not in {g.name for g in Scene().pose(truth)}
    none = Scene("grip_none.xml").pose(_arm_truth(GripWorld(WORLDS_DIR / "grip_none.xml")))
    assert "object_geom" not in {g.name for g in none}


def test_from_recording_takes_the_declared_world_and_object(tmp_path: Path) -> None:
    grip = declarations.read(Path("scenarios/grip.toml"))
    scene = Scene.from_recording(_recording(tmp_path / "grip.mcap", grip))
    assert (scene.world, scene.robot) == ("grip.xml", "arm")
    declared = {"sim": {"world": "grip_small.xml", "objects": {"width": 0.04, "height": 0.05}}}
    scene = Scene.from_recording(_recording(tmp_path / "wide.mcap", declared))
    truth = _moved_arm(GripWorld(WORLDS_DIR / "grip_small.xml", ObjectOverrides(width=0.04, height=0.05)))
    obj = _geom(scene.pose(truth), "object_geom")
    assert obj.size[1] == pytest.approx(0.02) and obj.size[2] == pytest.approx(0.025)
    assert np.allclose(obj.pos, truth["object"], atol=MM)


def test_from_recording_refuses_a_recording_without_a_declaration(tmp_path: Path) -> None:
    path = tmp_path / "bare.mcap"
    with RecordingWriter(path, {"lida.run": {"agent": "a1"}}):
        pass
    with pytest.raises(SceneError, match="declaration"):
        Scene.from_recording(path)
    with pytest.raises(SceneError, match="world"):
        Scene.from_recording(_recording(tmp_path / "bad.mcap", {"sim": {"world": "nowhere.xml"}}))


def test_the_push_world_poses_robot_and_boxes() -> None:
    world = PushWorld(WORLDS_DIR / "push.xml")
    world.place_robot(0.1, -0.2, 0.7)
    world.place_box(1, 0.3, 0.05)
    truth = world.truth()
    scene = Scene("push.xml", "wheeled")
    geoms = scene.pose(truth)
    chassis = _geom(geoms, "chassis")
    assert np.allclose(chassis.pos[:2], world.data.geom_xpos[world.model.geom("chassis").id][:2], atol=MM)
    assert np.allclose(chassis.quat, world.data.xquat[world.model.body("robot").id], atol=1e-6)
    for body, xy in zip([b for b in range(scene.model.nbody) if scene.model.body(b).name.startswith("box")],
                        truth["boxes"], strict=True):
        assert np.allclose(scene.data.xpos[body][:2], xy, atol=MM)


def test_a_declared_layout_of_boxes_is_the_scenes_too() -> None:
    layout = [[0.0, 0.3], [0.2, -0.1], [0.3, 0.3], [-0.1, -0.4]]
    params = SimParams(robot="wheeled", world="push.xml", push=PushTrials(enabled=True, boxes=layout))
    world = PushWorld(WORLDS_DIR / "push.xml", layout)
    scene = Scene("push.xml", "wheeled", params)
    scene.pose(world.truth())
    boxes = [b for b in range(scene.model.nbody) if scene.model.body(b).name.startswith("box")]
    assert len(boxes) == 4
    assert np.allclose([scene.data.xpos[b][:2] for b in boxes], layout, atol=MM)


def test_the_finger_world_poses_the_finger() -> None:
    world = FingerWorld(WORLDS_DIR / "point.xml", 0.01)
    world.place_finger(0.03, -0.02)
    truth = world.truth()
    geoms = Scene("point.xml", "finger").pose(truth)
    assert np.allclose(_geom(geoms, "finger").pos[:2], truth["finger"], atol=MM)


def test_a_truth_without_joints_is_posed_from_joint3_and_the_hand() -> None:
    truth = _moved_arm(GripWorld(WORLDS_DIR / "grip.xml"), base_dx=0.01)
    older = {k: v for k, v in truth.items() if k != "joints"}
    scene = Scene()
    geoms = scene.pose(older)
    assert np.linalg.norm(np.array(scene.site("grip_center")) - truth["hand"]) < MM
    for got, want in zip(_pad_tips(geoms), truth["tips"], strict=True):
        assert np.linalg.norm(got - want) < MM
    for j, angle in truth["joints"].items():
        assert scene.data.qpos[scene.model.jnt_qposadr[scene.model.joint(j).id]] == pytest.approx(angle, abs=1e-3)
