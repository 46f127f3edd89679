"""The finger-pointing world: chapter 7's screen, fixation point, two target places and a finger, in MuJoCo.

The same interface ``SimCore`` uses of ``PushWorld`` (``reset``/``restart``, ``apply``,
``step``, ``sensors``, ``truth``, ``time``, ``motors``, ``geometry``), for a third robot:
every physical constant lives in ``sim/worlds/point.xml``. What this module adds is the
agent's two motors, ``force_ur`` and ``force_dl``: each pulls the finger toward its place,
so their difference is the net force along the diagonal, clipped to the model's maximal
force (the chapter's "maximal total force", which sets a maximal speed) and sent through
the model's one actuator; and the screen, which shows what the experimenter
(``sim.experimenter.PrimingProtocol``) puts on it: the fixation point, the red and green
disks (primes) and rings (masks) at the two places.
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
    max_force: float  # N, the largest net force along the diagonal (the actuator's ctrlrange)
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
        self.motors: tuple[str, ...] = MOTORS
        # The motors index the commanded pair, not actuators: one actuator carries their net.
        self._motor_ids = {name: i for i, name in enumerate(MOTORS)}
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
        self._commanded = [0.0, 0.0]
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
        self._commanded = [0.0, 0.0]
        mujoco.mj_forward(m, d)
        self._stale = False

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

        Unknown motors raise KeyError naming the known ones; a negative or non-finite value
        ValueError naming the motor (a force toward a place only pulls: pushing away is the
        other motor's). The actuator then carries their net, clipped to the maximal force.
        """
        for cmd in commands:
            name, value = self._command(cmd)
            if value < 0.0:
                raise ValueError(f"motor {name!r}: expected a force >= 0 (N), got {value!r}")
            self._commanded[self._motor_ids[name]] = value
        limit = self.geometry.max_force
        ur, dl = self._commanded
        self.data.ctrl[self._actuator] = min(max(ur - dl, -limit), limit)

    def step(self) -> None:
        """Advance one physics step (one tick), sensors off (``MjWorld._physics_step``)."""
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
        diagonal toward ur after clipping (N), what the actuator applies.
        """
        return {
            "finger": list(self.position()),
            "velocity": list(self.velocity()),
            "commanded": list(self._commanded),
            "force": float(self.data.ctrl[self._actuator]),
        }
