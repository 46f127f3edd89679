"""Sensorimotor learning in the SMS (Dong 2016, ch. 6): learning FSMs, Eq. 20-22, the rewards in SMM."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import textwrap
from dataclasses import replace
from pathlib import Path

import jsonschema_rs
import numpy as np
import pytest

from services.runtime import Message
from services.sms.core import NETWORKS, VOCABULARY, SmsCore, SmsParams
from services.sms.learning import Learner, LearningParams, dynamic_beta, q_update
from services.sms.memory import SensoryMotorMemory, errors_name
from services.sms.network import NetworkError
from services.sms.network_reader import load_network, parse_network
from services.sms.subsumption import Choice, MotorPlan

ROOT = Path(__file__).resolve().parents[2]
PUSH = NETWORKS / "push.toml"
SCHEMA = json.loads((ROOT / "schemas" / "learning.json").read_text())
DETECTORS = ("near_front", "far_front", "near_left", "near_right", "bump", "stuck")
COMMANDS = ("forward", "left13", "left22", "right13", "right22")


#: The FSMs' states (18 bits: NEAR and FAR of each of the 8 sensors, then bump and stuck): nothing in
#: range, and an object NEAR the front-left sensor only.
NOTHING = ",".join(["0"] * 18)
NEAR_FRONT_LEFT = ",".join(["1"] + ["0"] * 17)


def msg(body: dict, tick: int = 0) -> Message:
    return Message("test", 1, "test", 0, tick, body)


def core(tmp_path: Path | None = None, seed: int = 7, **learning) -> SmsCore:
    params = SmsParams(templates={"push": "push"}, networks=["push.toml"], learning=LearningParams(**learning))
    return SmsCore(params, seed, tmp_path)


#: Where a distance puts an object for each of the network's bits (NEAR 0-0.15 m, FAR 0.15-0.25 m).
PLACES = {"near_front": ("front_left", 0.1), "far_front": ("front_center_left", 0.2),
          "near_left": ("left_front", 0.1), "near_right": ("right_front", 0.1)}
SENSORS = ("front_left", "front_center_left", "front_center_right", "front_right",
           "left_front", "left_back", "right_front", "right_back")


def dorsal_of(advance: float = 0.0, **bits: float) -> dict[str, float]:
    """The dorsal stream's raw values (distances, bump, stuck, advance) that give the network these bits."""
    unknown = set(bits) - set(DETECTORS)
    assert not unknown, unknown
    values = {f"distance_{s}": -1.0 for s in SENSORS}
    for bit, (sensor, distance) in PLACES.items():
        if bits.get(bit):
            values[f"distance_{sensor}"] = distance
    return {**values, "bump": float(bits.get("bump", 0)), "stuck": float(bits.get("stuck", 0)), "advance": advance}


class Driver:
    """Steps an SMS core with dorsal values, broadcasts on demand, starting the push plan first."""

    def __init__(self, sms: SmsCore) -> None:
        self.sms = sms
        self.tick = 2
        self.outputs: list[dict] = []

    def step(self, broadcast: int = 0, behavior: bool = False, **dorsal: float) -> dict:
        values = dorsal_of(**dorsal)
        inputs: dict[str, list[Message]] = {"dorsal": [msg({"values": values}, self.tick)]}
        if broadcast:
            body = {"coalition": {"codelet": "c", "nodes": [], "activation": 1.0}, "trigger": "threshold"}
            inputs["broadcast"] = [msg(body, self.tick)] * broadcast
        if behavior:
            inputs["behavior"] = [msg({"action": "push"}, self.tick)]
        out = self.sms.step(self.tick, inputs)
        self.tick += 10
        self.outputs.append(out)
        return out


def started(sms: SmsCore, **dorsal: float) -> Driver:
    driver = Driver(sms)
    driver.step(behavior=True, **dorsal)
    return driver


