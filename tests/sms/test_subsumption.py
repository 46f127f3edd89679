"""The subsumption engine: modules, suppress and inhibit nodes, wires, levels; and its loader's errors."""

from __future__ import annotations

import textwrap

import pytest

from services.runtime.declarations import DeclarationError
from services.sms.core import NETWORKS, VOCABULARY
from services.sms.network import NetworkError
from services.sms.network_reader import load_network, parse_network
from services.sms.subsumption import MotorPlan

TOY = {"arm": {"go": 0, "halt": 0, "move": 1}, "hand": {"open": 1, "close": 0}}


def network(text: str, source: str = "toy.toml"):
    return parse_network(textwrap.dedent(text), source, TOY)


# Two modules on the arm line joined by one node; the higher module speaks only while `high` is set.
TWO = """
name = "two"
lines = ["arm"]
[inputs]
high = 0.0
[modules.low]
line = "arm"
initial = "on"
states.on = {{ command = "go" }}
[modules.up]
line = "arm"
initial = "off"
[modules.up.states.off]
transitions = [{{ when = "high > 0", to = "on" }}]
[modules.up.states.on]
command = "halt"
transitions = [{{ when = "high <= 0", to = "off" }}]
[nodes]
n = {{ kind = "{kind}" }}
[wires]
"n.lower" = "low"
"n.higher" = "up"
"out.arm" = "n"
[[levels]]
name = "bottom"
modules = ["low"]
[[levels]]
name = "top"
modules = ["up"]
nodes = ["n"]
"""


def out(plan: MotorPlan, **dorsal: float) -> str | None:
    emission = plan.step(dorsal).out["arm"]
    return None if emission is None else f"{emission.module}:{emission.verb}"


def test_suppress_the_higher_input_replaces_the_lower():
    plan = MotorPlan(network(TWO.format(kind="suppress")))
    assert out(plan, high=0) == "low:go"  # higher empty: the lower passes
    assert out(plan, high=1) == "up:halt"  # higher present: it replaces the lower
    assert out(plan, high=0) == "low:go"


def test_inhibit_the_higher_input_silences_the_lower():
    plan = MotorPlan(network(TWO.format(kind="inhibit")))
    assert out(plan, high=0) == "low:go"
    assert out(plan, high=1) is None  # the output is empty, the higher command does not pass either
    assert out(plan, high=0) == "low:go"


def test_every_module_runs_every_step_even_when_suppressed():
    plan = MotorPlan(network(TWO.format(kind="suppress")))
    for _ in range(3):
        result = plan.step({"high": 1})
    assert result.emissions["low"].verb == "go"  # low keeps running underneath
    assert plan.modules["low"].steps_in_state == 3
    assert plan.steps == 3


def test_wires_copy_an_output_to_several_inputs_and_to_the_output():
    plan = MotorPlan(
        network(
            """
            name = "fan"
            lines = ["arm", "hand"]
            [modules.a]
            line = "arm"
            initial = "s"
            states.s = { command = "move(2 * 3)" }
            [modules.h]
            line = "hand"
            initial = "s"
            states.s = { command = "open(0.03)" }
            [nodes]
            n1 = { kind = "suppress" }
            [wires]
            "n1.lower" = "a"
            "n1.higher" = "a"
            "out.arm" = "n1"
            "out.hand" = "h"
            [[levels]]
            name = "only"
            modules = ["a", "h"]
            nodes = ["n1"]
            """
        )
    )
    result = plan.step({})
    assert (result.out["arm"].module, result.out["arm"].verb, result.out["arm"].args) == ("a", "move", (6.0,))
    assert (result.out["hand"].verb, result.out["hand"].args) == ("open", (0.03,))


