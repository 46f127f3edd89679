"""The push world: chapter 6's two-wheeled robot, three boxes and a walled arena, in MuJoCo.

The same interface ``SimCore`` uses of ``GripWorld`` (``reset``, ``apply``, ``step``,
``sensors``, ``truth``, ``time``, ``motors``, ``geometry``), for another robot: every
physical constant lives in ``sim/worlds/push.xml``. What this module adds is how the
sensors are read: each distance sensor is a fan of rangefinder rays (``ray_<sensor>_<i>``)
and reads the nearest hit; the bump sensor is a latched switch: 1 if the bumper touched
something (its touch site above ``BUMP_FORCE`` now, or a contact of the bumper geom in any
physics step since the last reading: pushing a box, the contact opens and closes from one
millisecond to the next, and a bumper switch's latch does not flicker with it); the
stuck sensor (``StuckSensor``) compares the robot's pose between consecutive frames.
The reduction of distances to NEAR and FAR is sensory memory's (declared detectors).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from sim.world import MjWorld, _in_range

#: The eight distance sensors (chapter 6: four on the front, two on each side, orthogonal).
DISTANCE_SENSORS: tuple[str, ...] = (
    "front_left",
    "front_center_left",
    "front_center_right",
    "front_right",
    "left_front",
    "left_back",
    "right_front",
    "right_back",
)
#: The two motors: target wheel speeds, rad/s (positive rolls forward).
WHEELS: tuple[str, str] = ("left_wheel", "right_wheel")
#: The robot's body (free joint of the same name) and the boxes' bodies (free joints alike).
ROBOT_BODY = "robot"
BOX_PREFIX = "box_"
#: Bumper contact force (N) from which the bump sensor reads 1.
BUMP_FORCE = 0.01
#: The stuck sensor's tolerances between two consecutive frames: location (m) and rotation (rad).
STUCK_DISTANCE = 0.001
STUCK_ANGLE = math.radians(0.5)

#: What the SMS's five commands send (left, right wheel speed, rad/s), measured over one
#: step of 50 ticks in a run of the same command (tests/sim/test_sim_push.py): forward
#: 10.3 mm (its second step from rest; 10.0 mm from the third on); the turns 13.0 and
#: 21.4 degrees in place (22.2 from the third step on). From rest the first step does less
#: (forward 6.0 mm, turns 9.4 and 10.7 degrees): the robot must first get up to speed.
COMMANDS: dict[str, tuple[float, float]] = {
    "forward": (10.0, 10.0),
    "left13": (-9.3, 9.3),
    "right13": (9.3, -9.3),
    "left22": (-16.0, 16.0),
    "right22": (16.0, -16.0),
}


@dataclass(frozen=True)
class WheeledGeometry:
    """The robot's dimensions read from the compiled model (JSON-like via ``as_dict``)."""

    body_radius: float  # m
    body_height: float  # m
    wheel_radius: float  # m
    axle_track: float  # m, between the wheels' mid-planes
    sensor_range: float  # m, the distance sensors' cutoff

    def as_dict(self) -> dict[str, Any]:
        """JSON-like form (for publishing the geometry to other modules)."""
        return asdict(self)


def yaw_of(quat: Iterable[float]) -> float:
    """Heading (rad, about +z) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class StuckSensor:
    """Chapter 6's stuck sensor: 1 when location and rotation are unchanged since the last frame.

    ``read(pose)`` is called once per sensor frame with the robot's (x, y, yaw); the first
    frame has nothing to compare with and reads 0.
    """

    def __init__(self, distance: float = STUCK_DISTANCE, angle: float = STUCK_ANGLE) -> None:
        self.distance = distance
        self.angle = angle
        self._last: tuple[float, float, float] | None = None

    def read(self, pose: tuple[float, float, float]) -> int:
        """1 if ``pose`` is within the tolerances of the previous frame's pose, else 0."""
        last, self._last = self._last, pose
        if last is None:
            return 0
        moved = math.hypot(pose[0] - last[0], pose[1] - last[1])
        turned = abs(math.remainder(pose[2] - last[2], math.tau))
        return int(moved <= self.distance and turned <= self.angle)