# ----------------------------------------------------------------------------- Eq. 20-22
def test_eq_20_on_a_hand_worked_case():
    after, error = q_update(q=1.0, r=3.0, expected=2.0, beta=0.5, gamma=0.9)
    assert error == pytest.approx(3.0 + 0.9 * 2.0 - 1.0)  # 3.8
    assert after == pytest.approx(1.0 + 0.5 * 3.8)  # 2.9


def test_eq_20_in_the_sms_with_the_stored_rewards(tmp_path):
    store = SensoryMotorMemory(tmp_path / "sms.sqlite")
    store.learn("push", "finder", NOTHING, "forward", 1.0, 0.0)  # Q(x, forward) = 1 (an error of 0 is not counted)
    store.learn("push", "finder", NEAR_FRONT_LEFT, "left13", 2.0, 0.0)  # E(y) = 2
    store.learn("push", "finder", NEAR_FRONT_LEFT, "forward", -1.0, 0.0)
    store.close()
    driver = started(core(tmp_path, exploration=0.0))  # greedy: forward in x = nothing near
    out = driver.step(broadcast=1, near_front=1)  # moved forward, an object NEAR in front now: r = +3
    (update,) = out["learning"][0]["updates"]
    assert update == {
        "fsm": "finder", "state": NOTHING, "command": "forward", "next": NEAR_FRONT_LEFT, "r": 3.0, "learned": True,
        "q_before": 1.0, "q_after": pytest.approx(2.9), "expected": 2.0, "beta": 0.5, "error": pytest.approx(3.8),
        "memory": {"n": 1, "s": 0, "type": 1},
    }  # fmt: skip
    assert driver.sms.memory.rewards("push", "finder")[(NOTHING, "forward")] == pytest.approx(2.9)


def test_eq_21_22_at_its_edges():
    assert dynamic_beta(0, 0) == 0.5  # no errors yet: the default
    assert dynamic_beta(50, 0) > 0.999  # many errors that never switch: near 1
    assert dynamic_beta(50, 25) == 0.5  # t = 0
    assert dynamic_beta(50, 45) < 1e-15  # frequent switches: near 0
    assert dynamic_beta(0, 10**6) == 0.0  # no overflow
    assert dynamic_beta(1, 0) == pytest.approx(1 / (1 + math.exp(-1)))
    assert dynamic_beta(4, 1, theta=0.5) == pytest.approx(1 / (1 + math.exp(-1)))
    with pytest.raises(ValueError):
        dynamic_beta(-1, 0)


def go_core(tmp_path: Path, store: Path | None = None, **learning) -> SmsCore:
    """An SMS whose one learning FSM has one command, go: +3 with `near` after it, else -1."""
    path = tmp_path / "go.toml"
    path.write_text(textwrap.dedent(BASE.format(commands='["go"]', reward="if(did_go, if(near, 3, -1), 0)", extra="")))
    params = SmsParams(templates={"go": "toy"}, networks=[str(path)], learning=LearningParams(**learning))
    return SmsCore(params, 1, store)


def go_steps(sms: SmsCore, nears: list[int]) -> list[dict]:
    sms.step(2, {"dorsal": [msg({"values": {"near": 0}})], "behavior": [msg({"action": "go"})]})
    return [
        sms.step(12 + 10 * i, {"dorsal": [msg({"values": {"near": near}})], "broadcast": [msg({})]})["learning"][0][
            "updates"
        ][0]
        for i, near in enumerate(nears)
    ]


def test_the_dynamic_beta_comes_from_the_fsms_memory_of_errors_before_the_error(tmp_path):
    updates = go_steps(go_core(tmp_path, beta="dynamic"), [1, 1, 0, 1, 0, 0, 1])
    n, s = 0, 0
    for update in updates:
        assert update["beta"] == pytest.approx(dynamic_beta(n, s))
        assert update["q_after"] == pytest.approx(update["q_before"] + update["beta"] * update["error"])
        n, s = update["memory"]["n"], update["memory"]["s"]
    assert updates[0]["beta"] == 0.5 and updates[1]["beta"] == pytest.approx(1 / (1 + math.exp(-1)))
    assert n == 7 and s > 0


