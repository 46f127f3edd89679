"""Reads a subsumption network file (TOML) into `network.Network`, checking every name.

Every error is a NetworkError naming the file and the key: a bad network stops the SMS's start-up.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .expressions import Expression, ExpressionError, compile_expression
from .network import (
    BUILTINS,
    INPUT_PORTS,
    NODE_KINDS,
    CodeletSpec,
    CommandSpec,
    LearnSpec,
    Level,
    LimitSpec,
    ModuleSpec,
    Network,
    NetworkError,
    NodeSpec,
    PrimingSpec,
    State,
    Transition,
    Vocabulary,
    Wire,
)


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
            _claim(r, f"{group}.{n}", n, group, taken)
    known = set(inputs) | set(values)
    signals = _signals(r, data.get("signals", {}), known, taken)
    memory = _memory(r, data.get("memory", {}), known, taken)
    modules = {
        m: _module(r, m, spec, vocabulary, lines, known, taken)
        for m, spec in r.table(data["modules"], "modules").items()
    }
    nodes = _nodes(r, data.get("nodes", {}), modules)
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


def _claim(r: _Reader, where: str, name: str, group: str, taken: dict[str, str]) -> None:
    """Note that `group` declares `name`; one name means one thing in a network."""
    if name in taken or name in BUILTINS:
        raise r.fail(where, f"name already used ({taken.get(name, 'built-in')})")
    taken[name] = group


def _signals(r: _Reader, raw: Any, known: set[str], taken: dict[str, str]) -> list[tuple[str, Expression]]:
    """The derived values, in order: each may read the ones before it (`known` grows)."""
    signals = []
    for n, expr in r.table(raw, "signals").items():
        _claim(r, f"signals.{n}", n, "signals", taken)
        signals.append((n, r.expression(expr, f"signals.{n}", known)))
        known.add(n)
    return signals


def _memory(r: _Reader, raw: Any, known: set[str], taken: dict[str, str]) -> list[tuple[str, float, Expression]]:
    """Sensors with a memory: every one's name is known to every `next` (it reads the previous values)."""
    table = r.table(raw, "memory")
    for n in table:
        _claim(r, f"memory.{n}", n, "memory", taken)
    known |= set(table)
    memory = []
    for n, spec in table.items():
        where = f"memory.{n}"
        entry = r.table(spec, where)
        r.keys(entry, where, ("start", "next", "doc"), ("start", "next"))
        start, step = r.number(entry["start"], f"{where}.start"), r.expression(entry["next"], f"{where}.next", known)
        memory.append((n, start, step))
    return memory


def _nodes(r: _Reader, raw: Any, modules: Mapping[str, ModuleSpec]) -> dict[str, NodeSpec]:
    """The suppress and inhibit nodes (their inputs are wired later)."""
    nodes = {}
    for n, spec in r.table(raw, "nodes").items():
        where = f"nodes.{n}"
        table = r.table(spec, where)
        r.keys(table, where, ("kind", "doc"), ("kind",))
        if n in modules:
            raise r.fail(where, f"name {n!r} is also a module")
        kind = r.string(table["kind"], f"{where}.kind")
        if kind not in NODE_KINDS:
            raise r.fail(f"{where}.kind", f"expected one of {', '.join(NODE_KINDS)}, got {kind!r}")
        nodes[n] = NodeSpec(n, kind, "")
    return nodes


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
        at = f"{where}.commands"
        commands[line] = {verb: _line_command(r, f"{at}.{verb}", verb, motors) for verb, motors in declared.items()}
    return tuple(table), commands


def _line_command(r: _Reader, at: str, verb: str, motors: Any) -> dict[str, float]:
    """One command a network declares for its own line: its name and the value it sends each motor."""
    if not verb.isidentifier() or verb in ("and", "or", "not", "true", "false"):
        raise r.fail(at, f"expected a command name (letters, digits, _), got {verb!r}")
    values = r.numbers(motors, at)
    if not values:
        raise r.fail(at, "expected at least one motor = value")
    for motor, value in values.items():
        if value != value or abs(value) == float("inf"):
            raise r.fail(f"{at}.{motor}", f"expected a finite number, got {value!r}")
    return values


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
    states = {
        s: _state(r, f"{where}.states.{s}", s, spec, name, vocabulary[line], local, states_table, set(variables), learn)
        for s, spec in states_table.items()
    }
    if learn is not None and not any(st.learn for st in states.values()):
        raise r.fail(f"{where}.learn", "no state of this module learns (mark one with learn = true)")
    doc = table.get("doc", "")
    return ModuleSpec(name, line, initial, states, variables, track, doc if isinstance(doc, str) else "", learn)


