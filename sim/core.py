"""The pure simulator core: ticks in, message bodies out.

No networking, no wall clock, no global randomness: given the same
``SimParams``, seed and inputs, ``SimCore`` produces identical bodies, so runs
can be replayed and compared.  One tick is one physics step (1 ms in the
shipped worlds).  The runtime shell (``sim/main.py``) owns transport and
timing; this module only owns the world and what it reports.  It follows the
contract of ``services.runtime.core.Core``: the sim steps every tick
(period 1) and promises output only on sensing ticks.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from services.runtime.core import Core, ModuleParams
from sim.experimenter import LiftTrials, PrimingTrials, PushTrials, Stimulus, Trials, stimuli_at
from sim.sensors import SensorPipeline, SensorSuite
from sim.tasks import make_task
from sim.world import WORLD_VARIANTS, WORLDS_DIR, ArmDrive, ObjectOverrides

# Home pose: fingertips at x = 0.18 m, 0.10 m above the floor, 0.08 m behind
# the default object (x = 0.26 m), hand pointing straight down.  joint1 and
# joint3 come from the two-link inverse kinematics of the arm in arm.xml
# (sim.kinematics.ik_hand_down); joint2 closes Eq. 1 exactly.
_HOME_JOINT1 = 0.1248
_HOME_JOINT3 = 1.2404

#: The robots a world may hold: chapter 4-5's arm (``GripWorld``), chapter 6's wheeled robot (``PushWorld``),
#: chapter 7's pointing finger (``FingerWorld``).
ROBOTS: tuple[str, ...] = ("arm", "wheeled", "finger")
#: The wheeled robot's worlds in sim/worlds.
WHEELED_WORLDS: tuple[str, ...] = ("push.xml",)
#: The finger's worlds in sim/worlds.
FINGER_WORLDS: tuple[str, ...] = ("point.xml",)
#: Each robot but the arm and its worlds (the arm has every other world of sim/worlds).
ROBOT_WORLDS: dict[str, tuple[str, ...]] = {"wheeled": WHEELED_WORLDS, "finger": FINGER_WORLDS}
#: The trials only one robot can run: the field whose ``enabled`` declares them, and that robot.
ROBOT_TRIALS: tuple[tuple[str, str], ...] = (("push", "wheeled"), ("priming", "finger"))


@dataclass(frozen=True)
class HomePose:
    """Joint angles (rad) the arm starts at, and the starting aperture (m).

    The defaults satisfy Eq. 1 (joint1 + joint2 + joint3 = pi) and put the
    fingertips 0.10 m above the floor, 0.08 m behind the default object.
    ``gripper=None`` starts with the gripper closed (the model's gap).
    """

    joint1: float = _HOME_JOINT1  # rad
    joint2: float = math.pi - _HOME_JOINT1 - _HOME_JOINT3  # rad, Eq. 1
    joint3: float = _HOME_JOINT3  # rad
    gripper: float | None = None  # starting aperture, m (none: closed)

    def check(self) -> None:
        """Reject angles the physics cannot start from."""
        for name in ("joint1", "joint2", "joint3", "gripper"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                raise ValueError(f"{name}: expected a finite number, got {value!r}")

    def as_dict(self) -> dict[str, float]:
        """The form ``GripWorld.reset`` takes."""
        d = {"joint1": self.joint1, "joint2": self.joint2, "joint3": self.joint3}
        if self.gripper is not None:
            d["gripper"] = self.gripper
        return d


@dataclass(frozen=True)
class SimParams(ModuleParams):
    """Everything that defines a simulation run, apart from the seed.

    world: MJCF file relative to ``sim/worlds`` (default the grip world; see
    ``sim.world.WORLD_VARIANTS`` for the pedestal, barrier, small, none and
    wide variants).  sensing_period: ticks between sensor frames (10 ticks =
    10 ms).  home: starting pose (the lift's start pose instead when ``lift`` is
    enabled).  objects: overrides of the target object.  arm: how joint1-3 are
    driven (position servos, or velocity servos for the lift world).
    sensors: noise and delay per sensor group (default exact, immediate).
    lift: chapter 5's lift trials (off by default).
    robot: which robot the world holds, "arm" (chapter 4-5, the grip worlds), "wheeled"
    (chapter 6, ``world = "push.xml"``) or "finger" (chapter 7, ``world = "point.xml"``);
    declared, so a scenario says which body its mind has and the parameters that only mean
    something for another robot are rejected up front.
    push: chapter 6's box-pushing trials (wheeled robot only, off by default).
    priming: chapter 7's finger-pointing trials (robot "finger", ``world = "point.xml"``, off by default).
    period/phase (from ModuleParams) stay 1/0: the physics steps every tick.
    """

    world: str = "grip.xml"  # MJCF file in sim/worlds (grip, grip_pedestal, ...), or one beside the declaration
    sensing_period: int = 10  # ticks between sensor frames
    home: HomePose = HomePose()  # the pose the arm starts in
    objects: ObjectOverrides = ObjectOverrides()  # changes to the target object
    sensors: SensorSuite = SensorSuite()  # noise and delay per sensor group
    stimuli: list[Stimulus] = field(default_factory=list)  # the experimenter's schedule (none by default)
    trials: Trials = Trials()  # consecutive trials: the object put back after each grip
    take_away_at: int = -1  # tick the experimenter takes the object away (-1: never), e.g. once the grip began
    arm: ArmDrive = ArmDrive()  # joint1-3's drive: position servos (default) or velocity servos, gravity compensation
    lift: LiftTrials = LiftTrials()  # chapter 5's lift trials: start pose, masses, stop times, feedback
    robot: str = "arm"  # "arm" (grip and lift worlds, GripWorld), "wheeled" (push.xml) or "finger" (point.xml)
    push: PushTrials = PushTrials()  # chapter 6's box-pushing trials: the world put back every steps x step_ticks
    priming: PrimingTrials = PrimingTrials()  # chapter 7's finger-pointing trials: fixation, primes, blank, masks

    def check(self) -> None:
        """Reject parameters that would not run, naming the field."""
        super().check()
        if self.sensing_period < 1:
            raise ValueError(f"sensing_period: expected an integer >= 1, got {self.sensing_period}")
        if not (WORLDS_DIR / self.world).is_file():
            known = ", ".join(sorted(WORLD_VARIANTS.values()))
            raise ValueError(
                f"world: expected a file in sim/worlds ({known}) or beside the declaration, got {self.world!r}"
            )
        self.home.check()
        self.objects.check()
        self.sensors.check()
        for stimulus in self.stimuli:
            stimulus.check()
        self.trials.check()
        for name in ("arm", "lift", "push", "priming"):
            try:
                getattr(self, name).check()
            except ValueError as exc:
                raise ValueError(f"{name}.{exc}") from None
        if self.lift.enabled and self.trials.enabled:
            raise ValueError("lift.enabled: expected trials.enabled false: both protocols would put the object back")
        if self.lift.enabled and self.objects.absent:
            raise ValueError("lift.enabled: expected a world with an object to hand over, got objects.absent true")
        self._check_robot()

    def _check_robot(self) -> None:
        """The world and the parameters fit the declared robot."""
        if self.robot not in ROBOTS:
            raise ValueError(f"robot: expected one of {', '.join(ROBOTS)}, got {self.robot!r}")
        own = ROBOT_WORLDS.get(self.robot)
        others = [w for worlds in ROBOT_WORLDS.values() for w in worlds]
        # A user's world (a path beside its declaration) is the declared robot's: only sim/worlds' are known.
        shipped = not Path(self.world).is_absolute()
        fits = not shipped or (self.world in own if own is not None else self.world not in others)
        if not fits:
            expected = ", ".join(own) if own is not None else "a grip world (not " + ", ".join(others) + ")"
            raise ValueError(f"world: expected {expected} for robot {self.robot!r}, got {self.world!r}")
        for name, robot in ROBOT_TRIALS:
            if getattr(self, name).enabled and self.robot != robot:
                raise ValueError(f'{name}.enabled: expected robot "{robot}": these trials need its world')
        if own is None:
            return
        arm_only = {
            "home": self.home != HomePose(),
            "objects": self.objects != ObjectOverrides(),
            "trials.enabled": self.trials.enabled,
            "take_away_at": self.take_away_at >= 0,
            "arm": self.arm != ArmDrive(),
            "lift.enabled": self.lift.enabled,
        }
        for name, declared in arm_only.items():
            if declared:
                raise ValueError(f"{name}: expected the default for robot {self.robot!r}: it only applies to the arm")


def _body(message: Any) -> Mapping[str, Any]:
    """The body of a message object (``.body``), or of a plain mapping."""
    if hasattr(message, "body"):
        return message.body
    if isinstance(message, Mapping) and "body" in message:
        return message["body"]
    raise TypeError(f"motor input without a body: {message!r}")


class SimCore(Core):
    """Deterministic simulator: applies motor commands, steps, reports frames.

    ``step(tick, ...)`` simulates tick ``tick`` (the physics then stands at
    ``tick + 1`` ms).  Ticks must increase; if some are skipped, the physics
    is advanced through them first with the actuator targets held, so the
    simulated time always equals the tick count whatever the caller's
    scheduling.  What the experimenter does, and what the world is, belong to
    the declared task (``sim.tasks``): the core only steps and senses.
    """

    Params = SimParams
    params: SimParams

    def __init__(self, params: SimParams | None = None, seed: int = 0) -> None:
        """Build the declared task over its world, in its starting state."""
        params = params if params is not None else SimParams()
        params.check()
        super().__init__(params, seed)
        self.rejected: list[str] = []  # commands the robot has no motor for, dropped (most recent last)
        self.task = make_task(params, self.rng)
        self.world = self.task.world
        self._pipeline = SensorPipeline(params.sensors, self.rng, self.task.groups)
        self._next_tick = 0

    @property
    def geometry(self) -> dict[str, Any]:
        """The robot's dimensions read from the model (JSON-like), for the SMS."""
        return self.world.geometry.as_dict()

    def step(self, tick: int, inputs: Mapping[str, Sequence[Any]]) -> dict[str, list[dict[str, Any]]]:
        """Simulate ``tick``: the task's part of it, its motor commands in order, one physics step.

        Returns ``{"sensors": [body], "truth": [body]}`` on sensing ticks
        (``tick % sensing_period == 0``), else ``{}``.  Readings are taken
        after the step.
        """
        if tick < self._next_tick:
            raise ValueError(f"tick {tick} already simulated (next is {self._next_tick})")
        while self._next_tick < tick:
            self.task.begin_tick(self._next_tick)
            self._physics_step()
        self.task.begin_tick(tick)
        frame = self._apply_and_step(tick, inputs)
        if frame is None:
            return {}
        shown = stimuli_at(self.params.stimuli, tick)
        truth = self.task.report(tick, frame, shown)
        if shown:
            frame["stimuli"] = shown
        return {"sensors": [frame], "truth": [truth]}

    def _apply_and_step(self, tick: int, inputs: Mapping[str, Sequence[Any]]) -> dict[str, Any] | None:
        """Apply the tick's motor commands in order, take one physics step; the sensor frame if one is due."""
        for message in inputs.get("motor", []):
            for command in _body(message).get("commands", []):
                try:
                    self.world.apply([command])
                except (KeyError, ValueError) as exc:  # a valid message naming no motor of this robot
                    self.rejected.append(f"tick {tick}: {exc}")
        self._physics_step()
        if tick % self.params.sensing_period != 0:
            return None
        if not self._pipeline.needs_every_tick:
            self._pipeline.observe(self.world.sensors())
        return self._pipeline.emit()

    def _physics_step(self) -> None:
        """One physics step, then the task's watch (before any reading), then the delay buffers if they need it."""
        self.world.step()
        self.task.after_physics(self._next_tick)
        self._next_tick += 1
        if self._pipeline.needs_every_tick:
            self._pipeline.observe(self.world.sensors())

    def next_output_tick(self, tick: int) -> int:
        """The next tick after ``tick`` at which ``step`` may return anything."""
        period = self.params.sensing_period
        return (tick // period + 1) * period