# ----------------------------------------------------------------------------- rewards
def rewards_of(module: str, measured: bool = False, **dorsal: float) -> dict[str, float]:
    """The FSM's immediate reward for each command it might have had out, on `dorsal` (`measured`: the
    measured reading of forward movement)."""
    plan = MotorPlan(load_network(PUSH, VOCABULARY), chooser=lambda *_: (0, False))
    plan.bind({"measured": 1.0 if measured else 0.0})
    plan.step(dorsal_of(**dorsal))
    return {c: plan.reward(module, Choice(module, "", c)) for c in COMMANDS}


@pytest.mark.parametrize(
    ("module", "dorsal", "forward", "turning"),
    [
        ("finder", {"near_front": 1}, 3.0, 0.0),  # NEAR in front while moving forward
        ("finder", {"far_front": 1}, -1.0, 0.0),  # nothing NEAR in front
        ("finder", {}, -1.0, 0.0),
        ("pusher", {"bump": 1, "near_front": 1}, 1.0, 0.0),  # touching while moving forward
        ("pusher", {"near_front": 1}, -3.0, 0.0),  # not touching
        ("unwedger", {"stuck": 1}, -3.0, 0.0),  # wedged while moving forward
        ("unwedger", {}, 1.0, 0.0),  # not wedged; 0 when not moving forward
    ],
)
def test_the_immediate_rewards_of_each_fsm(module, dorsal, forward, turning):
    rewards = rewards_of(module, **dorsal)
    assert rewards["forward"] == forward
    assert {rewards[c] for c in COMMANDS[1:]} == {turning}


@pytest.mark.parametrize(
    ("module", "dorsal", "still", "moving"),
    [
        ("finder", {"near_front": 1}, 0.0, 3.0),  # a wall NEAR in front that the robot presses on pays nothing
        ("pusher", {"bump": 1, "near_front": 1}, 0.0, 1.0),  # pressing on a wall is no push; a box that gives is
        ("pusher", {"near_front": 1}, 0.0, -3.0),
        ("unwedger", {"stuck": 1}, -3.0, -3.0),  # wedged: the forward command is punished either way
        ("unwedger", {}, 0.0, 1.0),
    ],
)
def test_under_the_measured_reading_forward_movement_is_an_advance(module, dorsal, still, moving):
    """Line 1319's "forward movement", measured: the forward command and at least 3 mm forward in the step."""
    assert rewards_of(module, measured=True, advance=0.0, **dorsal)["forward"] == still
    assert rewards_of(module, measured=True, advance=0.01, **dorsal)["forward"] == moving
    assert rewards_of(module, measured=False, advance=0.0, **dorsal) == rewards_of(module, **dorsal)  # commanded


def test_every_fsm_s_state_is_each_sensor_s_bits_with_bump_and_stuck():
    """Line 1329, Mahadevan & Connell: NEAR and FAR of each of the 8 sensors, bump and stuck, for all three."""
    network = load_network(PUSH, VOCABULARY)
    for module in ("finder", "pusher", "unwedger"):
        spec = network.modules[module].learn
        assert spec is not None and len(spec.features) == 18, module
    plan = MotorPlan(network, chooser=lambda *_: (0, False))
    env = plan.step(dorsal_of(near_front=1, far_front=1, stuck=1)).env
    key = network.modules["finder"].learn.key(env).split(",")
    assert key[0] == "1" and key[3] == "1" and key[-1] == "1" and key.count("1") == 3  # fl near, fcl far, stuck


