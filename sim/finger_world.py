"""The finger-pointing world: chapter 7's screen, fixation point, two target places and a finger, in MuJoCo.

The same interface ``SimCore`` uses of ``PushWorld`` (``reset``/``restart``, ``apply``,
``step``, ``sensors``, ``truth``, ``time``, ``motors``, ``geometry``), for a third robot:
every physical constant lives in ``sim/worlds/point.xml``. What this module adds is the
agent's two motors, ``force_ur`` and ``force_dl``: each pulls the finger toward its place,
so their difference is the net force along the diagonal, clipped to the movement's maximal
total force and sent through the model's one actuator; the maximal total force itself, a
third motor ``force_limit`` the agent sets for its movement (the chapter's "maximal total
force", which sets a maximal speed, line 1605, and is tuned "dynamically" per movement,
line 1609), never above the model's ctrlrange, the finger's strongest; the *arrival period*
(line 1611); and the screen, which shows what the experimenter
(``sim.experimenter.PrimingProtocol``) puts on it: the fixation point, the red and green
disks (primes) and rings (masks) at the two places.

The arrival period is an engineering simulation, as the chapter says of its own ("not
biologically inspired"), and it lives in the world as it does in Dong's priming agent
(``PrimingEnvironment.processAction``: within ``ARRIVAL_BOUNDARY`` of the target the motors'
commands are ignored and the speed falls linearly in time, at the rate that brings it to
rest on the target). Once told to arrive at a place, the world does the same: from the
speed v0 and distance d0 the finger has then, its speed falls by v0^2 / (2 d0) a second
until it is at rest, on the place.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import mujoco

from sim.world import MjWorld

#: The two target places (sites of point.xml): up-right and down-left of the fixation, on a rising diagonal.
PLACES: tuple[str, str] = ("ur", "dl")
#: The agent's motors: a force (N, >= 0) toward each place, in the order of ``PLACES``.
MOTORS: tuple[str, str] = ("force_ur", "force_dl")
#: The motor that sets the movement's maximal total force (N, >= 0; above the ctrlrange it is the ctrlrange).
LIMIT = "force_limit"
#: The finger's body and slide joints, and the one actuator along the diagonal.
FINGER_BODY = "finger"
FINGER_JOINTS: tuple[str, str] = ("finger_x", "finger_y")
ACTUATOR = "diagonal"
FIXATION = "fixation"
#: What the screen can show, the keys of the ``display`` sensor group (chapter 7's Figure 25).
DISPLAY: tuple[str, ...] = (
    "fixation",
    "red_disk_ur",
    "green_disk_ur",
    "red_ring_ur",
    "green_ring_ur",
    "red_disk_dl",
    "green_disk_dl",
    "red_ring_dl",
    "green_ring_dl",
)


@dataclass(frozen=True)
class FingerGeometry:
    """The screen and the finger read from the compiled model (JSON-like via ``as_dict``).

    ``arrival`` is the experimenter's criterion (the finger has arrived within it of its
    target), given to the world, so whoever reads the geometry knows it too.
    """

    fixation: tuple[float, float]  # m, screen frame
    places: dict[str, tuple[float, float]]  # m, each place's centre ("ur", "dl")
    arrival: float  # m, the arrival radius around a place
    max_force: float  # N, the largest net force along the diagonal (the ctrlrange), whatever force_limit says
    finger_mass: float  # kg
    damping: float  # N s/m, on each slide joint: the top speed is max_force / damping

    def as_dict(self) -> dict[str, Any]:
        """JSON-like form (for publishing the geometry to other modules)."""
        d = asdict(self)
        d["fixation"] = list(self.fixation)
        d["places"] = {name: list(pos) for name, pos in self.places.items()}
        return d


def other(place: str) -> str:
    """The place opposite ``place``."""
    return PLACES[1] if place == PLACES[0] else PLACES[0]


class FingerWorld(MjWorld):
    """One MuJoCo world with the screen and the finger, driven by two named forces.

    ``step()`` advances exactly one physics step (one tick, 1 ms). Deterministic: same
    model, same reset, same commands -> same states. Commands hold until changed.
    """

    def __init__(self, mjcf_path: str | Path, arrival: float) -> None:
        """Build the model, check its diagonal actuator, and put the finger at the fixation at rest."""
        self.path = Path(mjcf_path)
        m = self.model = mujoco.MjModel.from_xml_path(str(self.path))
        self.data = mujoco.MjData(m)
        self.motors: tuple[str, ...] = (*MOTORS, LIMIT)
        # The motors index the commanded pair and the limit, not actuators: one actuator carries the pair's net.
        self._motor_ids = {name: i for i, name in enumerate(self.motors)}
        self._actuator = m.actuator(ACTUATOR).id
        joints = [m.joint(j).id for j in FINGER_JOINTS]
        self._qadr = [int(m.jnt_qposadr[j]) for j in joints]
        self._vadr = [int(m.jnt_dofadr[j]) for j in joints]
        self._origin = tuple(float(v) for v in m.body(FINGER_BODY).pos[:2])  # the finger's position at qpos 0
        self._init_stepping()
        self.geometry = self._read_geometry(arrival)
        self._check_diagonal()
        self._places = {name: self.geometry.places[name] for name in PLACES}
        self._commanded = [0.0, 0.0]
        self._limit = self.geometry.max_force
        self._arriving: _Arrival | None = None
        self._mass = self.geometry.finger_mass
        self._dt = float(m.opt.timestep)
        self._shown: frozenset[str] = frozenset({FIXATION})
        self.reset()

    def _read_geometry(self, arrival: float) -> FingerGeometry:
        """Measure the screen and the finger; the places are relative to the fixation point."""
        m = self.model
        fx, fy = (float(v) for v in m.site(FIXATION).pos[:2])
        places = {name: (float(m.site(name).pos[0]) - fx, float(m.site(name).pos[1]) - fy) for name in PLACES}
        low, high = (float(v) for v in m.actuator_ctrlrange[self._actuator])
        if not (m.actuator_ctrllimited[self._actuator] and 0.0 < high < math.inf and low == -high):
            raise ValueError(f"{self.path.name}: expected a symmetric ctrlrange on {ACTUATOR!r}, got {low}, {high}")
        damping = {float(m.dof_damping[v]) for v in self._vadr}
        if len(damping) != 1:
            raise ValueError(f"{self.path.name}: expected the same damping on {list(FINGER_JOINTS)}, got {damping}")
        return FingerGeometry(
            fixation=(fx, fy),
            places=places,
            arrival=arrival,
            max_force=high,
            finger_mass=float(m.body(FINGER_BODY).mass[0]),
            damping=damping.pop(),
        )

    def _check_diagonal(self) -> None:
        """The actuator's gear is the unit vector from the fixation to ur (so force_ur pulls straight at ur)."""
        ux, uy = self.geometry.places[PLACES[0]]
        norm = math.hypot(ux, uy)
        gear = [float(v) for v in self.model.actuator_gear[self._actuator]]
        if max(abs(a - b) for a, b in zip(gear, (ux / norm, uy / norm, 0.0, 0.0, 0.0, 0.0), strict=True)) > 1e-6:
            raise ValueError(f"{self.path.name}: expected the gear of {ACTUATOR!r} along fixation -> ur, got {gear}")
        dx, dy = self.geometry.places[PLACES[1]]
        if math.hypot(dx + ux, dy + uy) > 1e-9:
            raise ValueError(f"{self.path.name}: expected dl opposite ur about the fixation, got {(dx, dy)}")

    # ------------------------------------------------------------------ setup
    def reset(self, home: Mapping[str, float] | None = None) -> None:
        """The finger at the fixation at rest, both forces 0, the screen showing the fixation (``home`` unused)."""
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        self._stale = False
        self._free()
        self._shown = frozenset({FIXATION})

    def restart(self) -> None:
        """The experimenter puts the finger back at the fixation, at rest, its forces 0 (a new trial).

        Keeps the clock and the screen: only the position, the velocity, the commands and the solver's warm start.
        """
        m, d = self.model, self.data
        d.qpos[:] = m.qpos0
        d.qvel[:] = 0.0
        d.qacc_warmstart[:] = 0.0
        d.ctrl[:] = 0.0
        self._free()
        mujoco.mj_forward(m, d)
        self._stale = False

    def _free(self) -> None:
        """No command, the ctrlrange as the limit, no arrival period (a new trial, or a reset)."""
        self._commanded = [0.0, 0.0]
        self._limit = self.geometry.max_force
        self._arriving = None
        self.data.qfrc_applied[:] = 0.0

    def place_finger(self, x: float, y: float) -> None:
        """Put the finger at (x, y) on the screen (m, from the fixation), at rest (tests, experimenters)."""
        fx, fy = self.geometry.fixation
        ox, oy = self._origin
        d = self.data
        d.qpos[self._qadr[0]] = fx + x - ox
        d.qpos[self._qadr[1]] = fy + y - oy
        d.qvel[self._vadr] = 0.0
        mujoco.mj_forward(self.model, d)
        self._stale = False

    def arrive_at(self, place: str) -> None:
        """The arrival period begins: from now the speed falls linearly in time to rest on ``place``.

        The rate is v0^2 / (2 d0), from the speed and the distance now, so that the distance the
        finger still covers is d0 (``PrimingEnvironment``'s theta_K = -S0^2 / (2 d)). A second call
        changes nothing: the period runs until the finger rests, or until ``restart``.
        """
        if self._arriving is not None:
            return
        vx, vy = self.velocity()
        speed = math.hypot(vx, vy)
        distance = self.distance(place)
        if speed == 0.0 or distance == 0.0:
            self._arriving = _Arrival(place, (0.0, 0.0), 0.0, 0.0)
            return
        self._arriving = _Arrival(place, (vx / speed, vy / speed), speed, speed * speed / (2.0 * distance))

    def arriving(self) -> bool:
        """Whether the arrival period has begun (and the finger is not yet at rest)."""
        return self._arriving is not None and self._arriving.speed > 0.0

    def arrived(self) -> bool:
        """Whether an arrival period has brought the finger to rest."""
        return self._arriving is not None and self._arriving.speed == 0.0

    def show(self, shown: Iterable[str]) -> None:
        """The experimenter puts ``shown`` on the screen (names of ``DISPLAY``; everything else is off)."""
        names = frozenset(shown)
        unknown = names - set(DISPLAY)
        if unknown:
            raise KeyError(f"unknown display items {sorted(unknown)}; known: {list(DISPLAY)}")
        self._shown = names

    # ---------------------------------------------------------------- driving
    def apply(self, commands: Iterable[Mapping[str, Any]]) -> None:
        """Set the forces (N, >= 0) toward the places from ``[{"motor": name, "value": v}, ...]`` in order.

        ``force_limit`` sets the movement's maximal total force (N), up to the ctrlrange. Unknown
        motors raise KeyError naming the known ones; a negative or non-finite value ValueError
        naming the motor (a force toward a place only pulls: pushing away is the other motor's).
        The actuator then carries their net, clipped to the limit; in the arrival period it
        carries nothing, whatever is commanded (the commands are kept).
        """
        for cmd in commands:
            name, value = self._command(cmd)
            if value < 0.0:
                raise ValueError(f"motor {name!r}: expected a force >= 0 (N), got {value!r}")
            if name == LIMIT:
                self._limit = min(value, self.geometry.max_force)
            else:
                self._commanded[self._motor_ids[name]] = value
        self._drive()

    def _drive(self) -> None:
        limit = self._limit
        ur, dl = self._commanded
        self.data.ctrl[self._actuator] = 0.0 if self._arriving is not None else min(max(ur - dl, -limit), limit)

    def step(self) -> None:
        """Advance one physics step (one tick), sensors off (``MjWorld._physics_step``).

        In the arrival period the force that makes this step's speed fall by the period's rate
        is applied to the joints; with the implicit integrator's damping b it is
        m (v' - v) / dt + b v' per joint, v' the speed wanted after the step.
        """
        arrival = self._arriving
        if arrival is not None:
            self._drive()
            arrival.speed = max(0.0, arrival.speed - arrival.rate * self._dt)
            b, m, dt = self.geometry.damping, self._mass, self._dt
            velocity = self.velocity()
            for k, v_adr in enumerate(self._vadr):
                wanted = arrival.direction[k] * arrival.speed
                self.data.qfrc_applied[v_adr] = m * (wanted - velocity[k]) / dt + b * wanted
        self._physics_step()

    # ---------------------------------------------------------------- reading
    def position(self) -> tuple[float, float]:
        """The finger's (x, y) on the screen, m from the fixation.

        The slides' positions are the state itself (their axes are the screen's x and y), so
        no forward pass is needed after a step.
        """
        qpos = self.data.qpos
        fx, fy = self.geometry.fixation
        ox, oy = self._origin
        return (float(qpos[self._qadr[0]]) + ox - fx, float(qpos[self._qadr[1]]) + oy - fy)

    def velocity(self) -> tuple[float, float]:
        """The finger's (vx, vy), m/s."""
        qvel = self.data.qvel
        return (float(qvel[self._vadr[0]]), float(qvel[self._vadr[1]]))

    def distance(self, place: str) -> float:
        """From the finger to ``place``'s centre, m."""
        x, y = self.position()
        px, py = self._places[place]
        return math.hypot(x - px, y - py)

    def places(self) -> dict[str, float]:
        """The places' positions as exact constants: {ur_x, ur_y, dl_x, dl_y} (m, from the fixation)."""
        return {f"{name}_{axis}": pos[i] for name, pos in self._places.items() for i, axis in enumerate("xy")}

    def sensors(self) -> dict[str, Any]:
        """The finger's position and the screen as plain JSON-like values.

        ``finger``: {x, y} m from the fixation. ``display``: each item of ``DISPLAY``, 1.0 when
        shown, else 0.0. The places (exact constants) are ``places()``: ``SimCore`` adds them.
        """
        x, y = self.position()
        shown = self._shown
        return {"finger": {"x": x, "y": y}, "display": {name: 1.0 if name in shown else 0.0 for name in DISPLAY}}

    def shown(self) -> frozenset[str]:
        """What the screen shows now."""
        return self._shown

    def truth(self) -> dict[str, Any]:
        """Ground truth for experiments (never seen by the agent): finger, velocity, commanded, force.

        ``commanded`` [force_ur, force_dl] as last applied (N); ``force`` the net along the
        diagonal toward ur after clipping (N), what the actuator applies; ``limit`` the
        movement's maximal total force (N); ``arriving`` whether the arrival period has begun.
        """
        return {
            "finger": list(self.position()),
            "velocity": list(self.velocity()),
            "commanded": list(self._commanded),
            "force": float(self.data.ctrl[self._actuator]),
            "limit": self._limit,
            "arriving": self._arriving is not None,
        }


@dataclass
class _Arrival:
    """An arrival period: the place, the direction of travel, and the speed, falling by ``rate`` (m/s^2)."""

    place: str
    direction: tuple[float, float]
    speed: float  # m/s, the speed the finger is given now
    rate: float  # m/s^2
