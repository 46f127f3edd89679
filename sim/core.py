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
from sim.experimenter import (
    STOP,
    LiftProtocol,
    LiftTrials,
    PrimingProtocol,
    PrimingTrials,
    PushTrials,
    Stimulus,
    TrialProtocol,
    Trials,
    stimuli_at,
)
from sim.finger_world import FingerWorld
from sim.kinematics import ik_hand_down
from sim.push_world import AdvanceSensor, PushWorld, StuckSensor
from sim.sensors import FINGER_GROUPS, PUSH_GROUPS, SensorPipeline, SensorSuite
from sim.world import WORLD_VARIANTS, WORLDS_DIR, ArmDrive, ArmGeometry, GripWorld, ObjectOverrides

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
                raise ValueError(f"{name}.enabled: expected robot \"{robot}\": these trials need its world")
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
    scheduling.
    """

    Params = SimParams
    params: SimParams

    def __init__(self, params: SimParams | None = None, seed: int = 0) -> None:
        """Build the world from ``params`` and reset it to the home pose."""
        params = params if params is not None else SimParams()
        params.check()
        super().__init__(params, seed)
        self.rejected: list[str] = []  # commands the robot has no motor for, dropped (most recent last)
        self._wheeled = params.robot == "wheeled"
        self._priming: PrimingProtocol | None = None  # the finger's experimenter (robot "finger" only)
        if self._wheeled:
            self._init_wheeled(params)
            return
        if params.robot == "finger":
            self._init_finger(params)
            return
        self.world = GripWorld(WORLDS_DIR / params.world, params.objects, params.arm)
        lift = params.lift
        self._lift_pose = _lift_pose(self.world.geometry, lift) if lift.enabled else None
        if lift.enabled and self.world.object_mass() is None:
            raise ValueError(f"lift.enabled: expected a world with an object to hand over, {params.world} has none")
        self.world.reset(self._lift_pose or params.home.as_dict())
        self._pipeline = SensorPipeline(params.sensors, self.rng)
        self._next_tick = 0
        self._protocol = TrialProtocol(params.trials)
        self._lift = LiftProtocol(lift)

    def _init_wheeled(self, params: SimParams) -> None:
        """Chapter 6's world: the wheeled robot and the boxes at their initial configuration."""
        self.world = PushWorld(WORLDS_DIR / params.world, params.push.boxes)
        self._lift_pose = None
        self._pipeline = SensorPipeline(params.sensors, self.rng, PUSH_GROUPS)
        self._stuck = StuckSensor()
        self._advance = AdvanceSensor()
        self._next_tick = 0

    def _init_finger(self, params: SimParams) -> None:
        """Chapter 7's world: the finger at rest at the fixation, the experimenter's trials scheduled.

        With side "random" the trials' targets are drawn from the core's rng here, before any noise.
        """
        self.world = FingerWorld(WORLDS_DIR / params.world, params.priming.arrival)
        self._lift_pose = None
        self._pipeline = SensorPipeline(params.sensors, self.rng, FINGER_GROUPS)
        self._priming = PrimingProtocol(params.priming, self.rng)
        self._next_tick = 0

    @property
    def geometry(self) -> dict[str, Any]:
        """Arm dimensions read from the model (JSON-like), for the SMS."""
        return self.world.geometry.as_dict()

    def step(self, tick: int, inputs: Mapping[str, Sequence[Any]]) -> dict[str, list[dict[str, Any]]]:
        """Simulate ``tick``: apply its motor commands in order, one physics step.

        Returns ``{"sensors": [body], "truth": [body]}`` on sensing ticks
        (``tick % sensing_period == 0``), else ``{}``.  Readings are taken
        after the step.
        """
        if tick < self._next_tick:
            raise ValueError(f"tick {tick} already simulated (next is {self._next_tick})")
        if self._wheeled:
            return self._step_wheeled(tick, inputs)
        if self._priming is not None:
            return self._step_finger(tick, inputs)
        while self._next_tick < tick:
            self._begin_tick(self._next_tick)
            self._physics_step()
        self._begin_tick(tick)
        if tick == self.params.take_away_at:
            self.world.take_object_away()
        frame = self._apply_and_step(tick, inputs)
        if frame is None:
            return {}
        truth = self._truth()
        shown = stimuli_at(self.params.stimuli, tick)
        if self._lift_pose is not None:
            self._add_lift(tick, frame, truth, shown)
        else:
            truth["trial"] = self._protocol.completed
        if shown:
            frame["stimuli"] = shown
        if self._protocol.observe_ticks(truth, self.params.sensing_period):
            jitter = self.params.trials.placement_jitter
            self.world.replace_object(float(self.rng.uniform(-jitter, jitter)) if jitter else 0.0)
            self._protocol.next_trial()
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

    def _step_wheeled(self, tick: int, inputs: Mapping[str, Sequence[Any]]) -> dict[str, list[dict[str, Any]]]:
        """``step`` for the push world: a trial may start, the commands apply, one physics step.

        The frame holds the distance and bump sensors (noise and delay as declared), the stuck
        sensor and the advance (exact: the pose against the previous frame's); the truth the robot's
        pose, the boxes' positions and the trial.
        """
        push = self.params.push
        while self._next_tick < tick:
            if push.starts_at(self._next_tick):
                self.world.restart()
            self._physics_step()
        if push.starts_at(tick):
            self.world.restart()
        frame = self._apply_and_step(tick, inputs)
        if frame is None:
            return {}
        pose = self.world.pose()
        frame["stuck"] = self._stuck.read(pose)
        frame["advance"] = self._advance.read(pose)
        shown = stimuli_at(self.params.stimuli, tick)
        if shown:
            frame["stimuli"] = shown
        truth = self.world.truth()
        truth["trial"] = push.trial_at(tick)
        return {"sensors": [frame], "truth": [truth]}

    def _step_finger(self, tick: int, inputs: Mapping[str, Sequence[Any]]) -> dict[str, list[dict[str, Any]]]:
        """``step`` for the finger world: the experimenter's part of the tick, the commands, one physics step.

        The frame holds the finger and the display (noise and delay as declared) and the places
        (exact constants); the truth the trial, the finger's state, its distance to the target
        and the forces.
        """
        while self._next_tick < tick:
            self._begin_finger(self._next_tick)
            self._physics_step()
        self._begin_finger(tick)
        frame = self._apply_and_step(tick, inputs)
        if frame is None:
            return {}
        frame["places"] = self.world.places()
        shown = stimuli_at(self.params.stimuli, tick)
        if shown:
            frame["stimuli"] = shown
        protocol = self._priming
        assert protocol is not None
        truth = protocol.truth(tick)
        truth.update(self.world.truth())
        truth["distance"] = self.world.distance(protocol.target) if protocol.target is not None else None
        return {"sensors": [frame], "truth": [truth]}

    def _begin_finger(self, tick: int) -> None:
        """The experimenter's part of a tick, before its commands: a trial may start, the screen shows the phase.

        At a trial's start the finger goes back to the fixation at rest, its forces 0; the
        agent's commands of that tick then apply.
        """
        protocol = self._priming
        assert protocol is not None
        if protocol.begin(tick):
            self.world.restart()
        self.world.show(protocol.shown(tick))

    def _end_on_arrival(self, tick: int) -> None:
        """After ``tick``'s physics step: a finger within the arrival radius of the target has arrived.

        Checked after every physics step, sensing tick or not. The arrival begins the world's
        arrival period (line 1611), in which the finger slows to rest on the target; the trial ends
        when it rests, and the screen then shows only the fixation.
        """
        protocol = self._priming
        if protocol is None or not protocol.awaits_arrival(tick) or protocol.target is None:
            return
        if protocol.arrived < 0 and self.world.distance(protocol.target) <= protocol.priming.arrival:
            protocol.arrive(tick)
            self.world.arrive_at(protocol.target)
        if protocol.arrived >= 0 and self.world.arrived():
            protocol.rest(tick)
            self.world.show(protocol.shown(tick))

    def _truth(self) -> dict[str, Any]:
        """The world's ground truth with the exact joint angles and the fingertips' midpoint.

        The midpoint is what the lift's feedback reports, so analyses compare like with like.
        """
        truth = self.world.truth()
        (lx, ly, lz), (rx, ry, rz) = truth["tips"]
        truth["tips_mid"] = [(lx + rx) / 2.0, (ly + ry) / 2.0, (lz + rz) / 2.0]
        truth["joints"] = self.world.joint_angles()
        return truth

    def _begin_tick(self, tick: int) -> None:
        """The experimenter's part of a tick, before its commands: a lift trial may start.

        At a trial's start the arm goes to the start pose at rest, the object back to its
        place at rest, with the trial's mass; the agent's commands of that tick then apply.
        """
        if self._lift_pose is None or not self._lift.begin(tick):
            return
        self.world.set_object_mass(self._lift.mass)
        self.world.place_arm(self._lift_pose)
        self.world.replace_object()

    def _add_lift(self, tick: int, frame: dict[str, Any], truth: dict[str, Any], shown: list[str]) -> None:
        """The lift's stop (into ``shown``), feedback (into ``frame``) and ground truth at ``tick``.

        The feedback is exact, the fingertips' midpoint from the truth: once it has said
        stop, the experimenter "turns the lights on" and the agent sees where its hand is.
        """
        lift = self._lift
        stop = lift.stop_shown(tick)
        if stop and STOP not in shown:
            shown.append(STOP)
        if lift.feedback_on(tick):
            x, _, z = truth["tips_mid"]
            frame["feedback"] = {"hand_x": x, "hand_z": z}
        truth.update(
            trial=lift.index,
            trial_start=lift.start,
            object_mass=self.world.object_mass(),
            stop_shown=stop,
        )

    def _physics_step(self) -> None:
        """One physics step, then the finger's arrival (before any reading), then the delay buffers if they need it."""
        self.world.step()
        if self._priming is not None:
            self._end_on_arrival(self._next_tick)
        self._next_tick += 1
        if self._pipeline.needs_every_tick:
            self._pipeline.observe(self.world.sensors())

    def next_output_tick(self, tick: int) -> int:
        """The next tick after ``tick`` at which ``step`` may return anything."""
        period = self.params.sensing_period
        return (tick // period + 1) * period


def _lift_pose(geometry: ArmGeometry, lift: LiftTrials) -> dict[str, float]:
    """The lift's start pose: hand down, fingertips at ``lift.start``, gripper open to ``lift.aperture``."""
    try:
        q = ik_hand_down(geometry, *lift.start)
    except ValueError as exc:
        raise ValueError(f"lift.start: expected fingertips the arm can reach, {exc}") from None
    return {"joint1": q[0], "joint2": q[1], "joint3": q[2], "gripper": lift.aperture}