# ----------------------------------------------------------------------------- the broadcast cues the update
def test_no_update_without_a_broadcast_and_one_per_broadcast(tmp_path):
    driver = started(core(tmp_path))
    for _ in range(5):
        assert driver.step(near_front=0)["learning"][0]["updates"] == []
    assert driver.sms.memory.rewards("push", "finder") == {}
    out = driver.step(broadcast=2, near_front=0)  # two broadcasts in one step: one update (one choice since)
    assert [u["fsm"] for u in out["learning"][0]["updates"]] == ["finder"]
    assert out["learning"][0]["cued"] is True
    assert len(driver.sms.memory.rewards("push", "finder")) == 1
    out = driver.step(broadcast=1, near_front=0)  # the choice of the step before: one more
    assert len(out["learning"][0]["updates"]) == 1
    assert driver.step(near_front=0)["learning"][0]["updates"] == []


def test_the_first_broadcast_before_any_choice_updates_nothing():
    driver = Driver(core())
    out = driver.step(broadcast=1, behavior=True)  # the plan starts and chooses now: nothing chosen before
    assert out["learning"][0]["updates"] == []


def test_a_suppressed_choice_is_not_credited():
    driver = started(core(), bump=1)  # the pusher is applicable (touching): it suppresses the finder
    first = driver.outputs[-1]["learning"][0]["choices"]
    assert {c["fsm"]: c["out"] for c in first} == {"finder": False, "pusher": True}
    out = driver.step(broadcast=1, near_front=1, bump=1)
    assert [u["fsm"] for u in out["learning"][0]["updates"]] == ["pusher"]
    out = driver.step(broadcast=1, stuck=1)  # the unwedger takes over; the pusher's choice is credited
    assert [u["fsm"] for u in out["learning"][0]["updates"]] == ["pusher"]
    assert out["motor"][0]["module"] == "unwedger"
    out = driver.step(broadcast=1)
    assert [u["fsm"] for u in out["learning"][0]["updates"]] == ["unwedger"]


# ----------------------------------------------------------------------------- choosing
def choices(seed: int, q: dict[str, float], n: int = 10000, **learning) -> list[tuple[int, bool]]:
    network = load_network(PUSH, VOCABULARY)
    spec = network.modules["finder"].learn
    learner = Learner(LearningParams(**learning), SensoryMotorMemory(), np.random.default_rng(seed))
    learner.rewards("push", "finder").update({("0,0,0,0", c): v for c, v in q.items()})
    return [learner.choose("push", "finder", spec, "0,0,0,0", {}) for _ in range(n)]


def test_greedy_with_a_seeded_ten_percent_of_exploration():
    q = {"forward": -1.0, "left13": 0.5, "left22": 2.0, "right13": 0.0, "right22": 1.0}
    drawn = choices(11, q)
    explored = sum(e for _, e in drawn) / len(drawn)
    assert explored == pytest.approx(0.1, abs=0.01)
    assert all(COMMANDS[i] == "left22" for i, e in drawn if not e)  # otherwise the highest Q
    non_greedy = sum(COMMANDS[i] != "left22" for i, _ in drawn) / len(drawn)
    assert non_greedy == pytest.approx(0.1 * 4 / 5, abs=0.01)  # a random choice may be the greedy one
    assert drawn == choices(11, q)  # the same seed: the same choices
    assert drawn != choices(12, q)
    assert sum(e for _, e in choices(11, q, exploration=0.0)) == 0  # the condition may override it


def test_ties_are_broken_by_the_seeded_draw():
    drawn = choices(3, {"forward": 1.0, "right22": 1.0}, n=2000, exploration=0.0)
    counts = {COMMANDS[i] for i, _ in drawn}
    assert counts == {"forward", "right22"}
    assert drawn == choices(3, {"forward": 1.0, "right22": 1.0}, n=2000, exploration=0.0)


# ----------------------------------------------------------------------------- persistence
def test_rewards_and_errors_persist_across_a_restart_of_the_sms(tmp_path):
    sms = go_core(tmp_path, tmp_path / "store", beta="dynamic")
    go_steps(sms, [1, 0, 0, 1, 0, 1])
    q = sms.learner.rewards("toy", "m")
    errors = sms.memory.errors(errors_name("toy", "m"))
    assert q and errors.n == 6
    sms.stop()
    again = go_core(tmp_path, tmp_path / "store", beta="dynamic")
    assert again.learner.rewards("toy", "m") == q
    assert again.memory.errors(errors_name("toy", "m")) == errors
    (update,) = go_steps(again, [1])  # a new trial (plan) goes on from what was learned
    assert update["beta"] == pytest.approx(dynamic_beta(errors.n, errors.s))
    assert update["q_before"] == q[(update["state"], "go")]


