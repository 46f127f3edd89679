"""The world's geometry posed from a recording: every visible geom in the world frame, per truth.

A recording names its scenario; its resolved declaration (``lida.files`` metadata) holds the
``[sim]`` table, hence the world file, the object overrides and the robot. ``Scene`` loads that
world with MuJoCo (through ``sim.world.build_model`` for the arm's worlds, so the object is the
one the run had) and ``pose`` sets the state the ground truth of one tick gives, runs
``mj_forward`` and reads every visible geom's world position and orientation.

What the truth records, and so what a pose reproduces:

- the arm's worlds (grip variants, lift, stop): joint1-3 (``joints``), the aperture (both
  fingers, symmetric), the base's position (``base``; absent in older recordings: the base
  stays at the file's place) and the object's centre (``object``; None: the object is gone and
  its geoms are left out). The object's orientation is not recorded: it is drawn upright (as
  the file stands it). joint0 and joint4 are held at 0 by the physics and are posed at 0.
  A truth without ``joints`` (recordings before they were added) poses the arm from its
  recorded joint3 anchor and hand by inverse kinematics (``_joints_from_points``); without
  those either, the arm stays at its reference pose (every joint 0, pointing straight up).
- the push world: the robot's x, y and yaw (``robot``) and each box's x, y (``boxes``). Heights,
  the robot's tilt, the boxes' yaw and the wheels' rotation are not recorded: the robot and the
  boxes stand at the file's heights, upright, the boxes square to the axes.
- the finger world: the finger's x, y on the screen (``finger``). What the screen shows (primes,
  masks) is the experimenter's, not geometry: the truth's ``phase``/``target``/``prime_place``
  say it, and the screen's sites are not geoms.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from lida.recordings.reader import metadata
from services.runtime import declarations
from sim.core import SimParams
from sim.push_world import build_push_model
from sim.world import ARM_JOINTS, FINGER_JOINTS, HELD_JOINTS, OBJECT_BODY, WORLDS_DIR, build_model

__all__ = ["Geom", "Scene", "SceneError"]

#: MuJoCo's geom types by the names Geom.kind uses.
_KINDS: dict[int, str] = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane",
    int(mujoco.mjtGeom.mjGEOM_HFIELD): "hfield",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
}
#: The geom groups MuJoCo's viewer shows by default (sites and hidden groups are left out).
VISIBLE_GROUPS: frozenset[int] = frozenset({0, 1, 2})
_DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)
#: Where an object that is gone is put (its geoms are left out of the pose).
_AWAY = (0.0, 100.0, -100.0)


class SceneError(ValueError):
    """A recording the scene cannot be built from (no declaration, an unknown world)."""


@dataclass(frozen=True)
class Geom:
    """One visible geom, posed: MuJoCo's own description of it, in the world frame."""

    name: str  # the geom's name in the world file ("geom<i>" when it has none)
    body: str  # the body it belongs to ("world" for the fixed scenery)
    kind: str  # "box", "sphere", "capsule", "cylinder", "ellipsoid", "plane", "mesh" (or "hfield")
    size: tuple[float, ...]  # MuJoCo geom_size: half-extents (box), radius (+ half-length), ...
    rgba: tuple[float, float, float, float]  # its colour (the material's when the geom keeps the default)
    pos: tuple[float, float, float]  # centre, m, world frame
    quat: tuple[float, float, float, float]  # orientation, world frame, w x y z


