"""The one engine that runs subsumption networks declared as data (Dong 2016, ch. 4, Fig. 2-4, 10, 11; App. A, B).

What a network file declares is in `network.py`; `network_reader.py` reads one.

Each step of a motor plan (an MPT instance with its values bound) every module runs once
on the same data, then the wires and nodes resolve, so each line gets at most one command:
the choice function of the motor plan. Conditions and command arguments are expressions of
``expressions.py`` (no Python eval); every name is checked when the file is loaded, and
every error names the file and the key.

Within a module step: tracked variables are recomputed, the current state's transitions are
tried in order and the first whose condition holds fires (its ``set`` updates apply in
order; a ``to`` enters that state, resetting ``steps_in_state``, even when it is the same
state); then the command of the state the module is now in is its output. Built-in names:
``steps_in_state`` (steps the module has been in its state before this one) and ``steps``
(steps of the plan before this one).

A learning FSM's state features are evaluated every step (after its transitions), so the
plan knows each FSM's state x (``observed``) whether or not it is choosing; its choice is
*credited* (``pending``) only when its command got out on the line: the reward is about the
agent's movement ("during forward movement"), which a suppressed choice did not make. The
reward expression reads, besides the module's names, ``did_<command>`` (1 if the credited
choice was that command, else 0), and is evaluated on the module's data of the latest step.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .network import LearnSpec, Network


# ----------------------------------------------------------------------------- running
@dataclass(frozen=True)
class Emission:
    """One command a module sends out: the verb and its evaluated arguments."""

    module: str
    line: str
    verb: str
    args: tuple[float, ...] = ()


@dataclass
class Choice:
    """A learning FSM's choice at one step: in state x (``state``) it chose ``command``.

    ``explored``: a random (exploratory) choice rather than a greedy one; ``out``: its command
    got out on the line (only such choices are credited by the reward update).
    """

    module: str
    state: str
    command: str
    explored: bool = False
    out: bool = False


#: A learning FSM's chooser: (module, its LearnSpec, state x, its data) -> (command index, explored).
Chooser = Callable[[str, LearnSpec, str, Mapping[str, float]], tuple[int, bool]]


@dataclass
class ModuleState:
    """A module's short-term state inside a running motor plan."""

    state: str
    steps_in_state: int = 0
    vars: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class StepResult:
    """What one step of a motor plan produced."""

    out: dict[str, Emission | None]  # line -> the command that got out (at most one per line)
    emissions: dict[str, Emission | None]  # module -> its own output this step (before the nodes)
    env: dict[str, float]  # inputs, values, signals and memory of this step
    found: tuple[str, ...] = ()  # expectation check points found this step


