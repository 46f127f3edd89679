"""The grip world: a MuJoCo model of the extended youBot arm and its surroundings.

Kept apart from the task (dm_control style): this module knows how to build,
reset, drive and read the physics, nothing about sensing periods, noise or
messages (see ``sim.core`` and ``sim.sensors``).  Every physical constant lives
in the MJCF files under ``sim/worlds``; geometry the SMS needs for its
kinematics (Eq. 1-9 of the dissertation) is read back from the compiled model
so it can never drift from the XML.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

WORLDS_DIR = Path(__file__).resolve().parent / "worlds"

#: Named world files (all include scene.xml and name their target "object").
WORLD_VARIANTS: dict[str, str] = {
    "default": "grip.xml",
    "pedestal": "grip_pedestal.xml",
    "barrier": "grip_barrier.xml",
    "small": "grip_small.xml",
    "none": "grip_none.xml",
    "wide": "grip_wide.xml",
}

ARM_JOINTS: tuple[str, ...] = ("joint1", "joint2", "joint3")
FINGER_JOINTS: tuple[str, str] = ("finger_left", "finger_right")
HELD_JOINTS: tuple[str, str] = ("joint0", "joint4")
#: Bodies of the arm whose weight the velocity-driven lift world compensates (never the base, never the object).
ARM_BODIES: tuple[str, ...] = ("arm0", "arm1", "arm2", "arm3", "arm4", "finger_left", "finger_right")
#: Arm drives: stiff position servos (target angle, rad) or velocity servos (target speed, rad/s).
DRIVES: tuple[str, str] = ("position", "velocity")
#: Command range (rad/s) of a velocity-driven joint: wide, so the force limit, not the range, bounds the speed.
VELOCITY_CTRL_LIMIT = 5.0
OBJECT_BODY = "object"
OBJECT_GEOM = "object_geom"
#: How far (m, horizontally from the hand) vision sees an object.
VISION_RANGE = 1.0
#: How far (m) the object must rise above its rest height to count as lifted.
LIFT_THRESHOLD = 0.001
#: What the other geom of a contact with the object is (``GripWorld._object_contacts``).
_ARM, _FINGER, _OUTSIDE = 0, 1, 2


@dataclass(frozen=True)
class ObjectOverrides:
    """Declared changes to the target object, applied to the MJCF by MjSpec.

    ``None`` keeps the value in the file.  ``width`` is along the gripping
    axis (y), ``height`` along z; changing the height without a ``pos`` keeps
    the object standing on whatever it stood on.
    """

    absent: bool = False  # no object at all
    pos: tuple[float, float, float] | None = None  # its centre, m (none: as in the file)
    width: float | None = None  # along the gripping axis, m
    height: float | None = None  # m
    mass: float | None = None  # kg (inertia follows: MuJoCo infers it from the geom)

    def check(self) -> None:
        """Reject overrides MjSpec would accept but the physics cannot use."""
        if self.pos is not None and (len(self.pos) != 3 or not all(math.isfinite(v) for v in self.pos)):
            raise ValueError(f"pos: expected 3 finite numbers, got {self.pos!r}")
        for name in ("width", "height", "mass"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name}: expected a number > 0, got {value!r}")


@dataclass(frozen=True)
class ArmDrive:
    """How joint1-3 are driven, applied to the MJCF by MjSpec when the model is built.

    ``position`` (the file's stiff servos) holds any pose whatever the hand carries.
    ``velocity`` makes each joint a velocity servo of gain ``velocity_gains`` (N m s/rad),
    like a DC motor whose speed droops under load, within the file's force limits:
    then a heavier object slows a lift. ``gravity_compensation`` cancels the weight of
    the arm's own bodies (``ARM_BODIES``, never the object), so only the load drags.
    """

    drive: str = "position"  # "position" (commands in rad) or "velocity" (commands in rad/s)
    velocity_gains: tuple[float, float, float] = (5.0, 4.0, 2.0)  # kv of joint1-3 in velocity drive, N m s/rad
    gravity_compensation: bool = False  # true: the arm's own weight is compensated (MuJoCo gravcomp)

    def check(self) -> None:
        """Reject drives the model cannot be built with, naming the field."""
        if self.drive not in DRIVES:
            raise ValueError(f"drive: expected one of {', '.join(DRIVES)}, got {self.drive!r}")
        gains = self.velocity_gains
        if len(gains) != len(ARM_JOINTS) or not all(math.isfinite(k) and k > 0.0 for k in gains):
            raise ValueError(f"velocity_gains: expected {len(ARM_JOINTS)} numbers > 0 (N m s/rad), got {gains!r}")
        if not isinstance(self.gravity_compensation, bool):
            raise ValueError(f"gravity_compensation: expected true or false, got {self.gravity_compensation!r}")


@dataclass(frozen=True)
class ArmGeometry:
    """Arm dimensions read from the compiled model, for the SMS's kinematics.

    ``arm1L``/``arm2L`` are joint1->joint2 and joint2->joint3 (Eq. 2, 6),
    ``hand_length`` is joint3 -> fingertips, ``joint1_pos`` the world position
    of joint1's axis, ``closed_gap``/``max_aperture`` the gripper's limits.
    """

    arm1L: float
    arm2L: float
    hand_length: float
    joint1_pos: tuple[float, float, float]
    closed_gap: float
    max_aperture: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-like form (for publishing the geometry to other modules)."""
        d = asdict(self)
        d["joint1_pos"] = list(self.joint1_pos)
        return d


def build_model(
    mjcf_path: str | Path, objects: ObjectOverrides | None = None, arm: ArmDrive | None = None
) -> mujoco.MjModel:
    """Compile ``mjcf_path``, editing the target object and the arm's drive through MjSpec.

    Edits go through the spec (never through XML strings) so includes and
    defaults keep working for every world variant.
    """
    spec = mujoco.MjSpec.from_file(str(mjcf_path))
    if objects is not None:
        objects.check()
        _apply_overrides(spec, objects)
    if arm is not None:
        arm.check()
        _apply_drive(spec, arm)
    return spec.compile()


def _apply_drive(spec: mujoco.MjSpec, arm: ArmDrive) -> None:
    """Turn joint1-3's servos into velocity servos and/or compensate the arm's weight.

    The force limits stay the file's; the command range is widened (the position
    servos inherit theirs from the joint range, which means nothing for a speed).
    """
    if arm.drive == "velocity":
        for joint, kv in zip(ARM_JOINTS, arm.velocity_gains, strict=True):
            actuator = spec.actuator(joint)
            actuator.set_to_velocity(kv=kv)
            actuator.inheritrange = 0.0
            actuator.ctrlrange = [-VELOCITY_CTRL_LIMIT, VELOCITY_CTRL_LIMIT]
    if arm.gravity_compensation:
        for name in ARM_BODIES:
            spec.body(name).gravcomp = 1.0


def _apply_overrides(spec: mujoco.MjSpec, objects: ObjectOverrides) -> None:
    """Apply ``objects`` to the spec's ``object`` body and ``object_geom``."""
    body = spec.body(OBJECT_BODY)
    if body is None:
        if objects.absent or objects == ObjectOverrides():
            return
        raise KeyError(f"world has no body {OBJECT_BODY!r} to override")
    if objects.absent:
        spec.delete(body)
        return
    geom = spec.geom(OBJECT_GEOM)
    if objects.width is not None:
        geom.size[1] = objects.width / 2.0
    if objects.mass is not None:
        geom.mass = objects.mass
    if objects.height is not None:
        old_half = float(geom.size[2])
        geom.size[2] = objects.height / 2.0
        if objects.pos is None:
            body.pos[2] = float(body.pos[2]) - old_half + objects.height / 2.0
    if objects.pos is not None:
        body.pos = list(objects.pos)


def _check_home(home: Mapping[str, float]) -> None:
    """Reject a pose naming joints the arm does not have (a typo must not leave a joint at 0)."""
    unknown = set(home) - {*ARM_JOINTS, "gripper"}
    if unknown:
        raise KeyError(f"unknown home keys {sorted(unknown)}; known: {[*ARM_JOINTS, 'gripper']}")


def _vec(a: Iterable[float]) -> list[float]:
    """Plain-float list, so bodies stay JSON-like."""
    return [float(x) for x in a]


def _in_range(value: float, cutoff: float) -> float:
    """A rangefinder's reading, or -1 for "nothing in range".

    MuJoCo clamps a cutoff rangefinder's -1 to -cutoff and far hits to
    +cutoff; both mean the beam saw nothing within its range.
    """
    if value < 0.0 or (cutoff > 0.0 and value >= cutoff):
        return -1.0
    return value


class MjWorld:
    """What every world of the simulator shares: stepping with sensors off, reading after, motor checks.

    Subclasses set ``model``, ``data`` and ``_motor_ids`` (motor name -> actuator id), then call
    ``_init_stepping``.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    _motor_ids: dict[str, int]

    def _init_stepping(self) -> None:
        m = self.model
        self._opt = m.opt
        self._read_flags = int(m.opt.disableflags)
        self._step_flags = self._read_flags | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        self._stale = False

    def _physics_step(self) -> None:
        """One mj_step with the sensors off.

        What mj_step computes of them describes the state before its integration and is never read
        (``_refresh`` computes the readings after it), and they feed nothing back into the physics.
        """
        opt = self._opt
        opt.disableflags = self._step_flags
        mujoco.mj_step(self.model, self.data)
        opt.disableflags = self._read_flags
        self._stale = True

    def _refresh(self) -> None:
        """Recompute positions, contacts and sensors for the current state.

        mj_step leaves them at the state before its integration; readings
        must describe the state after the step.  mj_forward changes no state,
        so reading never alters the trajectory.
        """
        if self._stale:
            mujoco.mj_forward(self.model, self.data)
            self._stale = False

    @property
    def time(self) -> float:
        """Simulated time in seconds since reset."""
        return float(self.data.time)

    def _command(self, cmd: Mapping[str, Any]) -> tuple[str, float]:
        """A command's motor and finite value; KeyError naming the known motors, ValueError if not finite."""
        name = cmd["motor"]
        if name not in self._motor_ids:
            raise KeyError(f"unknown motor {name!r}; known motors: {list(self._motor_ids)}")
        value = float(cmd["value"])
        if not math.isfinite(value):
            raise ValueError(f"motor {name!r}: non-finite value {value!r}")
        return name, value


class GripWorld(MjWorld):
    """One MuJoCo world with the arm, driven by named motor commands.

    ``step()`` advances exactly one physics step (one tick, 1 ms in the
    shipped worlds).  The world is deterministic: same model, same reset,
    same commands -> same states.
    """

    def __init__(
        self, mjcf_path: str | Path, objects: ObjectOverrides | None = None, arm: ArmDrive | None = None
    ) -> None:
        """Build the model (with optional object overrides and arm drive) and reset to qpos0."""
        self.path = Path(mjcf_path)
        self.model = build_model(self.path, objects, arm)
        self.drive = (arm or ArmDrive()).drive
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.motors: tuple[str, ...] = tuple(m.actuator(i).name for i in range(m.nu))
        self._motor_ids = {name: i for i, name in enumerate(self.motors)}
        self._sensor_slices = {
            m.sensor(i).name: slice(int(m.sensor_adr[i]), int(m.sensor_adr[i] + m.sensor_dim[i]))
            for i in range(m.nsensor)
        }
        self._cutoff = {m.sensor(i).name: float(m.sensor_cutoff[i]) for i in range(m.nsensor)}
        self._qadr = {
            name: int(m.jnt_qposadr[m.joint(name).id]) for name in (*ARM_JOINTS, *FINGER_JOINTS, *HELD_JOINTS)
        }
        obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
        self._object_id: int | None = obj if obj >= 0 else None
        base_root = int(m.body_rootid[m.body("base").id])
        self._arm_geoms = {g for g in range(m.ngeom) if int(m.body_rootid[m.geom_bodyid[g]]) == base_root}
        self._finger_geoms = {m.geom("finger_left_geom").id, m.geom("finger_right_geom").id}
        # Per geom: its body, and what a contact of the object with it means.
        self._geom_body: list[int] = [int(b) for b in m.geom_bodyid]
        self._geom_kind: list[int] = [
            _FINGER if g in self._finger_geoms else _ARM if g in self._arm_geoms else _OUTSIDE for g in range(m.ngeom)
        ]
        # Addresses and ids the readings use, looked up once (names never change after compiling).
        sensor_adr = {name: part.start for name, part in self._sensor_slices.items()}
        self._joint_adr = tuple((j, sensor_adr[f"pos_{j}"]) for j in ARM_JOINTS)
        self._finger_adr = (sensor_adr["finger_left"], sensor_adr["finger_right"])
        self._finger_qadr = tuple(self._qadr[j] for j in FINGER_JOINTS)
        self._wrist_slice = self._sensor_slices["wrist_force"]
        self._touch_adr = (sensor_adr["touch_left"], sensor_adr["touch_right"])
        self._beam_adr, self._beam_cutoff = sensor_adr["beam"], self._cutoff["beam"]
        self._ir_adr = tuple((ir, sensor_adr[f"ir_{ir}"], self._cutoff[f"ir_{ir}"]) for ir in ("upper", "lower"))
        self._beam_inset = float(m.site("beam").pos[1])
        self._tip_sites = (m.site("tip_left").id, m.site("tip_right").id)
        self._grip_site = m.site("grip_center").id
        self._joint3_id = m.joint("joint3").id
        self._base_id = m.body("base").id
        self._base_qadr = int(m.jnt_qposadr[m.joint("base_x").id])
        # Every degree of freedom of the robot (base, arm, fingers): what a trial start stops.
        self._robot_dofs = [i for i in range(m.nv) if int(m.body_rootid[m.dof_bodyid[i]]) == base_root]
        object_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, OBJECT_GEOM)
        size = m.geom_size[object_geom]
        self._object_size = (float(2 * size[1]), float(2 * size[2])) if object_geom >= 0 else None
        self._init_stepping()
        self.geometry = self._read_geometry()
        self._object_rest_z = 0.0
        self.reset({})

    # ------------------------------------------------------------------ setup
    def _read_geometry(self) -> ArmGeometry:
        """Measure the arm in its reference pose (all joints 0, fingers closed)."""
        m = self.model
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        anchor = {j: d.xanchor[m.joint(j).id].copy() for j in ARM_JOINTS}
        tips = (d.site_xpos[m.site("tip_left").id] + d.site_xpos[m.site("tip_right").id]) / 2.0
        lo = m.jnt_range[[m.joint(j).id for j in FINGER_JOINTS]]
        return ArmGeometry(
            arm1L=float(np.linalg.norm(anchor["joint2"] - anchor["joint1"])),
            arm2L=float(np.linalg.norm(anchor["joint3"] - anchor["joint2"])),
            hand_length=float(np.linalg.norm(tips - anchor["joint3"])),
            joint1_pos=tuple(_vec(anchor["joint1"])),  # type: ignore[arg-type]
            closed_gap=float(lo[:, 0].sum()),
            max_aperture=float(lo[:, 1].sum()),
        )

    def reset(self, home: Mapping[str, float]) -> None:
        """Put the arm at ``home`` at rest, actuator targets holding the pose.

        ``home`` may hold joint1..joint3 (rad, missing ones stay 0) and
        ``gripper`` (aperture in m, default: closed).  Velocities are zero
        and the object stands where the file (or overrides) put it.  The arm's
        targets are the pose in position drive, 0 rad/s in velocity drive.
        """
        _check_home(home)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._pose_arm(home)
        mujoco.mj_forward(m, d)
        self._stale = False
        if self._object_id is not None:
            self._object_rest_z = float(d.xpos[self._object_id][2])

    def place_arm(self, home: Mapping[str, float]) -> None:
        """The experimenter puts the robot at ``home`` at rest, mid-run (a new trial's start pose).

        Like ``reset`` but keeping the clock, the object and the model: the base goes back
        to x = 0 (the pose is meant relative to the world, where the object stands), every
        robot joint stops, and the actuator targets are set as ``reset`` sets them.
        """
        _check_home(home)
        d = self.data
        d.qpos[self._base_qadr] = 0.0
        for j in HELD_JOINTS:
            d.qpos[self._qadr[j]] = 0.0
        d.qvel[self._robot_dofs] = 0.0
        d.qacc_warmstart[:] = 0.0
        self._pose_arm(home)
        mujoco.mj_forward(self.model, d)
        self._stale = False

    def _pose_arm(self, home: Mapping[str, float]) -> None:
        """Set joint1-3, the fingers and their actuator targets for ``home`` (no forward pass).

        Position drive: the targets are the pose, so the servos hold it. Velocity drive: the
        targets are speeds, and 0 holds the pose still.
        """
        m, d = self.model, self.data
        velocity = self.drive == "velocity"
        for j in ARM_JOINTS:
            angle = float(home.get(j, 0.0))
            d.qpos[self._qadr[j]] = angle
            d.ctrl[self._motor_ids[j]] = 0.0 if velocity else angle
        aperture = float(home.get("gripper", self.geometry.closed_gap))
        half = min(max(aperture / 2.0, self.geometry.closed_gap / 2.0), self.geometry.max_aperture / 2.0)
        for j in FINGER_JOINTS:
            d.qpos[self._qadr[j]] = half
        d.ctrl[self._motor_ids["gripper"]] = aperture
        for i in range(m.nu):  # actuators with activation dynamics start settled
            if m.actuator_actadr[i] >= 0:
                d.act[m.actuator_actadr[i]] = d.ctrl[i]

    def object_mass(self) -> float | None:
        """The target object's mass (kg) as the physics has it now (None: no object)."""
        return None if self._object_id is None else float(self.model.body_mass[self._object_id])

    def set_object_mass(self, mass: float) -> None:
        """The experimenter hands over an object of another mass (same shape), at run time.

        The inertia scales with the mass (same shape, uniform density), and the model's
        constants that depend on masses (the constraint solver's inverse weights) are
        recomputed, so the physics is that of a world compiled with this mass.
        """
        if self._object_id is None:
            raise KeyError(f"world has no body {OBJECT_BODY!r} whose mass could change")
        if not (math.isfinite(mass) and mass > 0.0):
            raise ValueError(f"mass: expected a number > 0 (kg), got {mass!r}")
        m, obj = self.model, self._object_id
        m.body_inertia[obj] *= mass / float(m.body_mass[obj])
        m.body_mass[obj] = mass
        mujoco.mj_setConst(m, mujoco.MjData(m))  # a scratch state: mj_setConst overwrites the one it is given
        self._stale = True

    def take_object_away(self) -> None:
        """The experimenter takes the object out of the robot's world (out of sight, far to the side)."""
        self._place_object([0.0, VISION_RANGE * 3, 0.5])

    def replace_object(self, dx: float = 0.0) -> None:
        """The experimenter puts the object back where it started (shifted dx along x), at rest (a new trial)."""
        if self._object_id is None:
            return
        m = self.model
        joint = m.body_jntadr[self._object_id]
        if joint < 0:
            return
        pose = np.array(m.qpos0[m.jnt_qposadr[joint] : m.jnt_qposadr[joint] + 7])
        pose[0] += dx
        self._place_object(pose)

    def _place_object(self, pose: Any) -> None:
        """Set the object's free joint (position, and orientation if given) and stop it."""
        m, d = self.model, self.data
        joint = m.body_jntadr[self._object_id]
        qadr, vadr = m.jnt_qposadr[joint], m.jnt_dofadr[joint]
        d.qpos[qadr : qadr + len(pose)] = pose
        d.qvel[vadr : vadr + 6] = 0.0
        mujoco.mj_forward(m, d)
        self._stale = False

    # ---------------------------------------------------------------- driving
    def apply(self, commands: Iterable[Mapping[str, Any]]) -> None:
        """Set actuator targets from ``[{"motor": name, "value": v}, ...]`` in order.

        Unknown motors raise KeyError naming the known ones, non-finite values
        raise ValueError: a bad command must not silently corrupt the physics.
        joint1-3 take an angle (rad) in position drive, a speed (rad/s) in velocity drive.
        The gripper's command value is the fingers' travel from closed (aperture minus
        the closed gap), the value Eq. 10 sends "to the grippers" after subtracting the gap.
        """
        for cmd in commands:
            name, value = self._command(cmd)
            if name == "gripper":
                value += self.geometry.closed_gap
            self.data.ctrl[self._motor_ids[name]] = value

    def step(self) -> None:
        """Advance one physics step (one tick), sensors off (``MjWorld._physics_step``)."""
        self._physics_step()

    # ---------------------------------------------------------------- reading
    def aperture(self) -> float:
        """Distance between the inner finger faces (m)."""
        qpos = self.data.qpos
        return float(sum(qpos[a] for a in self._finger_qadr))

    def sensors(self) -> dict[str, Any]:
        """The Table 2 sensors as plain JSON-like values.

        wrist_force is in the wrist site frame, which equals the world frame
        when the hand points straight down (at rest it reads about +m*g on z,
        the weight of the last segment).  Read from one copy of the sensor data,
        at addresses looked up when the world was built.
        """
        self._refresh()
        sd: list[float] = self.data.sensordata.tolist()
        left, right = self._finger_adr
        touch_left, touch_right = self._touch_adr
        beam = _in_range(sd[self._beam_adr], self._beam_cutoff)
        return {
            "joints": {j: sd[adr] for j, adr in self._joint_adr},
            "aperture": sd[left] + sd[right],
            "wrist_force": sd[self._wrist_slice],
            "touch": {"left": sd[touch_left], "right": sd[touch_right]},
            "beam": beam if beam < 0.0 else max(beam - self._beam_inset, 0.0),
            "ir": {name: _in_range(sd[adr], cutoff) for name, adr, cutoff in self._ir_adr},
            "vision": {"objects": self._seen_objects()},
        }

    def _seen_objects(self) -> list[dict[str, Any]]:
        """What the agent's vision reports of the target: its size and horizontal distance from the hand.

        The dissertation's dorsal stream senses the object's true width (chapter 4, Eq. 10);
        this is that sense. Noise and delay come from the declared "vision" sensor spec.
        """
        if self._object_id is None:
            return []
        d = self.data
        if self._object_size is None:  # an object body without the object geom
            self.model.geom(OBJECT_GEOM)  # raises KeyError naming it
        hand = d.site_xpos[self._grip_site]
        centre = d.xpos[self._object_id]
        offset = centre[:2] - hand[:2]
        if math.sqrt(offset.dot(offset)) > VISION_RANGE:  # np.linalg.norm's own computation
            return []
        width, height = self._object_size  # type: ignore[misc]
        return [{
            "id": "object",
            "width": width,
            "height": height,
            "distance": float(centre[0] - hand[0]),
        }]

    def truth(self) -> dict[str, Any]:
        """Ground truth for experiments (never seen by the agent)."""
        self._refresh()
        d = self.data
        site_xpos = d.site_xpos
        out: dict[str, Any] = {
            "tips": [site_xpos[s].tolist() for s in self._tip_sites],
            "hand": site_xpos[self._grip_site].tolist(),
            "joint3": d.xanchor[self._joint3_id].tolist(),
            "base": d.xpos[self._base_id].tolist(),
            "aperture": self.aperture(),
            "object": None,
            "object_rise": 0.0,
            "object_held": False,
            "object_lifted": False,
        }
        if self._object_id is None:
            return out
        pos = d.xpos[self._object_id].tolist()
        rise = pos[2] - self._object_rest_z
        supported, fingers = self._object_contacts()
        out.update(
            object=pos,
            object_rise=rise,
            object_held=len(fingers) == 2,
            object_lifted=(not supported) and rise > LIFT_THRESHOLD,
        )
        return out

    def joint_angles(self) -> dict[str, float]:
        """The exact joint1-3 angles (rad), keyed like the sensors' ``joints``: ground truth."""
        qpos = self.data.qpos
        return {j: float(qpos[self._qadr[j]]) for j in ARM_JOINTS}

    def _object_contacts(self) -> tuple[bool, set[int]]:
        """(touches anything outside the arm, finger geoms it touches).

        The active contacts' geom pairs come out as one array (``contact.geom``);
        a contact counts when either geom belongs to the object, and then by the kind
        of the other geom: a finger, another part of the arm, or anything else (which
        supports it).  Plain lists: on a handful of contacts they beat numpy's calls.
        """
        obj = self._object_id
        body, kind = self._geom_body, self._geom_kind
        supported = False
        fingers: set[int] = set()
        for g1, g2 in self.data.contact.geom.tolist():
            if body[g1] == obj:
                other = g2
            elif body[g2] == obj:
                other = g1
            else:
                continue
            what = kind[other] if other >= 0 else _OUTSIDE
            if what == _FINGER:
                fingers.add(other)
            elif what == _OUTSIDE:
                supported = True
        return supported, fingers