def test_one_command_out_at_a_time_per_line():
    """Three levels all speaking: the choice function lets exactly one command out on each line."""
    plan = MotorPlan(
        network(
            """
            name = "stack"
            lines = ["arm", "hand"]
            [modules.m1]
            line = "arm"
            initial = "s"
            states.s = { command = "go" }
            [modules.m2]
            line = "arm"
            initial = "s"
            states.s = { command = "halt" }
            [modules.m3]
            line = "arm"
            initial = "s"
            states.s = { command = "move(1)" }
            [modules.g1]
            line = "hand"
            initial = "s"
            states.s = { command = "close" }
            [modules.g2]
            line = "hand"
            initial = "s"
            states.s = { command = "open(0.02)" }
            [nodes]
            s12 = { kind = "suppress" }
            s23 = { kind = "suppress" }
            sh = { kind = "suppress" }
            [wires]
            "s12.lower" = "m1"
            "s12.higher" = "m2"
            "s23.lower" = "s12"
            "s23.higher" = "m3"
            "out.arm" = "s23"
            "sh.lower" = "g1"
            "sh.higher" = "g2"
            "out.hand" = "sh"
            [[levels]]
            name = "one"
            modules = ["m1", "g1"]
            [[levels]]
            name = "two"
            modules = ["m2", "g2"]
            nodes = ["s12", "sh"]
            [[levels]]
            name = "three"
            modules = ["m3"]
            nodes = ["s23"]
            """
        )
    )
    result = plan.step({})
    assert sum(e is not None for e in result.emissions.values()) == 5  # five candidates
    assert set(result.out) == {"arm", "hand"}  # one per line, the arm and hand lines are separate
    assert result.out["arm"].module == "m3"  # the highest level wins
    assert result.out["hand"].module == "g2"


def test_module_timers_variables_and_transition_order():
    plan = MotorPlan(
        network(
            """
            name = "fsm"
            lines = ["arm"]
            [inputs]
            poke = 0.0
            [modules.m]
            line = "arm"
            initial = "wait"
            vars = { count = 0.0, seen = 0.0 }
            track = { seen = "max(seen, poke)" }
            [modules.m.states.wait]
            transitions = [
              { when = "poke > 0", set = { count = "count + 1" } },
              { when = "steps_in_state >= 2", to = "act" },
            ]
            [modules.m.states.act]
            command = "move(count * 10 + steps_in_state)"
            transitions = [{ when = "steps_in_state >= 2", to = "act" }]
            [wires]
            "out.arm" = "m"
            [[levels]]
            name = "l"
            modules = ["m"]
            """
        )
    )
    assert plan.step({"poke": 1}).out["arm"] is None  # set without to: stays (timer runs on)
    assert plan.modules["m"].vars == {"count": 1.0, "seen": 1.0}
    assert plan.step({}).out["arm"] is None  # steps_in_state 1
    args = [plan.step({}).out["arm"].args[0] for _ in range(5)]
    # entered "act" at steps_in_state 0; a self-transition at 2 restarts the timer
    assert args == [10.0, 11.0, 10.0, 11.0, 10.0]
    assert plan.modules["m"].vars["seen"] == 1.0  # tracked every step


def test_inputs_take_their_default_when_the_stream_lacks_them():
    plan = MotorPlan(
        network(
            """
            name = "d"
            lines = ["arm"]
            [inputs]
            ir = -1.0
            [signals]
            near = "ir >= 0 and ir < 0.1"
            [modules.m]
            line = "arm"
            initial = "s"
            [modules.m.states.s]
            transitions = [{ when = "near", to = "t" }]
            [modules.m.states.t]
            command = "go"
            [wires]
            "out.arm" = "m"
            [[levels]]
            name = "l"
            modules = ["m"]
            """
        )
    )
    assert plan.step({}).env["ir"] == -1.0
    assert plan.step({"ir": float("nan")}).env["ir"] == -1.0
    assert plan.step({"ir": True}).env["ir"] == 1.0
    assert plan.step({"ir": 0.05}).out["arm"] is not None


def test_memory_and_bound_values():
    plan = MotorPlan(
        network(
            """
            name = "mem"
            lines = ["hand"]
            [inputs]
            x = 0.0
            [values]
            width = 0.07
            [memory]
            best = { start = 0.0, next = "max(best, x)" }
            still = { start = 0.0, next = "if(x > best - 0.001 and x > 0, 0, still + 1)" }
            [modules.h]
            line = "hand"
            initial = "s"
            states.s = { command = "open(width)" }
            [wires]
            "out.hand" = "h"
            [[levels]]
            name = "l"
            modules = ["h"]
            """
        ),
        {"width": 0.03},
    )
    assert plan.step({"x": 0.2}).out["hand"].args == (0.03,)  # bound before the first step
    plan.bind({"width": 0.025})  # re-bound between steps (the update process)
    result = plan.step({"x": 0.1})
    assert result.out["hand"].args == (0.025,)
    assert plan.memory == {"best": 0.2, "still": 1.0}
    with pytest.raises(KeyError, match="no value 'height'"):
        plan.bind({"height": 1.0})


