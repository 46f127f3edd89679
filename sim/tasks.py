"""The experimenter's tasks: what happens to a world between the agent's commands, and what it reports.

A world (``GripWorld``, ``PushWorld``, ``FingerWorld``) knows its robot and its physics; a task
knows one chapter's protocol: when a trial starts and what it puts back, what a frame holds
beyond the robot's sensors, and the ground truth. This is dm_control's ``composer.Task`` split
(a task over its arena): ``SimCore`` steps the physics and reads the sensors, and drives any
task through the same three calls, so a new experiment is a new task and nothing else changes.

The scenario declares the task by its robot and the trials it enables (``task_name``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from sim.experimenter import STOP, LiftProtocol, LiftTrials, PrimingProtocol, TrialProtocol
from sim.finger_world import FingerWorld
from sim.kinematics import ik_hand_down
from sim.push_world import AdvanceSensor, PushWorld, StuckSensor
from sim.sensors import FINGER_GROUPS, GROUPS, PUSH_GROUPS
from sim.world import WORLDS_DIR, ArmGeometry, GripWorld, MjWorld

if TYPE_CHECKING:  # SimParams is the core's; the tasks only read it
    from sim.core import SimParams


class Task:
    """One experiment's protocol over one world: the interface ``SimCore`` drives.

    Built from the run's ``SimParams`` and the core's rng (the only randomness a task may use).
    ``begin_tick`` runs before each tick's commands (skipped ticks too), ``after_physics``
    after each physics step and before any reading, ``report`` on each sensing tick.
    """

    groups: ClassVar[tuple[str, ...]] = GROUPS  # the sensor groups of the task's robot
    world: MjWorld

    def begin_tick(self, tick: int) -> None:
        """The experimenter's part of ``tick``, before its commands: a trial may start."""

    def after_physics(self, tick: int) -> None:
        """After ``tick``'s physics step: what the experimenter watches for between readings."""

    def report(self, tick: int, frame: dict[str, Any], shown: list[str]) -> dict[str, Any]:
        """A sensing tick: add the task's readings to ``frame`` (and stimuli to ``shown``); the ground truth."""
        raise NotImplementedError


