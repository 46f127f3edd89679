"""A subsumption network as data: what a motor plan template declares (Dong 2016, ch. 4, Fig. 2-4, 10, 11; App. A, B).

A network file (TOML, see ``networks/grip.toml``) declares a motor plan template:

- ``lines``: the output lines, one per actuator group (Fig. 11: the arm line and the hand
  line are separate); the embedding SMS says which commands each line takes (its
  *vocabulary*, e.g. the arm's named moves, the hand's ``open(x)``, ``close``, ``hold``);
  or a table of lines, where a line may declare its own commands and what each sends to the
  motors (``[lines.wheels.commands] forward = { left_wheel = 4.0, right_wheel = 4.0 }``:
  commands without arguments; motor command generation sends the map), and a line with no
  ``commands`` is one of the SMS's own (``[lines.arm]``);
- ``inputs``: the dorsal values the network reads, each with the value it takes while the
  stream has none;
- ``values``: the command values the specification and update processes bind (an MPT's
  unbound values), each with its default: the value the unmodified controller uses;
- ``signals``: values derived from the above each step, in order (``touching = "..."``);
- ``memory``: derived sensors with a memory, such as chapter 6's stuck sensor: each has a
  ``start`` value and a ``next`` expression, evaluated in order after the signals each step
  (``next`` reads the previous values of the memory);
- ``modules``: finite state machines (Fig. 4, 10 A). A module has a line, an initial
  state, variables (``vars``, with their starting values), variables it recomputes every
  step (``track``), and states; a state has an optional command and transitions, each a
  condition (``when``), an optional target state (``to``) and variable updates (``set``);
- ``nodes``: suppress nodes (the higher input, if not empty, replaces the lower) and
  inhibit nodes (the higher input, if not empty, silences the lower: the output is empty);
- ``wires``: each copies an output (of a module or a node) to a node's ``lower`` or
  ``higher`` input or to the plan's output on a line (``out.<line>``); written as a table
  ``"input" = "output"`` (one wire per input) or an array of ``{from, to}`` tables;
- ``levels``: every module and node in one level, ordered bottom-up by priority; a node's
  higher input must not come from a lower level than its lower input;
- ``expectation`` (optional): the plan's check points (see ``CodeletSpec``), its own record of
  its progress (the SMS reads ``final``);
- ``priming`` (optional, ch. 7): the target the template awaits when an expectation has
  pre-selected it (see ``PrimingSpec``): ``cue``, a condition on the inputs, ``bind``,
  the command values its data specifies (``target_x = "places_ur_x"``), and ``limit``, the
  motor that takes the movement's maximal total force (``LimitSpec``).

The declaration as data: the classes a network file is read into (`network_reader.py` reads
and checks a file; `subsumption.py` runs it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from services.runtime.declarations import DeclarationError

from .expressions import Expression

#: What each line accepts: line -> command verb -> number of arguments.
Vocabulary = Mapping[str, Mapping[str, int]]
BUILTINS = ("steps_in_state", "steps")
NODE_KINDS = ("suppress", "inhibit")
INPUT_PORTS = ("lower", "higher")


class NetworkError(DeclarationError):
    """A network declaration that cannot run; the message names the file and the key.

    A DeclarationError, so a bad network file stops the SMS's start-up with its message.
    """


# ----------------------------------------------------------------------------- declarations
@dataclass(frozen=True)
class CommandSpec:
    """A command as declared in a state: a verb of its line and argument expressions."""

    verb: str
    args: tuple[Expression, ...]
    text: str


@dataclass(frozen=True)
class Transition:
    """When ``when`` holds: apply ``sets`` in order, then enter ``to`` (None: stay, keep the timer)."""

    when: Expression
    to: str | None
    sets: tuple[tuple[str, Expression], ...]


@dataclass(frozen=True)
class State:
    """One state of a module: its command (None: the module's output is empty) and transitions.

    ``learn``: the state chooses its command among the module's learned commands instead.
    """

    name: str
    command: CommandSpec | None
    transitions: tuple[Transition, ...]
    learn: bool = False


@dataclass(frozen=True)
class LearnSpec:
    """A learning FSM's declaration (ch. 6, Mahadevan & Connell 1992): ``[modules.<m>.learn]``.

    ``commands``: what it chooses among (commands of its line, distinct verbs); ``features``
    (``state``): expressions whose values, rounded to integers, form the FSM's state x (so 0/1
    features, or a few levels such as ``clamp(d / 0.1, 0, 3)``); ``reward``: the immediate
    reward, reading ``did_<verb>``; ``exploration``: the share of random choices (0.1);
    ``handcoded``: the hand-coded condition's choices, the first rule whose ``when`` holds
    choosing at random among its ``choose`` (indices into ``commands``), else any command.
    """

    commands: tuple[CommandSpec, ...]
    features: tuple[Expression, ...]
    reward: Expression
    exploration: float = 0.1
    handcoded: tuple[tuple[Expression, tuple[int, ...]], ...] = ()

    @property
    def verbs(self) -> tuple[str, ...]:
        """The commands' names (their verbs)."""
        return tuple(c.verb for c in self.commands)

    def key(self, env: Mapping[str, float]) -> str:
        """The state x on `env`: the rounded features joined by commas (a non-finite value counts as 0)."""
        values = (f(env) for f in self.features)
        return ",".join(str(int(round(v)) if v == v and abs(v) != float("inf") else 0) for v in values)