class MotorPlan:
    """A motor plan: a network whose values are bound, running by online control.

    ``bind`` is how specification (before the first step) and update (between steps)
    set command values; ``step`` is one online-control step on the latest dorsal data.
    """

    def __init__(
        self, network: Network, values: Mapping[str, float] | None = None, chooser: Chooser | None = None
    ) -> None:
        """`chooser`: how learning FSMs choose (the SMS's learned rewards); needed when the network has them."""
        self.network = network
        self.chooser = chooser
        self.observed: dict[str, str] = {}  # learning FSM -> its state x at the latest step
        self.data: dict[str, dict[str, float]] = {}  # learning FSM -> its data (env and vars) at the latest step
        self.chosen: dict[str, Choice] = {}  # learning FSM -> its choice at the latest step (if it chose)
        self.pending: dict[str, Choice] = {}  # learning FSM -> its latest choice that got out, not yet credited
        self.values: dict[str, float] = dict(network.values)
        if values:
            self.bind(values)
        self.steps = 0
        self.memory: dict[str, float] = {name: start for name, start, _ in network.memory}
        self.modules = {name: ModuleState(spec.initial, 0, dict(spec.vars)) for name, spec in network.modules.items()}
        codelet = network.expectation
        self.codelet_vars: dict[str, float] = dict(codelet.vars) if codelet else {}
        self.points: dict[str, bool] = {p: False for p, _ in codelet.points} if codelet else {}  # found yet

    def bind(self, values: Mapping[str, float]) -> None:
        """Bind command values (KeyError for a value the template does not have)."""
        for name, value in values.items():
            if name not in self.values:
                raise KeyError(f"{self.network.name} has no value {name!r}; values: {', '.join(self.values)}")
            self.values[name] = float(value)

    def environment(self, dorsal: Mapping[str, Any]) -> dict[str, float]:
        """Inputs (dorsal data or their defaults), bound values, signals and memory for one step.

        Each call advances the memory by one step.
        """
        env = self.network.input_values(dorsal)
        env.update(self.values)
        for name, expr in self.network.signals:
            env[name] = expr(env)
        env.update(self.memory)
        for name, _, expr in self.network.memory:
            self.memory[name] = env[name] = expr(env)
        return env

    def step(self, dorsal: Mapping[str, Any]) -> StepResult:
        """Run every module once, resolve the wires and nodes, check the expectation."""
        env = self.environment(dorsal)
        self.chosen = {}
        emissions = {name: self._run_module(name, env) for name in self.network.modules}
        outputs: dict[str, Emission | None] = dict(emissions)
        feeds = self.network.feeds
        for n in self.network.order:
            lower, higher = outputs[feeds[f"{n}.lower"]], outputs[feeds[f"{n}.higher"]]
            if self.network.nodes[n].kind == "suppress":
                outputs[n] = higher if higher is not None else lower
            else:
                outputs[n] = None if higher is not None else lower
        out = {line: outputs[feeds[f"out.{line}"]] for line in self.network.lines}
        for name, choice in self.chosen.items():
            emission = emissions[name]
            if emission is not None and out.get(emission.line) is emission:
                choice.out = True
                self.pending[name] = choice
        found = self._check(env)
        self.steps += 1
        return StepResult(out, emissions, env, found)

    def _run_module(self, name: str, env: dict[str, float]) -> Emission | None:
        spec = self.network.modules[name]
        ms = self.modules[name]
        local = dict(env)
        local.update(ms.vars)
        local["steps_in_state"] = float(ms.steps_in_state)
        local["steps"] = float(self.steps)
        for var, expr in spec.track:
            ms.vars[var] = local[var] = expr(local)
        for t in spec.states[ms.state].transitions:
            if t.when.truth(local):
                for var, expr in t.sets:
                    ms.vars[var] = local[var] = expr(local)
                if t.to is not None:
                    ms.state = t.to
                    ms.steps_in_state = 0
                    local["steps_in_state"] = 0.0
                break
        ms.steps_in_state += 1
        state = spec.states[ms.state]
        command = state.command
        if spec.learn is not None:
            key = spec.learn.key(local)
            self.observed[name] = key
            self.data[name] = local
            if state.learn:
                if self.chooser is None:
                    raise RuntimeError(f"{self.network.source}: module {name} learns; the plan needs a chooser")
                index, explored = self.chooser(name, spec.learn, key, local)
                command = spec.learn.commands[index]
                self.chosen[name] = Choice(name, key, command.verb, explored)
        if command is None:
            return None
        return Emission(name, spec.line, command.verb, tuple(a(local) for a in command.args))

    def reward(self, module: str, choice: Choice) -> float:
        """A learning FSM's immediate reward for `choice` on its data of the latest step (``did_<verb>``)."""
        spec = self.network.modules[module].learn
        assert spec is not None
        local = dict(self.data.get(module, {}))
        for verb in spec.verbs:
            local[f"did_{verb}"] = 1.0 if verb == choice.command else 0.0
        return spec.reward(local)

    def _check(self, env: dict[str, float]) -> tuple[str, ...]:
        codelet = self.network.expectation
        if codelet is None:
            return ()
        local = dict(env)
        local.update(self.codelet_vars)
        local["steps"] = float(self.steps)
        for var, expr in codelet.track:
            self.codelet_vars[var] = local[var] = expr(local)
        found = []
        for point, expr in codelet.points:
            if not self.points[point] and expr.truth(local):
                found.append(point)
                self.points[point] = True
        return tuple(found)

    def state_of(self, module: str) -> str:
        """The current state of a module."""
        return self.modules[module].state