WRITER = textwrap.dedent(
    """
    import os, sys
    from services.sms.memory import SensoryMotorMemory
    store = SensoryMotorMemory(sys.argv[1])
    store.learn("push", "pusher", "1,0,0,0,0", "forward", 0.5, 1.0)
    store.learn("push", "pusher", "1,0,0,0,0", "forward", 0.25, -0.5)
    os._exit(0)  # no cleanup: the connection is never closed
    """
)


def test_rewards_and_errors_survive_a_process_that_never_closes(tmp_path):
    path = tmp_path / "sms.sqlite"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run([sys.executable, "-c", WRITER, str(path)], cwd=ROOT, env=env, check=True, timeout=60)
    store = SensoryMotorMemory(path)
    assert store.rewards("push", "pusher") == {("1,0,0,0,0", "forward"): 0.25}
    memory = store.errors("push/pusher")
    assert (memory.n, memory.s, memory.type) == (2, 1, -1)
    assert store.check() == "ok"
    other = SensoryMotorMemory(path)  # another connection reads what one writes
    store.learn("push", "finder", "0,0,0,0", "left13", -0.5, -1.0)
    assert other.rewards("push", "finder") == {("0,0,0,0", "left13"): -0.5}
    other.forget_rewards("push", "finder")
    assert store.rewards("push", "finder") == {} and store.errors("push/finder").n == 0
    assert store.rewards("push", "pusher")
    other.forget_rewards("push")
    assert store.rewards("push", "pusher") == {} and store.errors("push/pusher").n == 0


# ----------------------------------------------------------------------------- conditions
def test_random_chooses_uniformly_and_learns_nothing(tmp_path):
    driver = started(core(tmp_path, mode="random"))
    seen = []
    for i in range(400):
        out = driver.step(broadcast=1, near_front=0)
        body = out["learning"][0]
        (update,) = body["updates"]
        assert update["learned"] is False and set(update) == {"fsm", "state", "command", "next", "r", "learned"}
        seen.append(body["choices"][0]["command"])
        assert i > 0 or body["mode"] == "random"
    assert driver.sms.memory.rewards("push", "finder") == {}
    assert driver.sms.memory.errors(errors_name("push", "finder")).n == 0
    for c in COMMANDS:
        assert seen.count(c) / len(seen) == pytest.approx(0.2, abs=0.07)


def test_handcoded_chooses_the_declared_commands_and_otherwise_at_random():
    driver = started(core(mode="handcoded"))
    finder, pusher, unwedger, elsewhere = set(), set(), set(), set()
    for _ in range(200):
        finder.add(driver.step(far_front=1, near_front=1)["learning"][0]["choices"][0]["command"])
        body = driver.step(bump=1)["learning"][0]
        pusher |= {c["command"] for c in body["choices"] if c["fsm"] == "pusher"}
        body = driver.step(stuck=1)["learning"][0]
        unwedger |= {c["command"] for c in body["choices"] if c["fsm"] == "unwedger"}
        elsewhere.add(driver.step()["learning"][0]["choices"][0]["command"])
    assert finder == pusher == {"forward"}
    assert unwedger == {"left13", "left22", "right13", "right22"}  # a random turn when stuck
    assert elsewhere == set(COMMANDS)  # no rule holds: any command