def test_expectation_points_are_found_once():
    plan = MotorPlan(
        network(
            """
            name = "e"
            lines = ["arm"]
            [inputs]
            x = 0.0
            [modules.m]
            line = "arm"
            initial = "s"
            states.s = { command = "go" }
            [wires]
            "out.arm" = "m"
            [[levels]]
            name = "l"
            modules = ["m"]
            [expectation]
            vars = { peak = 0.0 }
            track = { peak = "max(peak, x)" }
            [expectation.points]
            start = "steps == 0"
            high = "x > 1"
            fell = "peak > 1 and x < 1"
            """
        )
    )
    found = [plan.step({"x": x}).found for x in (0, 2, 2, 0, 3, 0)]
    assert found == [("start",), ("high",), (), ("fell",), (), ()]


# ----------------------------------------------------------------------------- loading errors
BASE = """
name = "bad"
lines = ["arm"]
[inputs]
x = 0.0
[modules.m]
line = "arm"
initial = "s"
[modules.m.states.s]
command = "go"
transitions = [{ when = "x > 1", to = "s" }]
[wires]
"out.arm" = "m"
[[levels]]
name = "l"
modules = ["m"]
"""


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            'when = "x > 1"',
            'when = "y > 1"',
            r"bad\.toml: modules\.m\.states\.s\.transitions\[0\]\.when: unknown name 'y'",
        ),
        (
            'when = "x > 1"',
            'when = "x >"',
            r"modules\.m\.states\.s\.transitions\[0\]\.when: expected a value at the end",
        ),
        ('to = "s"', 'to = "t"', r"modules\.m\.states\.s\.transitions\[0\]\.to: no state 't' in module m"),
        ('command = "go"', 'command = "jump"', r"modules\.m\.states\.s\.command: unknown command 'jump' for this line"),
        ('command = "go"', 'command = "move"', r"modules\.m\.states\.s\.command: move takes 1 argument\(s\), got 0"),
        ('command = "go"', 'command = "move(z)"', r"modules\.m\.states\.s\.command \(argument 1\): unknown name 'z'"),
        ('initial = "s"', 'initial = "q"', r"modules\.m\.initial: no state 'q'"),
        ('line = "arm"\ninitial', 'line = "leg"\ninitial', r"modules\.m\.line: expected one of the network's lines"),
        ('lines = ["arm"]', 'lines = ["arm", "leg"]', r"lines\[1\]: unknown line 'leg'"),
        ('"out.arm" = "m"', '"out.arm" = "k"', r'wires\."out\.arm": no module or node \'k\''),
        ('"out.arm" = "m"', '"n.lower" = "m"\n"out.arm" = "m"', r'wires\."n\.lower": expected node\.lower'),
        ('"out.arm" = "m"', "", r"modules\.m: its output is wired nowhere"),
        ('modules = ["m"]', "modules = []", r"modules\.m: is in no level"),
        ("[inputs]\nx = 0.0", '[inputs]\nx = "a"', r"inputs\.x: expected a number, got 'a'"),
        ("[inputs]\nx = 0.0", "[inputs]\nx = 0.0\n[values]\nx = 1.0", r"values\.x: name already used \(inputs\)"),
        ("[inputs]\nx = 0.0", "[inputs]\nx = 0.0\nsteps = 1.0", r"inputs\.steps: name already used \(built-in\)"),
        ("[wires]", "[wirez]", r"wirez: unknown key; expected one of"),
        (
            'transitions = [{ when = "x > 1", to = "s" }]',
            'transitions = [{ when = "x > 1" }]',
            r"transitions\[0\]: a transition needs",
        ),
        (
            'transitions = [{ when = "x > 1", to = "s" }]',
            'transitions = [{ when = "x > 1", go = "s" }]',
            r"transitions\[0\]\.go: unknown key",
        ),
        ('name = "l"', 'name = "l"\nsystem = 3', r"levels\[0\]\.system: expected a non-empty string"),
        ('name = "bad"', "", r"\(top level\): missing key 'name'"),
        ('name = "bad"', 'name = "bad" x', r"bad\.toml: not valid TOML"),
    ],
)
def test_loading_errors_name_the_file_and_the_key(old, new, message):
    assert old in BASE
    with pytest.raises(NetworkError, match=message):
        network(BASE.replace(old, new, 1), "bad.toml")