def _state(
    r: _Reader,
    sw: str,
    name: str,
    spec: Any,
    module: str,
    verbs: Mapping[str, int],
    local: set[str],
    states: Mapping[str, Any],
    variables: set[str],
    learn: LearnSpec | None,
) -> State:
    """One state of a module: its fixed command or its learning, and its transitions in order."""
    st = r.table(spec, sw)
    r.keys(st, sw, ("command", "learn", "transitions", "doc"))
    command = r.command(st["command"], f"{sw}.command", verbs, local) if "command" in st else None
    learns = st.get("learn", False)
    if not isinstance(learns, bool):
        raise r.fail(f"{sw}.learn", f"expected true or false, got {learns!r}")
    if learns and command is not None:
        raise r.fail(sw, "a state either has a fixed command or learns (learn = true), not both")
    if learns and learn is None:
        raise r.fail(f"{sw}.learn", f"module {module} declares no [modules.{module}.learn] to choose by")
    raw = r.array(st.get("transitions", []), f"{sw}.transitions", "tables")
    transitions = tuple(
        _transition(r, f"{sw}.transitions[{i}]", t, module, local, states, variables) for i, t in enumerate(raw)
    )
    return State(name, command, transitions, learns)


def _transition(
    r: _Reader, tw: str, spec: Any, module: str, local: set[str], states: Mapping[str, Any], variables: set[str]
) -> Transition:
    """A transition: its condition, and a target state or variable updates (or both)."""
    tt = r.table(spec, tw)
    r.keys(tt, tw, ("when", "to", "set"), ("when",))
    when = r.expression(tt["when"], f"{tw}.when", local)
    to = None
    if "to" in tt:
        to = r.string(tt["to"], f"{tw}.to")
        if to not in states:
            raise r.fail(f"{tw}.to", f"no state {to!r} in module {module}; states: {', '.join(states)}")
    sets = r.assignments(tt.get("set", {}), f"{tw}.set", local, variables)
    if to is None and not sets:
        raise r.fail(tw, "a transition needs a 'to' state or a 'set' of variables")
    return Transition(when, to, sets)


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
    """The wires, each input fed once; then every output must go somewhere and every input be fed."""
    wires: list[Wire] = []
    feeds: dict[str, str] = {}
    for source, target, at_source, at_target in _wire_list(r, raw):
        if source not in modules and source not in nodes:
            raise r.fail(at_source, f"no module or node {source!r}")
        _check_target(r, at_target, source, target, nodes, lines)
        if target in feeds:
            raise r.fail(at_target, f"{target} already has a wire (from {feeds[target]!r}); one wire per input")
        feeds[target] = source
        wires.append(Wire(source, target))
    _check_all_wired(r, {w.source for w in wires}, feeds, modules, nodes, lines)
    return tuple(wires), feeds


def _check_target(r: _Reader, at: str, source: str, target: str, nodes: dict, lines: tuple[str, ...]) -> None:
    """A wire goes to a node's lower or higher input, or out on a line of the network."""
    owner, _, port = target.partition(".")
    if owner == "out":
        if port not in lines:
            raise r.fail(at, f"expected out.<line> with a line of {', '.join(lines)}, got {target!r}")
    elif owner in nodes:
        if port not in INPUT_PORTS:
            raise r.fail(at, f"expected {owner}.lower or {owner}.higher, got {target!r}")
        if owner == source:
            raise r.fail(at, f"node {owner!r} is wired to itself")
    else:
        raise r.fail(at, f"expected node.lower, node.higher or out.<line>, got {target!r}")


def _check_all_wired(
    r: _Reader, used: set[str], feeds: dict[str, str], modules: dict, nodes: dict, lines: tuple[str, ...]
) -> None:
    """No module or node whose output goes nowhere, no node input and no line left unfed."""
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