class _ArmTask(Task):
    """The arm's tasks (chapters 4-5): the grip world, the experimenter who may take the object away."""

    def __init__(self, params: SimParams, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng
        self.world = GripWorld(WORLDS_DIR / params.world, params.objects, params.arm)
        self.world.reset(self.start_pose())

    def start_pose(self) -> dict[str, float]:
        return self.params.home.as_dict()

    def begin_tick(self, tick: int) -> None:
        if tick == self.params.take_away_at:
            self.world.take_object_away()

    def arm_truth(self) -> dict[str, Any]:
        """The world's ground truth with the exact joint angles and the fingertips' midpoint.

        The midpoint is what the lift's feedback reports, so analyses compare like with like.
        """
        truth = self.world.truth()
        (lx, ly, lz), (rx, ry, rz) = truth["tips"]
        truth["tips_mid"] = [(lx + rx) / 2.0, (ly + ry) / 2.0, (lz + rz) / 2.0]
        truth["joints"] = self.world.joint_angles()
        return truth


class GripTask(_ArmTask):
    """Chapter 4: grip the object; with consecutive trials, it is put back once held long enough."""

    def __init__(self, params: SimParams, rng: np.random.Generator) -> None:
        super().__init__(params, rng)
        self.protocol = TrialProtocol(params.trials)

    def report(self, tick: int, frame: dict[str, Any], shown: list[str]) -> dict[str, Any]:
        truth = self.arm_truth()
        truth["trial"] = self.protocol.completed
        if self.protocol.observe_ticks(truth, self.params.sensing_period):
            jitter = self.params.trials.placement_jitter
            self.world.replace_object(float(self.rng.uniform(-jitter, jitter)) if jitter else 0.0)
            self.protocol.next_trial()
        return truth


class LiftTask(_ArmTask):
    """Chapter 5: lift an object of unknown mass, stop when told, then see where the hand is."""

    def __init__(self, params: SimParams, rng: np.random.Generator) -> None:
        self.lift = LiftProtocol(params.lift)
        super().__init__(params, rng)

    def start_pose(self) -> dict[str, float]:
        self.pose = lift_pose(self.world.geometry, self.params.lift)
        if self.world.object_mass() is None:
            world = self.params.world
            raise ValueError(f"lift.enabled: expected a world with an object to hand over, {world} has none")
        return self.pose

    def begin_tick(self, tick: int) -> None:
        """At a trial's start the arm goes to the start pose at rest, the object back to its place at rest,
        with the trial's mass; the agent's commands of that tick then apply."""
        if self.lift.begin(tick):
            self.world.set_object_mass(self.lift.mass)
            self.world.place_arm(self.pose)
            self.world.replace_object()
        super().begin_tick(tick)

    def report(self, tick: int, frame: dict[str, Any], shown: list[str]) -> dict[str, Any]:
        """The stop (into ``shown``), the feedback (into ``frame``) and the ground truth.

        The feedback is exact, the fingertips' midpoint from the truth: once it has said
        stop, the experimenter "turns the lights on" and the agent sees where its hand is.
        """
        truth = self.arm_truth()
        stop = self.lift.stop_shown(tick)
        if stop and STOP not in shown:
            shown.append(STOP)
        if self.lift.feedback_on(tick):
            x, _, z = truth["tips_mid"]
            frame["feedback"] = {"hand_x": x, "hand_z": z}
        truth.update(
            trial=self.lift.index, trial_start=self.lift.start, object_mass=self.world.object_mass(), stop_shown=stop
        )
        return truth


class PushTask(Task):
    """Chapter 6: the wheeled robot among boxes, put back at their initial configuration every trial.

    The frame adds the stuck sensor and the advance (exact: the pose against the previous
    frame's); the truth is the robot's pose, the boxes' positions and the trial.
    """

    groups = PUSH_GROUPS

    def __init__(self, params: SimParams, rng: np.random.Generator) -> None:
        self.push = params.push
        self.world = PushWorld(WORLDS_DIR / params.world, params.push.boxes)
        self._stuck = StuckSensor()
        self._advance = AdvanceSensor()

    def begin_tick(self, tick: int) -> None:
        if self.push.starts_at(tick):
            self.world.restart()

    def report(self, tick: int, frame: dict[str, Any], shown: list[str]) -> dict[str, Any]:
        pose = self.world.pose()
        frame["stuck"] = self._stuck.read(pose)
        frame["advance"] = self._advance.read(pose)
        truth = self.world.truth()
        truth["trial"] = self.push.trial_at(tick)
        return truth


class PrimingTask(Task):
    """Chapter 7: point at the red mask after a prime (Schmidt 2002's trials).

    The frame adds the places (exact constants); the truth is the trial, the finger's state,
    its distance to the target and the forces.
    """

    groups = FINGER_GROUPS

    def __init__(self, params: SimParams, rng: np.random.Generator) -> None:
        """With side "random" the trials' targets are drawn from ``rng`` here, before any noise."""
        self.world = FingerWorld(WORLDS_DIR / params.world, params.priming.arrival)
        self.protocol = PrimingProtocol(params.priming, rng)

    def begin_tick(self, tick: int) -> None:
        """At a trial's start the finger goes back to the fixation at rest, its forces 0; the screen shows the phase."""
        if self.protocol.begin(tick):
            self.world.restart()
        self.world.show(self.protocol.shown(tick))

    def after_physics(self, tick: int) -> None:
        """A finger within the arrival radius of the target has arrived.

        Checked after every physics step, sensing tick or not. The arrival begins the world's
        arrival period (line 1611), in which the finger slows to rest on the target; the trial ends
        when it rests, and the screen then shows only the fixation.
        """
        protocol = self.protocol
        if not protocol.awaits_arrival(tick) or protocol.target is None:
            return
        if protocol.arrived < 0 and self.world.distance(protocol.target) <= protocol.priming.arrival:
            protocol.arrive(tick)
            self.world.arrive_at(protocol.target)
        if protocol.arrived >= 0 and self.world.arrived():
            protocol.rest(tick)
            self.world.show(protocol.shown(tick))

    def report(self, tick: int, frame: dict[str, Any], shown: list[str]) -> dict[str, Any]:
        frame["places"] = self.world.places()
        truth = self.protocol.truth(tick)
        truth.update(self.world.truth())
        target = self.protocol.target
        truth["distance"] = self.world.distance(target) if target is not None else None
        return truth


#: The tasks a scenario can declare, by name.
TASKS: dict[str, type[Task]] = {"grip": GripTask, "lift": LiftTask, "push": PushTask, "priming": PrimingTask}


def task_name(params: SimParams) -> str:
    """The task a scenario declares: its robot's (wheeled: push, finger: priming); the arm's is lift when
    its lift trials are enabled, else grip."""
    if params.robot == "wheeled":
        return "push"
    if params.robot == "finger":
        return "priming"
    return "lift" if params.lift.enabled else "grip"


def make_task(params: SimParams, rng: np.random.Generator) -> Task:
    """The declared task over its world; the tasks that draw at random take the core's ``rng``."""
    return TASKS[task_name(params)](params, rng)


def lift_pose(geometry: ArmGeometry, lift: LiftTrials) -> dict[str, float]:
    """The lift's start pose: hand down, fingertips at ``lift.start``, gripper open to ``lift.aperture``."""
    try:
        q = ik_hand_down(geometry, *lift.start)
    except ValueError as exc:
        raise ValueError(f"lift.start: expected fingertips the arm can reach, {exc}") from None
    return {"joint1": q[0], "joint2": q[1], "joint3": q[2], "gripper": lift.aperture}