class AdvanceSensor:
    """How far the robot went forward since the last frame (m, along its heading then; backward < 0).

    Chapter 6's rewards are about "forward movement" (line 1319); this is its measured reading (the
    wheels' odometry, exact here), beside the commanded one (the forward command went out). ``read(pose)``
    is called once per sensor frame with the robot's (x, y, yaw); the first frame reads 0.
    """

    def __init__(self) -> None:
        self._last: tuple[float, float, float] | None = None

    def read(self, pose: tuple[float, float, float]) -> float:
        """The displacement since the previous frame's pose, projected on that pose's heading (m)."""
        last, self._last = self._last, pose
        if last is None:
            return 0.0
        return (pose[0] - last[0]) * math.cos(last[2]) + (pose[1] - last[1]) * math.sin(last[2])


def build_push_model(mjcf_path: str | Path, boxes: list[list[float]] | None = None) -> mujoco.MjModel:
    """The push world's model; with ``boxes`` its arena holds these boxes instead of the file's.

    Each box of ``boxes`` (its centre [x, y], m) is a body ``box_<k>`` with a free joint and one
    geom of the file's ``box`` class, resting on the floor; the experimenter's layout, so a
    scenario declares an arena without a world file of its own. Edits go through MjSpec.
    """
    if boxes is None:
        return mujoco.MjModel.from_xml_path(str(mjcf_path))
    spec = mujoco.MjSpec.from_file(str(mjcf_path))
    for body in [b for b in spec.worldbody.bodies if b.name.startswith(BOX_PREFIX)]:
        spec.delete(body)
    box = spec.find_default("box")
    if box is None:
        raise KeyError(f"{Path(mjcf_path).name}: no default class 'box' for the declared boxes")
    half = float(box.geom.size[2])
    for k, (x, y) in enumerate(boxes):
        body = spec.worldbody.add_body(name=f"{BOX_PREFIX}{k}", pos=[float(x), float(y), half])
        body.add_freejoint(name=f"{BOX_PREFIX}{k}")
        body.add_geom(box, name=f"{BOX_PREFIX}{k}")
    return spec.compile()