class Scene:
    """A world file loaded with MuJoCo, posed at a tick's ground truth.

    ``model`` and ``data`` are the MjModel/MjData the last ``pose`` left (for MuJoCo's
    renderer); ``robot`` is "arm", "wheeled" or "finger", ``world`` the file's name.
    """

    def __init__(self, world: str = "grip.xml", robot: str = "arm", params: SimParams | None = None) -> None:
        """Load ``world`` (a file in sim/worlds) for ``robot``; ``params`` brings the object overrides."""
        path = WORLDS_DIR / world
        if not path.is_file():
            raise SceneError(f"world {world!r}: no such file in {WORLDS_DIR}")
        self.world = world
        self.robot = robot
        if robot == "arm":
            objects = params.objects if params is not None else None
            self.model = build_model(path, objects, params.arm if params is not None else None)
        elif robot == "wheeled":
            self.model = build_push_model(path, params.push.boxes if params is not None else None)
        else:
            self.model = mujoco.MjModel.from_xml_path(str(path))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._visible = [
            g for g in range(m.ngeom) if int(m.geom_group[g]) in VISIBLE_GROUPS and float(m.geom_rgba[g][3]) > 0.0
        ]
        self._geom_names = [m.geom(g).name or f"geom{g}" for g in range(m.ngeom)]
        self._body_names = [m.body(b).name or f"body{b}" for b in range(m.nbody)]
        self._rgba = [self._colour(g) for g in range(m.ngeom)]
        self._object = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY) if robot == "arm" else -1
        self._object_geoms = {g for g in range(m.ngeom) if self._object >= 0 and self._in_body(g, self._object)}
        self._hidden: set[int] = set()
        mujoco.mj_forward(m, self.data)

    @classmethod
    def from_recording(cls, path: str | os.PathLike[str]) -> Scene:
        """The world of the recording's scenario, from its metadata (the resolved declaration's ``[sim]``)."""
        meta = metadata(path)
        files = meta.get("lida.files", {})
        if "declaration" not in files:
            raise SceneError(f"{path}: no lida.files declaration in its metadata; was it written by the recorder?")
        try:
            declaration = json.loads(files["declaration"])
        except json.JSONDecodeError as exc:
            raise SceneError(f"{path}: the recorded declaration is not JSON: {exc}") from None
        table = declaration.get("sim", {}) if isinstance(declaration, dict) else {}
        try:
            params = declarations.build(SimParams, table, Path(path), "sim")
        except declarations.DeclarationError as exc:
            raise SceneError(str(exc)) from None
        return cls(params.world, params.robot, params)

    # ---------------------------------------------------------------- posing
    def pose(self, truth: Mapping[str, Any]) -> list[Geom]:
        """Every visible geom in the world frame with the state of ``truth`` (one ``sim/truth`` body)."""
        m, d = self.model, self.data
        d.qpos[:] = m.qpos0
        self._hidden = set()
        if self.robot == "arm":
            self._pose_arm(truth)
        elif self.robot == "wheeled":
            self._pose_wheeled(truth)
        elif self.robot == "finger":
            self._pose_finger(truth)
        mujoco.mj_forward(m, d)
        return self.geoms()

    def geoms(self) -> list[Geom]:
        """The visible geoms as the last pose left them."""
        m, d = self.model, self.data
        out = []
        quat = np.zeros(4)
        for g in self._visible:
            if g in self._hidden:
                continue
            mujoco.mju_mat2Quat(quat, d.geom_xmat[g])
            out.append(Geom(
                name=self._geom_names[g],
                body=self._body_names[int(m.geom_bodyid[g])],
                kind=_KINDS.get(int(m.geom_type[g]), "unknown"),
                size=tuple(float(v) for v in m.geom_size[g]),
                rgba=self._rgba[g],
                pos=tuple(float(v) for v in d.geom_xpos[g]),  # type: ignore[arg-type]
                quat=tuple(float(v) for v in quat),  # type: ignore[arg-type]
            ))
        return out

    def site(self, name: str) -> tuple[float, float, float]:
        """A site's world position after the last pose (the arm's tips, grip_center...)."""
        return tuple(float(v) for v in self.data.site_xpos[self.model.site(name).id])  # type: ignore[return-value]

    def _pose_arm(self, truth: Mapping[str, Any]) -> None:
        m, d = self.model, self.data
        joints = truth.get("joints") or self._joints_from_points(truth) or {}
        for j in ARM_JOINTS:
            d.qpos[self._qadr(j)] = float(joints.get(j, 0.0))
        for j in HELD_JOINTS:
            d.qpos[self._qadr(j)] = 0.0
        aperture = truth.get("aperture")
        if aperture is not None:
            lo = [float(m.jnt_range[m.joint(j).id][0]) for j in FINGER_JOINTS]
            hi = [float(m.jnt_range[m.joint(j).id][1]) for j in FINGER_JOINTS]
            for j, low, high in zip(FINGER_JOINTS, lo, hi, strict=True):
                d.qpos[self._qadr(j)] = min(max(float(aperture) / 2.0, low), high)
        base = truth.get("base")
        if base is not None:
            d.qpos[self._qadr("base_x")] = float(base[0]) - float(m.body("base").pos[0])
        if self._object >= 0:
            pos = truth.get("object")
            self._place_free(self._object, _AWAY if pos is None else pos)
            if pos is None:
                self._hidden |= self._object_geoms

    def _joints_from_points(self, truth: Mapping[str, Any]) -> dict[str, float] | None:
        """joint1-3 from the recorded joint3 anchor and hand (recordings without ``joints``), by the arm's geometry.

        Two-link inverse kinematics joint1 -> joint3 (elbow forward, as the arm works), then joint3
        from the hand's direction; None when the truth lacks the points.
        """
        j3, hand = truth.get("joint3"), truth.get("hand")
        if j3 is None or hand is None:
            return None
        m, d = self.model, self.data
        d.qpos[:] = m.qpos0
        base = truth.get("base")
        if base is not None:
            d.qpos[self._qadr("base_x")] = float(base[0]) - float(m.body("base").pos[0])
        mujoco.mj_kinematics(m, d)
        anchor = {j: d.xanchor[m.joint(j).id].copy() for j in ARM_JOINTS}
        l1 = float(np.linalg.norm(anchor["joint2"] - anchor["joint1"]))
        l2 = float(np.linalg.norm(anchor["joint3"] - anchor["joint2"]))
        vx, vz = float(j3[0]) - anchor["joint1"][0], float(j3[2]) - anchor["joint1"][2]
        c = (vx * vx + vz * vz - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        a2 = math.acos(min(max(c, -1.0), 1.0))
        a1 = math.atan2(vx, vz) - math.atan2(l2 * math.sin(a2), l1 + l2 * math.cos(a2))
        total = math.atan2(float(hand[0]) - float(j3[0]), float(hand[2]) - float(j3[2]))
        return {"joint1": a1, "joint2": a2, "joint3": total - a1 - a2}

    def _pose_wheeled(self, truth: Mapping[str, Any]) -> None:
        m = self.model
        robot = truth.get("robot")
        if robot is not None:
            x, y, yaw = (float(v) for v in robot)
            self._place_free(m.body("robot").id, (x, y, None), (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))
        boxes = [b for b in range(m.nbody) if m.body(b).name.startswith("box")]
        for body, xy in zip(boxes, truth.get("boxes") or [], strict=False):
            self._place_free(body, (float(xy[0]), float(xy[1]), None))

    def _pose_finger(self, truth: Mapping[str, Any]) -> None:
        finger = truth.get("finger")
        if finger is not None:
            self.data.qpos[self._qadr("finger_x")] = float(finger[0])
            self.data.qpos[self._qadr("finger_y")] = float(finger[1])

    # ---------------------------------------------------------------- helpers
    def _qadr(self, joint: str) -> int:
        return int(self.model.jnt_qposadr[self.model.joint(joint).id])

    def _place_free(self, body: int, pos: Any, quat: Any = None) -> None:
        """Set a free body's position (a None coordinate keeps the file's) and orientation (None: the file's)."""
        m, d = self.model, self.data
        joint = int(m.body_jntadr[body])
        if joint < 0 or int(m.jnt_type[joint]) != int(mujoco.mjtJoint.mjJNT_FREE):
            return
        adr = int(m.jnt_qposadr[joint])
        for i, v in enumerate(pos):
            if v is not None:
                d.qpos[adr + i] = float(v)
        if quat is not None:
            d.qpos[adr + 3 : adr + 7] = quat

    def _in_body(self, geom: int, body: int) -> bool:
        """Whether ``geom`` belongs to ``body`` or one of its descendants."""
        b = int(self.model.geom_bodyid[geom])
        while b > 0:
            if b == body:
                return True
            b = int(self.model.body_parentid[b])
        return False

    def _colour(self, g: int) -> tuple[float, float, float, float]:
        m = self.model
        rgba = tuple(float(v) for v in m.geom_rgba[g])
        mat = int(m.geom_matid[g])
        if mat >= 0 and all(abs(a - b) < 1e-6 for a, b in zip(rgba, _DEFAULT_RGBA, strict=True)):
            rgba = tuple(float(v) for v in m.mat_rgba[mat])
        return rgba  # type: ignore[return-value]
