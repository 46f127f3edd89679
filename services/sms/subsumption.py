"""One engine for subsumption networks declared as data (Dong 2016, ch. 4, Fig. 2-4, 10, 11; App. A, B).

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

import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from services.runtime.declarations import DeclarationError

from .expressions import Expression, ExpressionError, compile_expression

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


# ----------------------------------------------------------------------------- loading
class _Reader:
    """Checks one file's tables, raising NetworkError with file and key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, where: str, message: str) -> NetworkError:
        return NetworkError(f"{self.source}: {where}: {message}")

    def table(self, value: Any, where: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(where, f"expected a table, got {value!r}")
        return value

    def keys(self, table: dict[str, Any], where: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> None:
        for key in table:
            if key not in allowed:
                raise self.fail(
                    f"{where}.{key}" if where else key, f"unknown key; expected one of {', '.join(allowed)}"
                )
        for key in required:
            if key not in table:
                raise self.fail(where or "(top level)", f"missing key {key!r}")

    def string(self, value: Any, where: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(where, f"expected a non-empty string, got {value!r}")
        return value

    def number(self, value: Any, where: str) -> float:
        if isinstance(value, bool):
            return 1.0 if value else 0.0
        if not isinstance(value, (int, float)):
            raise self.fail(where, f"expected a number, got {value!r}")
        return float(value)

    def array(self, value: Any, where: str, of: str, nonempty: bool = False) -> list[Any]:
        """An array (of `of`, for the message), non-empty if asked."""
        if not isinstance(value, list) or (nonempty and not value):
            raise self.fail(where, f"expected a {'non-empty ' if nonempty else ''}array of {of}, got {value!r}")
        return value

    def strings(self, value: Any, where: str) -> tuple[str, ...]:
        self.array(value, where, "strings")
        return tuple(self.string(v, f"{where}[{i}]") for i, v in enumerate(value))

    def numbers(self, value: Any, where: str) -> dict[str, float]:
        return {k: self.number(v, f"{where}.{k}") for k, v in self.table(value, where).items()}

    def expression(self, value: Any, where: str, known: set[str]) -> Expression:
        if isinstance(value, bool):
            value = "true" if value else "false"
        elif isinstance(value, (int, float)):
            value = repr(float(value))
        try:
            return compile_expression(value, known)
        except ExpressionError as exc:
            raise self.fail(where, str(exc)) from None

    def assignments(self, value: Any, where: str, known: set[str], targets: set[str]) -> tuple:
        out = []
        for var, text in self.table(value, where).items():
            if var not in targets:
                raise self.fail(
                    f"{where}.{var}", f"not a variable of this module; declare it in vars ({sorted(targets)})"
                )
            out.append((var, self.expression(text, f"{where}.{var}", known)))
        return tuple(out)

    def command(self, value: Any, where: str, verbs: Mapping[str, int], known: set[str]) -> CommandSpec:
        text = self.string(value, where)
        verb, _, rest = text.partition("(")
        verb = verb.strip()
        if verb not in verbs:
            raise self.fail(where, f"unknown command {verb!r} for this line; expected one of {', '.join(verbs)}")
        args: list[Expression] = []
        if rest:
            if not rest.rstrip().endswith(")"):
                raise self.fail(where, f"expected {verb}(<expression>), got {text!r}")
            inner = rest.rstrip()[:-1]
            parts = _split_args(inner)
            args = [self.expression(p, f"{where} (argument {i + 1})", known) for i, p in enumerate(parts)]
        if len(args) != verbs[verb]:
            raise self.fail(where, f"{verb} takes {verbs[verb]} argument(s), got {len(args)} in {text!r}")
        return CommandSpec(verb, tuple(args), text)


def _split_args(text: str) -> list[str]:
    """Split a command's argument list on top-level commas."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p for p in (q.strip() for q in parts) if p] if text.strip() else []


_TOP = (
    "name",
    "doc",
    "lines",
    "inputs",
    "values",
    "signals",
    "memory",
    "modules",
    "nodes",
    "wires",
    "levels",
    "expectation",
    "priming",
)


def load_network(path: Path | str, vocabulary: Vocabulary) -> Network:
    """Read and check a network file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise NetworkError(f"{path}: cannot read the network file: {exc.strerror}") from None
    return parse_network(text, str(path), vocabulary)


def parse_network(text: str, source: str, vocabulary: Vocabulary) -> Network:
    """Check a network declaration (the text of a TOML file); `source` names it in errors."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise NetworkError(f"{source}: not valid TOML: {exc}") from None
    r = _Reader(source)
    r.keys(data, "", _TOP, ("name", "lines", "modules", "wires", "levels"))
    name = r.string(data["name"], "name")
    lines, commands = _lines(r, data["lines"], vocabulary)
    vocabulary = {**vocabulary, **{line: dict.fromkeys(table, 0) for line, table in commands.items()}}
    inputs = r.numbers(data.get("inputs", {}), "inputs")
    values = r.numbers(data.get("values", {}), "values")
    taken: dict[str, str] = {}
    for group, names in (("inputs", inputs), ("values", values)):
        for n in names:
            if n in taken or n in BUILTINS:
                raise r.fail(f"{group}.{n}", f"name already used ({taken.get(n, 'built-in')})")
            taken[n] = group
    known = set(inputs) | set(values)
    signals = []
    for n, expr in r.table(data.get("signals", {}), "signals").items():
        if n in known or n in BUILTINS:
            raise r.fail(f"signals.{n}", f"name already used ({taken.get(n, 'built-in')})")
        signals.append((n, r.expression(expr, f"signals.{n}", known)))
        known.add(n)
        taken[n] = "signals"
    memory_table = r.table(data.get("memory", {}), "memory")
    for n in memory_table:
        if n in known or n in BUILTINS:
            raise r.fail(f"memory.{n}", f"name already used ({taken.get(n, 'built-in')})")
        taken[n] = "memory"
    known |= set(memory_table)
    memory = []
    for n, spec in memory_table.items():
        where = f"memory.{n}"
        table = r.table(spec, where)
        r.keys(table, where, ("start", "next", "doc"), ("start", "next"))
        memory.append(
            (n, r.number(table["start"], f"{where}.start"), r.expression(table["next"], f"{where}.next", known))
        )
    modules = {
        m: _module(r, m, spec, vocabulary, lines, known, taken)
        for m, spec in r.table(data["modules"], "modules").items()
    }
    nodes = {}
    for n, spec in r.table(data.get("nodes", {}), "nodes").items():
        where = f"nodes.{n}"
        table = r.table(spec, where)
        r.keys(table, where, ("kind", "doc"), ("kind",))
        if n in modules:
            raise r.fail(where, f"name {n!r} is also a module")
        kind = r.string(table["kind"], f"{where}.kind")
        if kind not in NODE_KINDS:
            raise r.fail(f"{where}.kind", f"expected one of {', '.join(NODE_KINDS)}, got {kind!r}")
        nodes[n] = NodeSpec(n, kind, "")
    expectation = None
    if "expectation" in data:
        expectation = _codelet(r, data["expectation"], known, taken)
    priming = _priming(r, data["priming"], set(inputs), values, known) if "priming" in data else None
    wires, feeds = _wires(r, data["wires"], modules, nodes, lines)
    nodes, order = _resolve(r, modules, nodes, feeds, lines)
    levels = _levels(r, data["levels"], modules, nodes)
    network = Network(
        name=name,
        source=source,
        text=text,
        lines=lines,
        inputs=inputs,
        values=values,
        signals=tuple(signals),
        memory=tuple(memory),
        modules=modules,
        nodes=nodes,
        wires=wires,
        levels=levels,
        expectation=expectation,
        order=order,
        feeds=feeds,
        commands=commands,
        priming=priming,
    )
    _check_priorities(r, network)
    return network


def _lines(r: _Reader, raw: Any, vocabulary: Vocabulary) -> tuple[tuple[str, ...], dict]:
    """The lines (an array of the SMS's lines, or a table that may declare lines' commands) and the declared ones."""
    if isinstance(raw, list):
        lines = r.strings(raw, "lines")
        for i, line in enumerate(lines):
            if line not in vocabulary:
                raise r.fail(
                    f"lines[{i}]",
                    f"unknown line {line!r}; this SMS drives {', '.join(vocabulary)} (or declare its commands)",
                )
        return lines, {}
    table = r.table(raw, "lines")
    if not table:
        raise r.fail("lines", "expected at least one line")
    commands: dict[str, dict[str, dict[str, float]]] = {}
    for line, spec in table.items():
        where = f"lines.{line}"
        body = r.table(spec, where)
        r.keys(body, where, ("commands", "doc"))
        if "commands" not in body:
            if line not in vocabulary:
                drives = ", ".join(vocabulary)
                raise r.fail(where, f"unknown line {line!r}; this SMS drives {drives} (or declare its commands)")
            continue
        if line in vocabulary:
            raise r.fail(f"{where}.commands", f"the SMS drives line {line!r} itself; name a declared line otherwise")
        declared = r.table(body["commands"], f"{where}.commands")
        if not declared:
            raise r.fail(f"{where}.commands", "expected at least one command")
        commands[line] = {}
        for verb, motors in declared.items():
            at = f"{where}.commands.{verb}"
            if not verb.isidentifier() or verb in ("and", "or", "not", "true", "false"):
                raise r.fail(at, f"expected a command name (letters, digits, _), got {verb!r}")
            values = r.numbers(motors, at)
            if not values:
                raise r.fail(at, "expected at least one motor = value")
            for motor, value in values.items():
                if value != value or abs(value) == float("inf"):
                    raise r.fail(f"{at}.{motor}", f"expected a finite number, got {value!r}")
            commands[line][verb] = values
    return tuple(table), commands


def _module(
    r: _Reader, name: str, spec: Any, vocabulary: Vocabulary, lines: tuple[str, ...], known: set[str], taken: dict
) -> ModuleSpec:
    where = f"modules.{name}"
    table = r.table(spec, where)
    r.keys(table, where, ("line", "initial", "vars", "track", "states", "learn", "doc"), ("line", "initial", "states"))
    line = r.string(table["line"], f"{where}.line")
    if line not in lines:
        raise r.fail(f"{where}.line", f"expected one of the network's lines ({', '.join(lines)}), got {line!r}")
    variables = r.numbers(table.get("vars", {}), f"{where}.vars")
    for v in variables:
        if v in known or v in BUILTINS:
            raise r.fail(f"{where}.vars.{v}", f"name already used ({taken.get(v, 'built-in')})")
    local = known | set(variables) | set(BUILTINS)
    track = r.assignments(table.get("track", {}), f"{where}.track", local, set(variables))
    states_table = r.table(table["states"], f"{where}.states")
    if not states_table:
        raise r.fail(f"{where}.states", "expected at least one state")
    initial = r.string(table["initial"], f"{where}.initial")
    if initial not in states_table:
        raise r.fail(f"{where}.initial", f"no state {initial!r}; states: {', '.join(states_table)}")
    learn = None
    if "learn" in table:
        learn = _learn(r, table["learn"], f"{where}.learn", vocabulary[line], local, taken)
    states = {}
    for s, state_spec in states_table.items():
        sw = f"{where}.states.{s}"
        st = r.table(state_spec, sw)
        r.keys(st, sw, ("command", "learn", "transitions", "doc"))
        command = None
        if "command" in st:
            command = r.command(st["command"], f"{sw}.command", vocabulary[line], local)
        learns = st.get("learn", False)
        if not isinstance(learns, bool):
            raise r.fail(f"{sw}.learn", f"expected true or false, got {learns!r}")
        if learns and command is not None:
            raise r.fail(sw, "a state either has a fixed command or learns (learn = true), not both")
        if learns and learn is None:
            raise r.fail(f"{sw}.learn", f"module {name} declares no [{where}.learn] to choose by")
        transitions = []
        raw = r.array(st.get("transitions", []), f"{sw}.transitions", "tables")
        for i, t in enumerate(raw):
            tw = f"{sw}.transitions[{i}]"
            tt = r.table(t, tw)
            r.keys(tt, tw, ("when", "to", "set"), ("when",))
            when = r.expression(tt["when"], f"{tw}.when", local)
            to = None
            if "to" in tt:
                to = r.string(tt["to"], f"{tw}.to")
                if to not in states_table:
                    raise r.fail(f"{tw}.to", f"no state {to!r} in module {name}; states: {', '.join(states_table)}")
            sets = r.assignments(tt.get("set", {}), f"{tw}.set", local, set(variables))
            if to is None and not sets:
                raise r.fail(tw, "a transition needs a 'to' state or a 'set' of variables")
            transitions.append(Transition(when, to, sets))
        states[s] = State(s, command, tuple(transitions), learns)
    if learn is not None and not any(st.learn for st in states.values()):
        raise r.fail(f"{where}.learn", "no state of this module learns (mark one with learn = true)")
    doc = table.get("doc", "")
    return ModuleSpec(name, line, initial, states, variables, track, doc if isinstance(doc, str) else "", learn)


def _learn(r: _Reader, spec: Any, where: str, verbs: Mapping[str, int], local: set[str], taken: dict) -> LearnSpec:
    """A learning FSM's ``learn`` table: commands, state features, reward, exploration, hand-coded choices."""
    table = r.table(spec, where)
    allowed = ("commands", "state", "reward", "exploration", "handcoded", "doc")
    r.keys(table, where, allowed, ("commands", "state", "reward"))
    raw = r.array(table["commands"], f"{where}.commands", "commands", nonempty=True)
    commands = tuple(r.command(c, f"{where}.commands[{i}]", verbs, local) for i, c in enumerate(raw))
    names = [c.verb for c in commands]
    for i, verb in enumerate(names):
        if names.index(verb) != i:
            raise r.fail(f"{where}.commands[{i}]", f"{verb!r} is listed twice; the commands must be distinct verbs")
    features_raw = r.array(table["state"], f"{where}.state", "expressions", nonempty=True)
    features = tuple(r.expression(f, f"{where}.state[{i}]", local) for i, f in enumerate(features_raw))
    did = {f"did_{verb}" for verb in names}
    for n in sorted(did & local):
        raise r.fail(f"{where}.reward", f"the built-in {n!r} is already a name ({taken.get(n, 'a module variable')})")
    reward = r.expression(table["reward"], f"{where}.reward", local | did)
    exploration = r.number(table.get("exploration", 0.1), f"{where}.exploration")
    if not 0.0 <= exploration <= 1.0:
        raise r.fail(f"{where}.exploration", f"expected a share in [0, 1], got {exploration!r}")
    rules = []
    raw_rules = r.array(table.get("handcoded", []), f"{where}.handcoded", "{when, choose} tables")
    for i, rule in enumerate(raw_rules):
        rw = f"{where}.handcoded[{i}]"
        rt = r.table(rule, rw)
        r.keys(rt, rw, ("when", "choose"), ("when", "choose"))
        when = r.expression(rt["when"], f"{rw}.when", local)
        chosen = r.strings(rt["choose"], f"{rw}.choose")
        if not chosen:
            raise r.fail(f"{rw}.choose", "expected at least one command")
        for j, c in enumerate(chosen):
            if c not in names:
                raise r.fail(f"{rw}.choose[{j}]", f"{c!r} is not one of the learned commands ({', '.join(names)})")
        rules.append((when, tuple(names.index(c) for c in chosen)))
    return LearnSpec(commands, features, reward, exploration, tuple(rules))


def _codelet(r: _Reader, spec: Any, known: set[str], taken: dict) -> CodeletSpec:
    where = "expectation"
    table = r.table(spec, where)
    r.keys(table, where, ("vars", "track", "points", "doc"), ("points",))
    variables = r.numbers(table.get("vars", {}), f"{where}.vars")
    for v in variables:
        if v in known or v in BUILTINS:
            raise r.fail(f"{where}.vars.{v}", f"name already used ({taken.get(v, 'built-in')})")
    local = known | set(variables) | {"steps"}
    track = r.assignments(table.get("track", {}), f"{where}.track", local, set(variables))
    points = tuple(
        (p, r.expression(e, f"{where}.points.{p}", local))
        for p, e in r.table(table["points"], f"{where}.points").items()
    )
    if not points:
        raise r.fail(f"{where}.points", "expected at least one check point")
    return CodeletSpec(variables, track, points)


def _priming(r: _Reader, spec: Any, inputs: set[str], values: Mapping[str, float], known: set[str]) -> PrimingSpec:
    """The ``[priming]`` table: the cue or cues (on the inputs), the values their data binds, the limit's motor."""
    where = "priming"
    table = r.table(spec, where)
    r.keys(table, where, ("cue", "bind", "limit", "doc"), ("cue",))
    given = table["cue"]
    listed = given if isinstance(given, list) else [given]
    if not listed:
        raise r.fail(f"{where}.cue", "expected a condition or a list of conditions, got an empty list")
    cues = tuple(r.expression(e, f"{where}.cue[{i}]" if isinstance(given, list) else f"{where}.cue", inputs)
                 for i, e in enumerate(listed))
    bind = []
    for name, expr in r.table(table.get("bind", {}), f"{where}.bind").items():
        if name not in values:
            raise r.fail(f"{where}.bind.{name}", f"not a value of this template; values: {', '.join(values) or 'none'}")
        bind.append((name, r.expression(expr, f"{where}.bind.{name}", inputs)))
    return PrimingSpec(cues, tuple(bind), _limit(r, table["limit"], known) if "limit" in table else None)


def _limit(r: _Reader, spec: Any, known: set[str]) -> LimitSpec:
    """``[priming] limit = { motor, newtons, strayed }``: where the movement's maximal total force goes."""
    where = "priming.limit"
    table = r.table(spec, where)
    r.keys(table, where, ("motor", "newtons", "strayed", "doc"), ("motor", "newtons", "strayed"))
    newtons = r.number(table["newtons"], f"{where}.newtons")
    if not (math.isfinite(newtons) and newtons > 0):
        raise r.fail(f"{where}.newtons", f"expected a number > 0 (N per unit of force), got {newtons!r}")
    strayed = r.string(table["strayed"], f"{where}.strayed")
    if strayed not in known:
        raise r.fail(f"{where}.strayed", f"not a name of this template (a signal or memory), got {strayed!r}")
    return LimitSpec(r.string(table["motor"], f"{where}.motor"), newtons, strayed)


def _wire_list(r: _Reader, raw: Any) -> list[tuple[str, str, str, str]]:
    """(source, target, where of the source, where of the target) from either form of ``wires``."""
    out = []
    if isinstance(raw, dict):  # target = source
        for target, source in raw.items():
            where = f"wires.{target}" if "." not in target else f'wires."{target}"'
            out.append((r.string(source, where), target, where, where))
        return out
    if not isinstance(raw, list):
        raise r.fail("wires", f'expected a table of "input" = "output" or an array of {{from, to}}, got {raw!r}')
    for i, w in enumerate(raw):
        where = f"wires[{i}]"
        table = r.table(w, where)
        r.keys(table, where, ("from", "to"), ("from", "to"))
        out.append(
            (
                r.string(table["from"], f"{where}.from"),
                r.string(table["to"], f"{where}.to"),
                f"{where}.from",
                f"{where}.to",
            )
        )
    return out


def _wires(r: _Reader, raw: Any, modules: dict, nodes: dict, lines: tuple[str, ...]) -> tuple:
    wires: list[Wire] = []
    feeds: dict[str, str] = {}
    for source, target, at_source, at_target in _wire_list(r, raw):
        if source not in modules and source not in nodes:
            raise r.fail(at_source, f"no module or node {source!r}")
        owner, _, port = target.partition(".")
        if owner == "out":
            if port not in lines:
                raise r.fail(at_target, f"expected out.<line> with a line of {', '.join(lines)}, got {target!r}")
        elif owner in nodes:
            if port not in INPUT_PORTS:
                raise r.fail(at_target, f"expected {owner}.lower or {owner}.higher, got {target!r}")
            if owner == source:
                raise r.fail(at_target, f"node {owner!r} is wired to itself")
        else:
            raise r.fail(at_target, f"expected node.lower, node.higher or out.<line>, got {target!r}")
        if target in feeds:
            raise r.fail(at_target, f"{target} already has a wire (from {feeds[target]!r}); one wire per input")
        feeds[target] = source
        wires.append(Wire(source, target))
    used = {w.source for w in wires}
    for m in modules:
        if m not in used:
            raise r.fail(f"modules.{m}", "its output is wired nowhere")
    for n in nodes:
        if n not in used:
            raise r.fail(f"nodes.{n}", "its output is wired nowhere")
        for port in INPUT_PORTS:
            if f"{n}.{port}" not in feeds:
                raise r.fail(f"nodes.{n}", f"its {port} input has no wire")
    for line in lines:
        if f"out.{line}" not in feeds:
            raise r.fail("wires", f"no wire to out.{line}")
    return tuple(wires), feeds


def _resolve(r: _Reader, modules: dict, nodes: dict, feeds: dict, lines: tuple) -> tuple[dict, tuple[str, ...]]:
    """Each node's line (all inputs on one line) and an evaluation order (no cycles)."""
    line_of: dict[str, str] = {m: spec.line for m, spec in modules.items()}
    order: list[str] = []
    visiting: set[str] = set()

    def visit(n: str, path: list[str]) -> str:
        if n in line_of:
            return line_of[n]
        if n in visiting:
            raise r.fail(f"nodes.{n}", "is part of a cycle of wires: " + " -> ".join([*path, n]))
        visiting.add(n)
        seen = {port: visit(feeds[f"{n}.{port}"], [*path, n]) for port in INPUT_PORTS}
        if seen["lower"] != seen["higher"]:
            raise r.fail(f"nodes.{n}", f"joins two lines: lower is on {seen['lower']!r}, higher on {seen['higher']!r}")
        visiting.discard(n)
        line_of[n] = seen["lower"]
        order.append(n)
        return line_of[n]

    for n in nodes:
        visit(n, [])
    for line in lines:
        source = feeds[f"out.{line}"]
        if line_of[source] != line:
            raise r.fail("wires", f"out.{line} is fed from {source!r}, which is on line {line_of[source]!r}")
    resolved = {n: NodeSpec(n, spec.kind, line_of[n]) for n, spec in nodes.items()}
    return resolved, tuple(order)


def _levels(r: _Reader, raw: Any, modules: dict, nodes: dict) -> tuple[Level, ...]:
    r.array(raw, "levels", "tables", nonempty=True)
    placed: dict[str, str] = {}
    levels = []
    for i, spec in enumerate(raw):
        where = f"levels[{i}]"
        table = r.table(spec, where)
        r.keys(table, where, ("name", "system", "modules", "nodes", "doc"), ("name",))
        name = r.string(table["name"], f"{where}.name")
        system = r.string(table.get("system", "main"), f"{where}.system")
        members = r.strings(table.get("modules", []), f"{where}.modules")
        joints = r.strings(table.get("nodes", []), f"{where}.nodes")
        for kind, names, known in (("modules", members, modules), ("nodes", joints, nodes)):
            for j, n in enumerate(names):
                if n not in known:
                    raise r.fail(f"{where}.{kind}[{j}]", f"no {kind[:-1]} {n!r}")
                if n in placed:
                    raise r.fail(f"{where}.{kind}[{j}]", f"{n!r} is already in level {placed[n]!r}")
                placed[n] = name
        levels.append(Level(name, system, members, joints))
    for n in [*modules, *nodes]:
        if n not in placed:
            kind = "modules" if n in modules else "nodes"
            raise r.fail(f"{kind}.{n}", "is in no level")
    return tuple(levels)


def _check_priorities(r: _Reader, network: Network) -> None:
    for n in network.nodes:
        lower = network.level_of(network.feeds[f"{n}.lower"])
        higher = network.level_of(network.feeds[f"{n}.higher"])
        if higher < lower:
            raise r.fail(
                f"nodes.{n}",
                f"its higher input ({network.feeds[f'{n}.higher']!r}, level {network.levels[higher].name!r}) "
                f"is below its lower input ({network.feeds[f'{n}.lower']!r}, level {network.levels[lower].name!r})",
            )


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