@dataclass(frozen=True)
class ModuleSpec:
    """A finite state machine module (Fig. 4, Fig. 10 A)."""

    name: str
    line: str
    initial: str
    states: Mapping[str, State]
    vars: Mapping[str, float]
    track: tuple[tuple[str, Expression], ...]
    doc: str = ""
    learn: LearnSpec | None = None  # a learning FSM's declaration


@dataclass(frozen=True)
class NodeSpec:
    """A suppress or inhibit node (Fig. 2, Fig. 10 B) on one line."""

    name: str
    kind: str
    line: str


@dataclass(frozen=True)
class Wire:
    """Copies the output of ``source`` (a module or node) to ``target`` (node.lower, node.higher, out.<line>)."""

    source: str
    target: str


@dataclass(frozen=True)
class Level:
    """A level (layer) of the network: a competence made of modules and nodes."""

    name: str
    system: str
    modules: tuple[str, ...]
    nodes: tuple[str, ...]


@dataclass(frozen=True)
class CodeletSpec:
    """A plan's check points, evaluated each step on the plan's data.

    ``points`` maps a check point (e.g. ``final``) to its condition; a point is *found* on
    the first step its condition holds (once per plan). ``vars``/``track`` work as in modules
    (memory such as "the hand has left home"). The agent's awareness of its execution does
    not come from here: the expectation codelet of the behavior (action selection's, in the
    global workspace) recognises its check points from perception and the workspace.
    """

    vars: Mapping[str, float]
    track: tuple[tuple[str, Expression], ...]
    points: tuple[tuple[str, Expression], ...]


@dataclass(frozen=True)
class LimitSpec:
    """Where the behavior's own plan sets its movement's maximal total force (ch. 7, lines 1605 and 1609).

    ``motor`` takes it, ``newtons`` per unit of the SMS's maximal force (the agent's units, as the
    line's commands); ``strayed`` names the plan's signal or memory saying how far (m) the movement
    has gone the wrong way, by which the SMS raises the limit ("higher maximal speed when the finger
    was moving further towards the wrong direction").
    """

    motor: str
    newtons: float
    strayed: str


@dataclass(frozen=True)
class PrimingSpec:
    """The target a pre-selected template awaits (ch. 7): when it appears, a ready plan is specified.

    ``cues`` are conditions on the network's inputs, one per stimulus that is the awaited target
    (the dorsal data: "a red disk at the up-right place", "a red ring there"): each one's onset
    specifies a plan, so a ring that replaces a disk at once is a new target as much as one that
    comes after a blank. ``bind`` gives each command value it specifies an expression of the
    inputs (the place's position), evaluated on the data of the onset.
    """

    cues: tuple[Expression, ...]
    bind: tuple[tuple[str, Expression], ...]
    limit: LimitSpec | None = None

    def fires(self, inputs: Mapping[str, float]) -> bool:
        """Whether an awaited target is in the data."""
        return any(cue.truth(inputs) for cue in self.cues)

    def holding(self, inputs: Mapping[str, float]) -> tuple[bool, ...]:
        """Which of the cues hold in the data (an onset is one that did not in the frame before)."""
        return tuple(cue.truth(inputs) for cue in self.cues)

    def values(self, inputs: Mapping[str, float]) -> dict[str, float]:
        """The command values the data specifies."""
        return {name: expr(inputs) for name, expr in self.bind}


@dataclass(frozen=True)
class Network:
    """A motor plan template: a subsumption network as loaded from its file."""

    name: str
    source: str
    text: str
    lines: tuple[str, ...]
    inputs: Mapping[str, float]
    values: Mapping[str, float]
    signals: tuple[tuple[str, Expression], ...]
    memory: tuple[tuple[str, float, Expression], ...]
    modules: Mapping[str, ModuleSpec]
    nodes: Mapping[str, NodeSpec]
    wires: tuple[Wire, ...]
    levels: tuple[Level, ...]
    expectation: CodeletSpec | None
    order: tuple[str, ...] = ()  # nodes in an order where every input is resolved before its node
    feeds: Mapping[str, str] = field(default_factory=dict)  # target -> source
    # a declared line -> its commands -> what each sends to the motors (motor -> value)
    commands: Mapping[str, Mapping[str, Mapping[str, float]]] = field(default_factory=dict)
    priming: PrimingSpec | None = None  # the target it awaits when pre-selected (ch. 7)

    def input_values(self, dorsal: Mapping[str, Any]) -> dict[str, float]:
        """The inputs a step reads: the dorsal data, or each input's default while the stream has none."""
        env: dict[str, float] = {}
        for name, default in self.inputs.items():
            value = dorsal.get(name)
            if isinstance(value, bool):
                value = 1.0 if value else 0.0
            env[name] = float(value) if isinstance(value, (int, float)) and value == value else default
        return env

    @property
    def learning(self) -> tuple[str, ...]:
        """The learning FSMs (modules that declare ``learn``)."""
        return tuple(m for m, spec in self.modules.items() if spec.learn is not None)

    def level_of(self, name: str) -> int:
        """Index (0 = lowest priority) of the level holding a module or node."""
        for i, level in enumerate(self.levels):
            if name in level.modules or name in level.nodes:
                return i
        raise KeyError(name)