class PushWorld(MjWorld):
    """One MuJoCo world with the wheeled robot and the boxes, driven by named wheel speeds.

    ``step()`` advances exactly one physics step (one tick, 1 ms). Deterministic: same
    model, same reset, same commands -> same states.
    """

    def __init__(self, mjcf_path: str | Path, boxes: list[list[float]] | None = None) -> None:
        """Build the model (with ``boxes``, that layout of boxes: ``build_push_model``) and put everything at
        its initial configuration."""
        self.path = Path(mjcf_path)
        m = self.model = build_push_model(self.path, boxes)
        self.data = mujoco.MjData(m)
        self.motors: tuple[str, ...] = tuple(m.actuator(i).name for i in range(m.nu))
        if set(self.motors) != set(WHEELS):
            raise KeyError(f"{self.path.name}: expected the motors {list(WHEELS)}, got {list(self.motors)}")
        self._motor_ids = {name: i for i, name in enumerate(self.motors)}
        adr = {m.sensor(i).name: int(m.sensor_adr[i]) for i in range(m.nsensor)}
        cutoff = {m.sensor(i).name: float(m.sensor_cutoff[i]) for i in range(m.nsensor)}
        self._rays: list[tuple[str, list[tuple[int, float]]]] = []
        for sensor in DISTANCE_SENSORS:
            rays = sorted(name for name in adr if name.startswith(f"ray_{sensor}_"))
            if not rays:
                raise KeyError(f"{self.path.name}: no rangefinder rays ray_{sensor}_<i> for sensor {sensor!r}")
            self._rays.append((sensor, [(adr[r], cutoff[r]) for r in rays]))
        self._bump_adr = adr["bumper"]
        self._bumper = m.geom("bumper").id
        self._bumped = False  # the bumper touched something since the last reading
        self._robot = m.body(ROBOT_BODY).id
        self._robot_joint = m.body_jntadr[self._robot]
        self._boxes = [
            m.body(i).id for i in range(m.nbody) if m.body(i).name.startswith(BOX_PREFIX)
        ]
        self._init_stepping()
        self.geometry = self._read_geometry(min(c for _, rays in self._rays for _, c in rays))
        self.reset()

    def _read_geometry(self, sensor_range: float) -> WheeledGeometry:
        """Measure the robot from its geoms and wheel bodies."""
        m = self.model
        chassis = m.geom("chassis")
        wheel = m.geom("wheel_left")
        track = abs(float(m.body("wheel_left").pos[1] - m.body("wheel_right").pos[1]))
        return WheeledGeometry(
            body_radius=float(chassis.size[0]),
            body_height=float(2 * chassis.size[1]),
            wheel_radius=float(wheel.size[0]),
            axle_track=track,
            sensor_range=sensor_range,
        )

    # ------------------------------------------------------------------ setup
    def reset(self, home: Mapping[str, float] | None = None) -> None:
        """Everything back at the initial configuration, at rest, wheel targets 0 (``home`` unused)."""
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        self._stale = False
        self._bumped = False

    def restart(self) -> None:
        """The experimenter puts the robot and the boxes back at their start, at rest (a new trial).

        Keeps the clock: only positions, velocities, the wheels' targets and the solver's warm start.
        """
        m, d = self.model, self.data
        d.qpos[:] = m.qpos0
        d.qvel[:] = 0.0
        d.qacc_warmstart[:] = 0.0
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)
        self._stale = False
        self._bumped = False

    def place_box(self, index: int, x: float, y: float) -> None:
        """Put box ``index`` at (x, y) on the floor, upright and at rest (tests, experimenters)."""
        m, d = self.model, self.data
        joint = m.body_jntadr[self._boxes[index]]
        qadr, vadr = m.jnt_qposadr[joint], m.jnt_dofadr[joint]
        d.qpos[qadr : qadr + 7] = [x, y, float(m.qpos0[qadr + 2]), 1.0, 0.0, 0.0, 0.0]
        d.qvel[vadr : vadr + 6] = 0.0
        mujoco.mj_forward(m, d)
        self._stale = False

    def place_robot(self, x: float, y: float, yaw: float) -> None:
        """Put the robot at (x, y) facing ``yaw`` (rad), at rest (tests, experimenters)."""
        m, d = self.model, self.data
        qadr, vadr = m.jnt_qposadr[self._robot_joint], m.jnt_dofadr[self._robot_joint]
        z = float(m.qpos0[qadr + 2])
        d.qpos[qadr : qadr + 7] = [x, y, z, math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        d.qvel[vadr : vadr + 6] = 0.0
        mujoco.mj_forward(m, d)
        self._stale = False

    # ---------------------------------------------------------------- driving
    def apply(self, commands: Iterable[Mapping[str, Any]]) -> None:
        """Set wheel speed targets (rad/s) from ``[{"motor": name, "value": v}, ...]`` in order.

        Unknown motors raise KeyError naming the known ones, non-finite values ValueError.
        """
        for cmd in commands:
            name, value = self._command(cmd)
            self.data.ctrl[self._motor_ids[name]] = value

    def step(self) -> None:
        """Advance one physics step (one tick), sensors off (``_refresh`` reads them after it).

        The step's contacts (found before its integration) feed the bump sensor's latch.
        """
        self._physics_step()
        if not self._bumped:
            bumper = self._bumper
            self._bumped = any(bumper in pair for pair in self.data.contact.geom.tolist())

    # ---------------------------------------------------------------- reading
    def sensors(self) -> dict[str, Any]:
        """The distance and bump sensors as plain JSON-like values.

        ``distance``: per sensor the nearest hit of its rays (m, from the body's front
        plane or side), -1 when none is within range. ``bump``: 1 if the bumper touches
        something now or touched it since the last reading (which clears the latch). The
        stuck sensor compares frames: ``SimCore`` adds it (``StuckSensor``).
        """
        self._refresh()
        sd: list[float] = self.data.sensordata.tolist()
        distance: dict[str, float] = {}
        for sensor, rays in self._rays:
            hits = [v for v in (_in_range(sd[a], c) for a, c in rays) if v >= 0.0]
            distance[sensor] = min(hits) if hits else -1.0
        bump = self._bumped or sd[self._bump_adr] > BUMP_FORCE
        self._bumped = False
        return {"distance": distance, "bump": int(bump)}

    def pose(self) -> tuple[float, float, float]:
        """The robot's (x, y, yaw): m, m, rad."""
        self._refresh()
        d = self.data
        x, y = (float(v) for v in d.xpos[self._robot][:2])
        return (x, y, yaw_of(d.xquat[self._robot]))

    def truth(self) -> dict[str, Any]:
        """Ground truth for experiments (never seen by the agent): robot [x, y, yaw], boxes [[x, y], ...]."""
        self._refresh()
        xpos = self.data.xpos
        return {
            "robot": list(self.pose()),
            "boxes": [[float(xpos[b][0]), float(xpos[b][1])] for b in self._boxes],
        }

    def box_positions(self) -> np.ndarray:
        """The boxes' centres (n x 2, m), a copy."""
        self._refresh()
        return np.array([self.data.xpos[b][:2] for b in self._boxes])