def test_learning_params_are_checked():
    for bad in ({"mode": "greedy"}, {"beta": 1.5}, {"beta": "fast"}, {"gamma": 2.0}, {"exploration": -0.1}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            LearningParams(**bad).check()
    with pytest.raises(ValueError, match="learning.beta"):
        SmsParams(learning=LearningParams(beta=-1.0)).check()


# ----------------------------------------------------------------------------- the wheels line and the output
def test_a_declared_lines_command_sends_its_motor_map_and_learning_fits_its_schema():
    validator = jsonschema_rs.validator_for(SCHEMA)
    driver = started(core(beta="dynamic"))
    for near in (0, 1, 1, 0):
        out = driver.step(broadcast=1, near_front=near)
    wheels = load_network(PUSH, VOCABULARY).commands["wheels"]
    for out in driver.outputs:
        (motor,) = out["motor"]
        (body,) = out["learning"]
        validator.validate(body)
        command = next(c["command"] for c in body["choices"] if c["out"])
        assert motor["commands"] == [{"motor": m, "value": v} for m, v in wheels[command].items()]
        assert motor["module"] == next(c["fsm"] for c in body["choices"] if c["out"])
    assert wheels["forward"] == {"left_wheel": 10.0, "right_wheel": 10.0}  # the measured table
    assert wheels["left22"] == {"left_wheel": -16.0, "right_wheel": 16.0}


def test_the_same_seed_gives_the_same_learning():
    def run(seed: int) -> list:
        driver = started(core(seed=seed, beta="dynamic"))
        for i in range(40):
            driver.step(broadcast=i % 3 == 0, near_front=i % 4 == 0, bump=i % 7 == 0, stuck=i % 11 == 0)
        return driver.outputs

    assert run(5) == run(5)


def test_grip_and_lift_have_no_learning_and_publish_none():
    for name in ("grip.toml", "lift.toml"):
        assert load_network(NETWORKS / name, VOCABULARY).learning == ()
    sms = SmsCore(SmsParams(templates={"grip": "grip"}, networks=["grip.toml"]), 1)
    driver = Driver(sms)
    dorsal = {"joint1": 0.1248, "joint2": 1.7764, "joint3": 1.2404, "aperture": 0.0}
    driver.tick = 2
    sms.step(2, {"dorsal": [msg({"values": dorsal})], "behavior": [msg({"action": "grip", "bindings": {}})]})
    for tick in range(12, 200, 10):
        out = sms.step(tick, {"dorsal": [msg({"values": dorsal})], "broadcast": [msg({})]})
        assert "learning" not in out


# ----------------------------------------------------------------------------- declaration errors
BASE = """
name = "toy"
[lines.wheels.commands]
go = {{ left = 1.0, right = 1.0 }}
turn = {{ left = -1.0, right = 1.0 }}
[inputs]
near = 0.0
[modules.m]
line = "wheels"
initial = "s"
states.s = {{ learn = true }}
[modules.m.learn]
commands = {commands}
state = ["near"]
reward = "{reward}"
{extra}
[wires]
"out.wheels" = "m"
[[levels]]
name = "only"
modules = ["m"]
"""


def toy(commands: str = '["go", "turn"]', reward: str = "did_go * near", extra: str = ""):
    return parse_network(
        textwrap.dedent(BASE.format(commands=commands, reward=reward, extra=extra)), "toy.toml", VOCABULARY
    )


def test_a_toy_network_loads():
    network = toy()
    assert network.lines == ("wheels",) and network.learning == ("m",)
    assert network.modules["m"].learn.key({"near": 0.6}) == "1"


@pytest.mark.parametrize(
    ("kwargs", "where"),
    [
        ({"commands": '["go", "jump"]'}, "modules.m.learn.commands[1]: unknown command 'jump'"),
        ({"commands": '["go", "go"]'}, "modules.m.learn.commands[1]: 'go' is listed twice"),
        ({"reward": "did_jump"}, "modules.m.learn.reward: unknown name 'did_jump'"),
        ({"extra": "exploration = 2.0"}, "modules.m.learn.exploration"),
        ({"extra": 'handcoded = [{ when = "near", choose = ["fly"] }]'}, "modules.m.learn.handcoded[0].choose[0]"),
    ],
)
def test_a_bad_learning_declaration_names_the_file_and_key(kwargs, where):
    with pytest.raises(NetworkError, match="^toy\\.toml: " + re.escape(where)):
        toy(**kwargs)


@pytest.mark.parametrize(
    ("replace_what", "with_what", "where"),
    [
        ("go = {{ left = 1.0, right = 1.0 }}", 'go = {{ left = "fast" }}', "lines.wheels.commands.go.left"),
        ("[lines.wheels.commands]", "[lines.arm.commands]", "lines.arm.commands: the SMS drives line 'arm'"),
        ("states.s = {{ learn = true }}", 'states.s = {{ learn = true, command = "go" }}', "modules.m.states.s: "),
        ("states.s = {{ learn = true }}", 'states.s = {{ command = "go" }}', "modules.m.learn: no state"),
    ],
)
def test_a_bad_line_or_state_names_the_file_and_key(replace_what, with_what, where):
    text = BASE.replace(replace_what, with_what).format(commands='["go", "turn"]', reward="near", extra="")
    with pytest.raises(NetworkError, match="^toy\\.toml: " + re.escape(where)):
        parse_network(textwrap.dedent(text), "toy.toml", VOCABULARY)


def test_a_learning_state_needs_the_modules_learn_table():
    text = BASE.format(commands="[]", reward="near", extra="").replace(
        '[modules.m.learn]\ncommands = []\nstate = ["near"]\nreward = "near"\n', ""
    )
    with pytest.raises(NetworkError, match=r"^toy\.toml: modules\.m\.states\.s\.learn: module m declares no"):
        parse_network(textwrap.dedent(text), "toy.toml", VOCABULARY)


def test_an_unknown_line_without_commands_is_refused():
    text = 'name = "x"\n[lines.legs]\n[modules.m]\nline = "legs"\ninitial = "s"\nstates.s = {}\n'
    text += '[wires]\n"out.legs" = "m"\n[[levels]]\nname = "l"\nmodules = ["m"]\n'
    with pytest.raises(NetworkError, match=r"^x\.toml: lines\.legs: unknown line 'legs'"):
        parse_network(text, "x.toml", VOCABULARY)


def test_a_plan_with_learning_fsms_needs_a_chooser():
    plan = MotorPlan(toy())
    with pytest.raises(RuntimeError, match="needs a chooser"):
        plan.step({"near": 1})
    params = replace(SmsParams(), learning=LearningParams(mode="random"))
    assert params.learning.mode == "random"


def test_the_conditions_are_configurations(tmp_path):
    from services.runtime.declarations import DeclarationError, build

    table = {"learning": {"mode": "learned", "beta": "dynamic", "theta": 1.0, "gamma": 0.9, "exploration": 0.1}}
    params = build(SmsParams, table, tmp_path / "mind.toml", "sms")
    assert params.learning == LearningParams(beta="dynamic", exploration=0.1)
    assert build(SmsParams, {"learning": {"beta": 1}}, tmp_path / "m.toml", "sms").learning.beta == 1.0
    with pytest.raises(DeclarationError, match=r"sms\.learning\.beta"):
        build(SmsParams, {"learning": {"beta": "fast"}}, tmp_path / "m.toml", "sms")


def test_a_stop_sends_zero_to_the_declared_lines_motors_once():
    sms = SmsCore(SmsParams(templates={"push": "push"}, stop_actions=["stop"], networks=["push.toml"]), 7)
    driver = started(sms)
    driver.step()
    stop = sms.step(driver.tick, {"behavior": [msg({"action": "stop"})]})
    assert stop["motor"] == [
        {
            "commands": [{"motor": "left_wheel", "value": 0.0}, {"motor": "right_wheel", "value": 0.0}],
            "plan": "push",
            "module": "stop",
            "modules": {"wheels": "stop"},
        }
    ]
    assert "learning" not in stop
    assert sms.step(driver.tick + 10, {"broadcast": [msg({})]}) == {}
