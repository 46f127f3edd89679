"""The Sensory Motor System's core (Dong 2016, ch. 4): selected behavior in, motor commands out.

The SMS's processes, each switchable by its parameters so that experiment conditions are
configurations:

- *MPT selection*: the selected behavior's action names a motor plan template, kept in
  Sensory Motor Memory (``memory.py``; the declared network files, found in ``networks/``,
  are stored there at start-up, and every template stored there is used);
- *specification* before execution binds the template's command values (the grip
  aperture, Eq. 10-11; ``specification.py``), turning the template into a motor plan; a
  numeric behavior binding named like a template value binds it too (e.g. ``release``);
- *online control*: the plan (a subsumption network run by ``subsumption.py``) steps once
  per SMS step on the latest dorsal data; its arm line's named moves are turned into joint
  targets by the kinematics of Eq. 1-9 (``kinematics.py``) from the SMS's own pose estimate
  (started from the sensed joints), its hand line's commands into a gripper target;
- *update* re-binds the aperture during execution;
- *sensorimotor learning* (ch. 6, ``learning.py``): a network's learning FSMs choose their
  commands by learned rewards, and the arrival of a conscious broadcast (``broadcast``) cues
  their reward updates (Eq. 20-22); what they choose and learn goes out on ``learning``, only
  for plans that have learning FSMs;
- a line a network declares with its own commands (e.g. ``wheels``) sends each command's
  motor map as motor commands; such a plan needs no arm estimate;
- the plan's own check points (the network's ``[expectation]`` table) mark it finished once
  it is back home (``final``), which ``restart`` reads; the agent's awareness of execution is
  not the SMS's: the expectation codelet that action selection makes with the behavior
  recognises the check points from what perception and the workspace hold;
- a behavior whose action is one of ``stop_actions`` stops the running plan: the arm holds
  still until a new behavior;
- *motor priming* (ch. 7, ``priming.py``): templates an expectation pre-selected
  (``priming.expected``) await their target; its onset in the dorsal stream, before any
  behavior, specifies a ready plan whose tension rises while it waits. The selected behavior
  starts every ready plan and gives its own a specified force; each plan's commands on a
  declared line are scaled by its power (tension plus that force) and the commands of all
  running plans on one motor add up. The movement ends when the behavior's own plan finds
  its ``final`` check point; what the plans' tensions are goes out on ``priming``.

``plans`` holds the motor plans by their template's name: without priming only the current
one (a newly selected template replaces it), with priming every ready and running plan of
the movement. ``pose`` is the SMS's estimate of the arm's joints. Sensory Motor Memory is
the file ``params.memory`` in the store directory the shell gives the core, or in memory when
it gives none; the core never picks a path itself.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from services.runtime import Core, Inputs, ModuleParams, Outputs

from .estimation import EstimationParams, Estimator, InternalModel, eta, kalman_filter_class
from .kinematics import MOVES, STEP, Arm, Pose, move
from .learning import Learner, LearningParams
from .memory import SensoryMotorMemory
from .network import Network, NetworkError, Vocabulary
from .network_reader import parse_network
from .priming import PrimingParams, Tension
from .specification import SpecificationParams, Specified, UpdateParams, specify, update
from .subsumption import MotorPlan, StepResult

NETWORKS = Path(__file__).resolve().parent / "networks"

#: The lines this SMS drives and the commands each takes (see the network files).
VOCABULARY: Vocabulary = {
    "arm": {name: 0 for name in MOVES},  # the named moves of Eq. 1-9
    "hand": {"open": 1, "close": 0, "hold": 0},  # open to an aperture (m), close, keep the last target
}


@dataclass(frozen=True)
class SmsParams(ModuleParams):
    """SMS parameters; the body model must match the world's arm (a test checks it).

    Each step of a motor plan moves the arm one 0.04 rad step, so ``period`` sets the arm's pace.
    """

    arm1: float = 0.155  # m, arm1L of Eq. 2-9
    arm2: float = 0.135  # m, arm2L of Eq. 2-9
    hand: float = 0.2  # m, joint3 to the fingertips
    base: tuple[float, float] = (0.033, 0.19)  # m, x and z of joint1 (for the fingertips' position)
    home: tuple[float, float, float] = (0.1248, 1.7763926535897931, 1.2404)  # rad, the world's home; Eq. 1 holds
    max_aperture: float = 0.0656  # m, the gripper's maximum opening (Fig. 15 a)
    templates: dict[str, str] = field(default_factory=dict)  # behavior action -> MPT name
    stop_actions: list[str] = field(default_factory=list)  # actions that stop the running plan
    networks: list[str] = field(default_factory=list)  # network files loaded into SMM (relative: in networks/)
    memory: str = "sms.sqlite"  # SMM's file name in the store directory the shell gives (none: kept in memory)
    specification: SpecificationParams = SpecificationParams()  # how the aperture is bound before execution
    update: UpdateParams = UpdateParams()  # re-binding the aperture during execution (off by default)
    restart: bool = False  # a behavior for a template whose plan finished (result gone) starts it again
    step: float = STEP  # rad, the joint3 step of one named move (Eq. 4-5)
    drive: str = "position"  # how the world's arm takes joint commands: "position" (targets, rad) or "velocity" (rad/s)
    velocity_gains: tuple[float, float, float] = (5.0, 4.0, 2.0)  # N m s/rad, velocity servos (as the world)
    believed_load: float = 0.0  # kg, the mass the internal model believes the hand carries (ch. 5: 0.2)
    estimation: EstimationParams = EstimationParams()  # the estimation process (ch. 5); "none" by default
    learning: LearningParams = LearningParams()  # ch. 6's condition for networks with learning FSMs (grip, lift: none)
    priming: PrimingParams = PrimingParams()  # ch. 7's extended SMS: expectation, ready plans, tension (off by default)
    values: dict[str, dict[str, float]] = field(default_factory=dict)  # template -> value -> its default here

    def check(self) -> None:
        """Reject declarations that cannot move the arm."""
        super().check()
        if self.arm1 <= 0 or self.arm2 <= 0 or self.hand <= 0:
            raise ValueError(f"arm1: expected positive lengths, got {self.arm1}, {self.arm2}, {self.hand}")
        if not self.memory or self.memory in (".", "..") or Path(self.memory).name != self.memory:
            raise ValueError(f"memory: expected a plain file name such as 'sms.sqlite', got {self.memory!r}")
        if abs(sum(self.home) - math.pi) > 1e-6:
            raise ValueError(f"home: expected joint angles with joint1 + joint2 + joint3 = pi, got {self.home!r}")
        if self.drive not in ("position", "velocity"):
            raise ValueError(f"drive: expected 'position' or 'velocity', got {self.drive!r}")
        if not 0 < self.step <= 0.2:
            raise ValueError(f"step: expected a joint step in (0, 0.2] rad, got {self.step!r}")
        if len(self.velocity_gains) != 3 or not all(g > 0 for g in self.velocity_gains):
            raise ValueError(f"velocity_gains: expected three positive gains, got {self.velocity_gains!r}")
        if not (math.isfinite(self.believed_load) and self.believed_load >= 0):
            raise ValueError(f"believed_load: expected a mass >= 0 kg, got {self.believed_load!r}")
        for name in ("specification", "update", "estimation", "learning", "priming"):
            try:
                getattr(self, name).check()
            except ValueError as exc:
                raise ValueError(f"{name}.{exc}") from None


@dataclass
class RunningPlan:
    """A motor plan in execution and what the SMS keeps beside it."""

    template: str
    behavior: dict[str, Any]
    plan: MotorPlan
    specified: Specified
    started: int  # tick
    stopped: bool = False
    finished: bool = False  # its check points found the final situation
    gripper: float | None = None  # the last gripper target sent
    last: StepResult | None = None  # the last online-control step
    last_tick: int | None = None
    estimator: Estimator | None = None  # the estimation process's state for this plan (started on its first step)
    eta: float = 1.0  # the learning rate read from the memory of errors when the plan started
    moves: int = 0  # steps in which the arm line moved the arm
    loaded: bool = False  # the internal model takes the believed load as carried (the plan's `carried` memory)
    halted: bool = False  # velocity drive: the zero speeds that stop the arm have been sent
    report: dict[str, Any] | None = None  # the estimate of this step, published on `estimate`
    tension: Tension | None = None  # ch. 7: the plan's tension (plans of an extended SMS only)
    ready: bool = False  # ch. 7: specified before any behavior (primed), waiting to run
    force: float = 0.0  # ch. 7: the force the behavior specified for its own plan (N), for the whole movement
    own: bool = False  # ch. 7: the selected behavior's own plan (its final check point ends the movement)

    name: str = ""  # its name among the plans: its template's, or (ch. 7) "<template>#k" for a template's k-th

    def __post_init__(self) -> None:
        self.name = self.name or self.template

    def power(self, tick: int) -> float:
        """What scales its commands on declared lines: 1, or (ch. 7) its tension's force, and for the
        behavior's own plan at least the behavior's force (Dong's ``pointingMPT.update``)."""
        if self.tension is None:
            return 1.0
        return max(self.tension.force(tick), self.force) if self.own else self.tension.force(tick)



@dataclass
class _Mix:
    """The motor commands of one step, as the running plans' emissions make them."""

    commands: list[dict[str, Any]] = field(default_factory=list)  # the SMS's own lines' commands, in order
    taken: dict[str, str] = field(default_factory=dict)  # line -> the module whose command got out on it
    summed: dict[str, float] = field(default_factory=dict)  # motor of a declared line -> every plan's, added up
    adding: dict[str, list[str]] = field(default_factory=dict)  # declared line -> the modules added on it

    def add(self, line: str, template: str, module: str, motors: Mapping[str, float], power: float) -> None:
        """A declared line's command: its motor values, times the plan's power, add to the others'."""
        adding = self.adding.setdefault(line, [])
        adding.append(f"{template}.{module}")
        self.taken[line] = module if len(adding) == 1 else "+".join(adding)
        for motor, value in motors.items():
            self.summed[motor] = self.summed.get(motor, 0.0) + value * power

class SmsCore(Core):
    """MPT selection, specification, online control and update."""

    Params = SmsParams
    params: SmsParams
    keeps_memory = True

    def __init__(self, params: SmsParams, seed: int, store_dir: Path | None = None) -> None:
        """`store_dir`: where Sensory Motor Memory persists (as ``store_dir / params.memory``); None: in memory."""
        params.check()
        super().__init__(params, seed)
        self.arm = Arm(params.arm1, params.arm2)
        if params.estimation.kind != "none":
            kalman_filter_class()  # imported at start-up, not at the first lift; only estimating scenarios pay
        self.home: Pose = tuple(params.home)  # type: ignore[assignment]
        self.memory = SensoryMotorMemory(":memory:" if store_dir is None else Path(store_dir) / params.memory)
        self.networks: dict[str, Network] = {}
        self.learner = Learner(params.learning, self.memory, self.rng)
        for name in params.networks:
            path = Path(name) if Path(name).is_absolute() else NETWORKS / name
            try:
                text = path.read_text()
            except OSError as exc:
                raise NetworkError(f"{path}: cannot read the network file: {exc.strerror}") from None
            network = parse_network(text, str(path), VOCABULARY)
            self.memory.put_template(network.name, text, str(path))
        for name, (text, source, _) in self.memory.templates().items():
            self.networks[name] = parse_network(text, source, VOCABULARY)
        self._set_values(params.values)
        for name in params.priming.expected:
            if name not in self.networks or self.networks[name].priming is None:
                have = ", ".join(n for n, net in self.networks.items() if net.priming is not None) or "none"
                raise ValueError(f"priming.expected: {name!r} is no template with a [priming] table (have: {have})")
        self.plans: dict[str, RunningPlan] = {}
        self.cues: dict[str, tuple[bool, ...]] = {}  # ch. 7: which of each pre-selected template's cues held last frame
        self.events: list[dict[str, Any]] = []  # ch. 7: what priming did this step (published on `priming`)
        self.pose: Pose | None = None
        self.dorsal: dict[str, Any] = {}
        self.width_tick: int | None = None
        self.frame_tick = 0  # the tick of the newest dorsal frame
        self.tick = 0

    # ----- the step ----------------------------------------------------------------------
    def _set_values(self, values: dict[str, dict[str, float]]) -> None:
        """The scenario's defaults for templates' values (``[sms] values``), over the network files' own.

        A value's default is what the unmodified controller uses (the specification and update may bind
        it later); a scenario sets it where a template's behavior has readings to choose between, such
        as what counts as chapter 6's "forward movement".
        """
        for template, table in values.items():
            network = self.networks.get(template)
            if network is None:
                raise ValueError(f"values.{template}: no such template (have: {', '.join(self.networks) or 'none'})")
            for name, value in table.items():
                if name not in network.values:
                    raise ValueError(f"values.{template}.{name}: not a value of {template} "
                                     f"(values: {', '.join(network.values) or 'none'})")
                if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)):
                    raise ValueError(f"values.{template}.{name}: expected a finite number, got {value!r}")
            self.networks[template] = replace(network, values={**network.values,
                                                                **{k: float(v) for k, v in table.items()}})

    def step(self, tick: int, inputs: Inputs) -> Outputs:
        self.tick = tick
        fresh = False
        for message in inputs.get("dorsal", []):
            self.dorsal = dict(message.body["values"])
            self.frame_tick = int(message.body.get("frame_tick", message.tick))
            fresh = True
            if "object_width" in self.dorsal:
                self.width_tick = self.frame_tick
            if self.params.priming.enabled:  # every frame may prime: a 10 ms prime is in one or two of them
                self._prime()
        if fresh:  # estimate the newest frame before anything acts on it
            for r in self.plans.values():
                self._estimate(r, self._sensed())
        for message in inputs.get("behavior", []):
            self._select(message.body)
        cued = bool(inputs.get("broadcast"))  # a conscious broadcast arrived: it cues the reward updates
        outputs = self._online_control(cued)
        if any(r.tension is not None for r in self.plans.values()) or self.events:
            self._report_priming(outputs)
        reports = [r.report for r in self.plans.values() if r.report is not None]
        for r in self.plans.values():
            r.report = None
        if reports:
            outputs["estimate"] = reports
        return outputs

    def _select(self, behavior: dict[str, Any]) -> None:
        """MPT selection: the behavior's action names the template; stop actions stop the plan."""
        action = behavior.get("action")
        if action in self.params.stop_actions:
            for running in self.plans.values():
                if not running.stopped:
                    self._stop(running)
            return
        template = self.params.templates.get(action)  # type: ignore[arg-type]
        if template is None or template not in self.networks:
            return  # not an action this SMS executes
        if self.networks[template].priming is not None:  # a template that can be primed (ch. 7)
            self._start_movement(template, behavior)
            return
        current = self.plans.get(template)
        if current is not None and not current.stopped and not (self.params.restart and self._done(current)):
            return  # already executing (or holding the result of) this template
        network = self.networks[template]
        specified = specify(
            self.params.specification,
            self.dorsal,
            self.width_tick,
            self.tick,
            behavior.get("bindings") or {},
            self.rng,
        )
        plan = MotorPlan(network, chooser=self.learner.chooser(template) if network.learning else None)
        plan.bind({k: v for k, v in specified.values.items() if k in network.values})  # what this template takes
        bound = {k: v for k, v in (behavior.get("bindings") or {}).items() if k in network.values}
        plan.bind({k: float(v) for k, v in bound.items() if isinstance(v, (int, float))})
        running = RunningPlan(template, dict(behavior), plan, specified, self.tick)
        estimation = self.params.estimation
        if estimation.kind == "memory":  # read once when the movement starts: eta is constant within it (line 1199)
            remembered = self.memory.errors(template)
            running.eta = eta(remembered.n, remembered.s, estimation.theta)
        self.plans = {template: running}
        self.pose = None  # re-read the sensed joints when the plan starts

    # ----- motor priming (ch. 7) -----------------------------------------------------------
    def _prime(self) -> None:
        """The newest frame may prime: the onset of a pre-selected template's cue specifies a ready plan.

        Every onset of an awaited target (a cue absent in the frame before) specifies one, while no
        movement runs (the SMS is not preparing what it is executing): the prime's disk and the mask's
        ring are two targets, so at the same place (consistent) as at opposite ones (inconsistent) two
        plans wait, each with its own tension. A ready plan no behavior started within ``wait_limit``
        ticks is given up.
        """
        p = self.params.priming
        moving = any(not r.ready and not r.stopped for r in self.plans.values())
        for name, r in list(self.plans.items()):
            if r.ready and self.tick - r.started > p.wait_limit:
                del self.plans[name]
                self.events.append({"event": "given_up", "plan": name, "tick": self.tick})
        for template in p.expected:
            network = self.networks[template]
            assert network.priming is not None
            inputs = network.input_values(self.dorsal)
            holding = network.priming.holding(inputs)
            before = self.cues.get(template, (False,) * len(holding))
            self.cues[template] = holding
            onsets = sum(now and not was for now, was in zip(holding, before, strict=True))
            for _ in range(onsets if not moving else 0):
                name = self._free_name(template)
                self.plans[name] = self._primed_plan(template, dict(inputs), True, name)
                event = {"event": "primed", "plan": name, "tick": self.tick, "frame_tick": self.frame_tick}
                self.events.append(event)

    def _free_name(self, template: str) -> str:
        """A name for a new plan of `template`: its own, else "<template>#k"; a stopped plan's name is free."""
        k = 1
        while True:
            name = template if k == 1 else f"{template}#{k}"
            held = self.plans.get(name)
            if held is None or held.stopped:
                return name
            k += 1

    def _primed_plan(
        self, template: str, inputs: dict[str, float], ready: bool, name: str, behavior: dict | None = None
    ) -> RunningPlan:
        """A plan of a pre-selected template, its values specified from `inputs`; tension 0 from now."""
        network = self.networks[template]
        plan = MotorPlan(network, chooser=self.learner.chooser(template) if network.learning else None)
        values = network.priming.values(inputs) if network.priming is not None else {}
        plan.bind(values)
        reason = "primed: the awaited target appeared" if ready else "at the behavior's arrival"
        specified = Specified(values, "dorsal", reason, None)
        running = RunningPlan(template, dict(behavior or {}), plan, specified, self.tick)
        running.tension = Tension(self.params.priming.tension, self.tick)
        running.ready = ready
        running.name = name
        return running

    def _start_movement(self, template: str, behavior: dict[str, Any]) -> None:
        """The selected behavior starts every ready plan and gives its own plan the specified force.

        With no ready plan of its own template (nothing primed it, as always in the original
        SMS) the behavior's plan is specified now from the target in view and starts at once,
        with no tension; with the target not in view (the template's cue does not hold) there is
        nothing to specify it from, and the behavior is not executed. A behavior arriving while a
        movement runs changes nothing.
        """
        if any(not r.ready and not r.stopped for r in self.plans.values()):
            return  # already executing
        ready = [r for r in self.plans.values() if r.ready and r.template == template]
        # Its own is the newest: the behavior was recruited by the target in view now (the mask), line 1559.
        own = max(ready, key=lambda r: r.started) if ready else None
        if own is None:
            network = self.networks[template]
            inputs = network.input_values(self.dorsal)
            assert network.priming is not None
            if not network.priming.fires(inputs):
                self.events.append({"event": "unspecified", "plan": template, "tick": self.tick})
                return
            name = self._free_name(template)
            own = self._primed_plan(template, inputs, False, name, behavior)
            self.plans[name] = own
        own.behavior = dict(behavior)
        own.own = True
        force = (behavior.get("bindings") or {}).get("force")
        valid = isinstance(force, (int, float)) and not isinstance(force, bool) and math.isfinite(force) and force >= 0
        own.force = float(force) if valid else self.params.priming.force
        for name, r in list(self.plans.items()):
            if r.stopped:
                del self.plans[name]
                continue
            assert r.tension is not None
            r.tension.start(self.tick)
            r.ready = False
            r.started = self.tick
            self.events.append({"event": "started", "plan": name, "tick": self.tick, "tension": r.tension.at_start,
                                "force": r.force, "power": r.power(self.tick), "own": r.own})

    def _report_priming(self, outputs: Outputs) -> None:
        """This step's priming message: every plan's state, tension and power, and what happened."""
        plans = [
            {
                "plan": name,
                "state": "stopped" if r.stopped else "ready" if r.ready else "running",
                "created": r.tension.created,
                "started": r.tension.started,
                "tension": r.tension.value(self.tick),
                "force": r.force,
                "power": r.power(self.tick),
                "own": r.own,
            }
            for name, r in self.plans.items()
            if r.tension is not None and not r.stopped
        ]
        if plans or self.events:
            outputs["priming"] = [{"plans": plans, "events": self.events}]
        self.events = []

    def _stop(self, running: RunningPlan) -> None:
        """Stop a plan; what it estimated against what the experimenter shows goes to the memory of errors.

        The memory is updated at the end of every trial "based on the error between the estimated
        hand location and the actual hand location" (line 1200): the actual one is the hand's height
        that the experimenter shows once it has said stop (``feedback_hand_z``), the estimated one
        the fingertips' height from the estimated joints of the same frame.
        """
        running.stopped = True
        if running.estimator is None:
            return
        hand = self._hand(running.estimator.state)
        seen = self.dorsal.get("feedback_hand_z")
        stop: dict[str, Any] = {"moves": running.moves, "hand": list(hand), "seen": None, "error": None}
        if isinstance(seen, (int, float)) and math.isfinite(seen):
            error = hand[1] - float(seen)
            after = self.memory.remember_error(running.template, error)
            stop.update(seen=float(seen), error=error, memory={"n": after.n, "s": after.s, "type": after.type})
        if running.report is None:
            running.report = self._report(running, self._sensed())
        running.report["stop"] = stop

    @staticmethod
    def _done(running: RunningPlan) -> bool:
        """Finished, and its result gone (nothing held any more: a new trial)."""
        return running.finished and running.plan.memory.get("held", 0.0) == 0.0

    # ----- estimation (ch. 5) ----------------------------------------------------------------
    def _sensed(self) -> Pose | None:
        """The sensed joints 1-3 of the latest dorsal frame, if it has them."""
        try:
            return (float(self.dorsal["joint1"]), float(self.dorsal["joint2"]), float(self.dorsal["joint3"]))
        except (KeyError, TypeError, ValueError):
            return None

    def _estimate(self, running: RunningPlan, sensed: Pose | None) -> None:
        """One estimation step of a plan: start it on the sensed joints, or predict and correct."""
        if running.stopped:
            return
        if running.estimator is None:
            if sensed is None:
                return
            running.estimator = Estimator(self.params.estimation, sensed, running.eta, self._internal_model())
        else:
            running.estimator.step(sensed, running.loaded)
        running.last_tick = self.tick
        self.pose = running.estimator.state
        running.report = self._report(running, sensed)

    def _internal_model(self) -> InternalModel | None:
        """The velocity servos as the SMS believes them (none with position servos: they reach their targets)."""
        p = self.params
        if p.drive != "velocity":
            return None
        return InternalModel(self.arm, p.estimation.servos, p.velocity_gains, self._dt(), p.believed_load)

    def _dt(self) -> float:
        """Seconds per SMS step (1 tick = 1 ms)."""
        return self.params.period * 0.001

    def _hand(self, pose: Pose) -> tuple[float, float]:
        """The fingertips' position (x, z; m) for joints `pose`, by Eq. 2 and 6."""
        p = self.params
        a1, _, a3 = pose
        return (p.base[0] + self.arm.distance(a1, a3), p.base[1] + self.arm.height(a1, a3) - p.hand)

    def _report(self, running: RunningPlan, sensed: Pose | None) -> dict[str, Any]:
        """The estimate message of this step: sensed, predicted and estimated joints, the hand, eta."""
        est = running.estimator
        assert est is not None
        return {
            "frame_tick": self.frame_tick,
            "plan": running.template,
            "estimation": self.params.estimation.kind,
            "eta": running.eta,
            "sensed": None if sensed is None else list(sensed),
            "predicted": list(est.predicted),
            "estimate": list(est.state),
            "gain": list(est.gain),
            "hand": list(self._hand(est.state)),
            "moves": running.moves,
            "stopped": running.stopped,
        }

    # ----- online control --------------------------------------------------------------------
    def _online_control(self, cued: bool = False) -> Outputs:
        """One online-control step of every running plan on the latest dorsal data.

        `cued`: a conscious broadcast arrived since the last step; each learning FSM whose
        choice got out before this step is credited with the step's data (its state y and
        reward r now), and its Q updated (ch. 6).
        """
        running = [r for r in self.plans.values() if not r.stopped and not r.ready]
        if not running:
            return self._halt()
        if not self.dorsal:
            return {}
        outputs: Outputs = {}
        mix = _Mix()
        learning: list[dict[str, Any]] = []
        for r in running:
            if not self._prepare(r):
                continue
            credited = dict(r.plan.pending) if cued else {}  # the choices that got out before this step
            result = r.plan.step(self._inputs())
            r.last = result
            if r.plan.network.learning:
                learning.append(self._learn(r, credited, cued))
            self._route(r, result, mix)
            r.finished = r.finished or "final" in result.found
            r.loaded = r.plan.memory.get("carried", 0.0) > 0.0
        if any(r.own and r.finished for r in running):  # ch. 7: the behavior's plan arrived: the movement ends
            return self._end_movement(running, outputs)
        limit = self.params.priming.movement_limit
        if any(r.own and self.tick - r.started > limit for r in running):  # it never saw its arrival: give it up
            return self._end_movement(running, outputs, "abandoned")
        commands = mix.commands + [{"motor": motor, "value": float(value)} for motor, value in mix.summed.items()]
        commands += self._limit(running)
        if commands:
            plan = ",".join(r.template for r in running)
            module = mix.taken.get("arm") or next(iter(mix.taken.values()))  # the arm's module, else the hand's
            outputs["motor"] = [{"commands": commands, "plan": plan, "module": module, "modules": mix.taken}]
        if learning:
            outputs["learning"] = learning
        return outputs

    def _prepare(self, r: RunningPlan) -> bool:
        """Bring a running plan up to this step: its estimate, its gripper, the update process's values.

        False if it cannot step yet (an arm plan with no estimate of the joints).
        """
        arm = "arm" in r.plan.network.lines  # only the arm's moves need the estimated joints
        if arm and r.estimator is None:
            self._estimate(r, self._sensed())
        elif arm and r.last_tick != self.tick:  # no new frame this step: the internal model alone
            self._estimate(r, None)
        if arm and r.estimator is None:
            return False
        if r.gripper is None:
            r.gripper = float(self.dorsal.get("aperture", 0.0))
        if r.plan.steps > 0:  # the update process acts during execution, after the specification
            p = self.params
            updated = update(p.update, p.specification, self.dorsal, self.width_tick, self.tick, r.plan.steps)
            r.plan.bind({k: v for k, v in updated.items() if k in r.plan.network.values})
        return True

    def _route(self, r: RunningPlan, result: StepResult, mix: _Mix) -> None:
        """Send a plan's emissions on: on a declared line every plan's command adds up, weighted by the
        plan's power (ch. 7); on one of the SMS's own lines the first plan's command wins."""
        for line, emission in result.out.items():
            if emission is not None and line in r.plan.network.commands:
                motors = r.plan.network.commands[line][emission.verb]
                mix.add(line, r.template, emission.module, motors, r.power(self.tick))
                continue
            if emission is None or line in mix.taken:
                continue
            mix.taken[line] = emission.module
            if line == "arm":
                mix.commands += self._move(r, emission.verb)
            elif line == "hand":
                r.gripper = self._gripper(emission.verb, emission.args, r.gripper)
                mix.commands.append({"motor": "gripper", "value": r.gripper})

    def _limit(self, running: list[RunningPlan]) -> list[dict[str, Any]]:
        """The movement's maximal total force, which its own plan sets (ch. 7): none if its template has no limit."""
        own = next((r for r in running if r.own and r.last is not None), None)
        spec = own.plan.network.priming if own is not None else None
        if own is None or own.last is None or spec is None or spec.limit is None:
            return []
        strayed = own.last.env.get(spec.limit.strayed, 0.0)
        value = spec.limit.newtons * self.params.priming.limit(strayed if math.isfinite(strayed) else 0.0)
        return [{"motor": spec.limit.motor, "value": value}]

    def _end_movement(self, running: list[RunningPlan], outputs: Outputs, event: str = "ended") -> Outputs:
        """Every plan of the movement stops, and their motors are sent 0 (ch. 7).

        A movement is abandoned when its own plan has not seen its arrival within
        ``priming.movement_limit`` ticks (its frames came too late: the arrival went by between two
        of them), so that one lost trial does not hold up every one after it.
        """
        for r in running:
            r.stopped = True
            self.events.append({"event": event, "plan": r.name, "tick": self.tick, "own": r.own})
        outputs.update(self._halt())
        return outputs

    def _learn(self, running: RunningPlan, credited: dict[str, Any], cued: bool) -> dict[str, Any]:
        """The reward updates a broadcast cued (one per FSM with a credited choice) and this step's choices."""
        plan = running.plan
        updates = []
        for fsm, choice in credited.items():
            updates.append(self.learner.update(running.template, plan, fsm, choice))
            if plan.pending.get(fsm) is choice:  # credited; a new choice that got out this step waits
                del plan.pending[fsm]
        p = self.params.learning
        choices = [
            {"fsm": c.module, "state": c.state, "command": c.command, "explored": c.explored, "out": c.out}
            for c in plan.chosen.values()
        ]
        return {
            "plan": running.template,
            "mode": p.mode,
            "beta": p.beta if isinstance(p.beta, str) else float(p.beta),
            "cued": cued,
            "choices": choices,
            "updates": updates,
        }

    def _move(self, running: RunningPlan, verb: str) -> list[dict[str, Any]]:
        """Motor command generation from the estimate: one named move (Eq. 1-9) as joint commands."""
        assert running.estimator is not None and self.pose is not None
        target = move(self.arm, self.pose, verb, self.home, self.params.step)
        motion = tuple(t - x for t, x in zip(target, self.pose, strict=True))
        running.estimator.commanded(motion)  # the efference copy
        if any(abs(m) > 1e-12 for m in motion):
            running.moves += 1
        return self._joint_commands(target, motion)

    def _joint_commands(self, target: Pose, motion: tuple[float, ...]) -> list[dict[str, Any]]:
        """Position drive: the target angles; velocity drive: the speeds that cover the motion in a step."""
        if self.params.drive == "velocity":
            dt = self._dt()
            return [{"motor": f"joint{i + 1}", "value": float(m / dt)} for i, m in enumerate(motion)]
        return [{"motor": f"joint{i + 1}", "value": float(a)} for i, a in enumerate(target)]

    def _halt(self) -> Outputs:
        """A stopped plan's motors are sent 0 once: in velocity drive the arm's joints (position servos keep
        their targets), and every motor of the lines the network declares (e.g. the wheels' speeds)."""
        halting = [r for r in self.plans.values() if r.stopped and r.halted is False]
        arm = halting if self.params.drive == "velocity" else []
        declared = [r for r in halting if r.plan.network.commands]
        if not arm and not declared:
            return {}
        commands: list[dict[str, Any]] = []
        modules: dict[str, str] = {}
        if arm:
            commands += [{"motor": f"joint{i + 1}", "value": 0.0} for i in range(3)]
            modules["arm"] = "stop"
        for r in [*arm, *declared]:
            r.halted = True
        for r in declared:
            for line, table in r.plan.network.commands.items():
                motors = dict.fromkeys(motor for command in table.values() for motor in command)
                commands += [{"motor": motor, "value": 0.0} for motor in motors]
                modules[line] = "stop"
        plan = (arm or declared)[0].template
        return {"motor": [{"commands": commands, "plan": plan, "module": "stop", "modules": modules}]}

    def _gripper(self, verb: str, args: tuple[float, ...], last: float) -> float:
        if verb == "open":
            value = args[0]
            return float(min(max(value, 0.0), self.params.max_aperture)) if math.isfinite(value) else last
        if verb == "close":
            return 0.0
        return last  # hold: the fingers stay where they were sent

    def _inputs(self) -> dict[str, Any]:
        """The dorsal values and what the SMS derives from them: fingertip position and distance from home."""
        d = dict(self.dorsal)
        p = self.params
        try:
            a1, a2, a3 = float(d["joint1"]), float(d["joint2"]), float(d["joint3"])
        except (KeyError, TypeError, ValueError):
            return d
        d["tip_x"] = p.base[0] + self.arm.distance(a1, a3)
        d["tip_z"] = p.base[1] + self.arm.height(a1, a3) - p.hand
        d["home_error"] = max(abs(a - h) for a, h in zip((a1, a2, a3), self.home, strict=True))
        return d

    def stop(self) -> None:
        self.memory.close()

    # ----- for experiments and tests --------------------------------------------------------
    def running(self, template: str = "grip") -> RunningPlan | None:
        """The current plan of a template (running, finished or stopped), if any."""
        return self.plans.get(template)