def test_node_errors():
    nodes = BASE.replace(
        '"out.arm" = "m"',
        '"n.lower" = "m"\n"n.higher" = "m2"\n"out.arm" = "n"',
    ).replace(
        "[wires]",
        '[modules.m2]\nline = "arm"\ninitial = "s"\nstates.s = { command = "halt" }\n'
        '[nodes]\nn = { kind = "suppress" }\n[wires]',
    )
    with_levels = nodes.replace(
        'modules = ["m"]', 'modules = ["m2"]\nnodes = ["n"]\n[[levels]]\nname = "k"\nmodules = ["m"]'
    )
    with pytest.raises(NetworkError, match=r"nodes\.n: its higher input \('m2', level 'l'\) is below its lower input"):
        network(with_levels)
    with pytest.raises(NetworkError, match=r"nodes\.n\.kind: expected one of suppress, inhibit, got 'xor'"):
        network(nodes.replace('kind = "suppress"', 'kind = "xor"'))
    with pytest.raises(NetworkError, match=r"nodes\.n: its higher input has no wire"):
        no_higher = nodes.replace('"n.higher" = "m2"\n', "")
        network(no_higher.replace('[modules.m2]\nline = "arm"\ninitial = "s"\nstates.s = { command = "halt" }\n', ""))
    cycle = nodes.replace('"n.lower" = "m"', '"n.lower" = "n2"\n"n2.lower" = "n"\n"n2.higher" = "m"').replace(
        'n = { kind = "suppress" }', 'n = { kind = "suppress" }\nn2 = { kind = "suppress" }'
    )
    with pytest.raises(NetworkError, match=r"is part of a cycle of wires"):
        network(cycle)
    two_lines = (
        nodes.replace('lines = ["arm"]', 'lines = ["arm", "hand"]')
        .replace('states.s = { command = "halt" }', 'states.s = { command = "close" }')
        .replace('[modules.m2]\nline = "arm"', '[modules.m2]\nline = "hand"')
        .replace('"out.arm" = "n"', '"out.arm" = "n"\n"out.hand" = "m2"')
    )
    with pytest.raises(NetworkError, match=r"nodes\.n: joins two lines"):
        network(two_lines)


def test_a_network_error_is_a_declaration_error_and_a_missing_file_is_named(tmp_path):
    assert issubclass(NetworkError, DeclarationError)
    with pytest.raises(NetworkError, match=r"nowhere\.toml: cannot read the network file"):
        load_network(tmp_path / "nowhere.toml", TOY)


# ----------------------------------------------------------------------------- the grip network
def test_the_grip_network_is_herberts_arm_controller():
    """Fig. 11 and lines 878-896: Herbert's modules in a hand and an arm system, only suppress nodes, the
    cradle level, the back and the edge modules removed; claw "instructs the fingers to stay wherever they
    happen to be", egypt "freezes the arm in whatever awkward angular configuration it happens to be in"
    (line 889). The order of the levels is the file's own design; what it must achieve is tested in the
    closed loop (tests/sms/test_grip.py: the arm stops as the hand closes, uncrash before over, stuck then
    hoisted home)."""
    grip = load_network(NETWORKS / "grip.toml", VOCABULARY)
    hand = [m for lv in grip.levels if lv.system == "hand" for m in lv.modules]
    arm = [m for lv in grip.levels if lv.system == "arm" for m in lv.modules]
    assert set(hand) == {"claw", "open", "grab", "deposit"}
    assert set(arm) == {
        "descend", "egypt", "bounce", "surface", "stop", "hoist", "over", "extend", "home", "diagonal",
        "uncrash", "engarde",
    }  # fmt: skip
    assert not {"cradle", "back", "edge"} & set(grip.modules)
    assert {n.kind for n in grip.nodes.values()} == {"suppress"}  # Herbert needs only suppress nodes
    assert grip.feeds["out.arm"] == "s_engarde" and grip.feeds["out.hand"] == "s_deposit"
    assert {grip.modules[m].line for m in hand} == {"hand"} and {grip.modules[m].line for m in arm} == {"arm"}
    commands = {m: {s.command.verb for s in grip.modules[m].states.values() if s.command} for m in ("claw", "egypt")}
    assert commands == {"claw": {"hold"}, "egypt": {"stay"}}  # the fingers stay; the arm freezes as it is
    assert {p for p, _ in grip.expectation.points} == {"initial", "final", "holding", "stuck"}
    assert set(grip.values) >= {"grip_aperture", "mga"}
