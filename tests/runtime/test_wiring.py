"""mind.toml: the real wiring loads and resolves; each malformed wiring names the file and the key."""

from __future__ import annotations

import dataclasses
import importlib.util
import tomllib
from pathlib import Path

import pytest

from services.runtime.declarations import build, section
from services.runtime.paths import SCENARIOS, WIRING
from services.runtime.schemas import registry
from services.runtime.wiring import RUNTIME_CHANNELS, Input, WiringError, load, wiring

BAD = Path("bad_mind.toml")


def test_the_real_mind_loads():
    mind = load(WIRING)
    raw = tomllib.loads(WIRING.read_text())
    assert mind.names == list(raw["modules"])
    assert mind.recorder
    assert mind.processes == [*raw["modules"], "recorder"]
    assert mind.clock == "sim"
    assert [m.name for m in mind.modules.values() if m.clock] == ["sim"]
    schemas = registry()
    for name, module in mind.modules.items():
        assert module.core, f"{name} names no core"
        assert module.publishes == raw["modules"][name].get("publishes", {})
        for channel, schema in module.publishes.items():
            assert schema in schemas
            assert mind.schema_of(name, channel) == schema
        for port, source in raw["modules"][name].get("consumes", {}).items():
            producer, channel = source.split("/")
            assert Input(port, producer, channel, mind[producer].publishes[channel]) in module.inputs
        for channel, schema in RUNTIME_CHANNELS.items():
            assert mind.schema_of(name, channel) == schema
    assert mind.schema_of("sim", "clock") == "clock"
    assert mind["sms"].producers == ["global_workspace", "procedural", "sensory_memory"]
    assert sorted(mind.consumers_of("global_workspace")) == ["perception", "procedural", "sms", "workspace"]
    assert mind["global_workspace"].producers == ["procedural", "workspace"]  # expectation codelets: action selection


def test_cached_wiring_is_the_loaded_one():
    assert wiring(WIRING) is wiring(WIRING)
    assert wiring(WIRING).names == load(WIRING).names


def test_unknown_module_is_named():
    with pytest.raises(WiringError, match=r"no module named 'ghost'; known: sim, "):
        load(WIRING)["ghost"]


TOY = """
[modules.a]
clock = true
core = "x:Y"
publishes = { out = "features" }
consumes = { back = "b/echo" }

[modules.b]
publishes = { echo = "dorsal" }
consumes = { ticks = "a/out" }
"""


def test_a_small_wiring_from_text():
    mind = load(BAD, text=TOY)
    assert mind.path == BAD
    assert not mind.recorder
    assert mind.processes == ["a", "b"]
    assert mind["b"].inputs == (Input("ticks", "a", "out", "features"),)
    assert mind["a"].core == "x:Y"
    assert mind["b"].core == ""


def expect_error(text: str, *parts: str) -> str:
    with pytest.raises(WiringError) as info:
        load(BAD, text=text)
    message = str(info.value)
    assert message.startswith(f"{BAD}: "), message
    for part in parts:
        assert part in message, message
    return message


def test_unknown_schema():
    expect_error(
        TOY.replace('echo = "dorsal"', 'echo = "dorsall"'),
        "modules.b.publishes.echo: expected a schema name, got 'dorsall'; known: behavior, broadcast,",
    )


@pytest.mark.parametrize(
    "source",
    ["b/nothing", "ghost/out", "b", "b/", "/echo", "a/watermark", "a/clock", "b/health"],
)
def test_consume_of_a_channel_nobody_publishes(source):
    expect_error(
        TOY.replace('back = "b/echo"', f'back = "{source}"'),
        f"modules.a.consumes.back: '{source}' is not a published channel",
        'expected "module/channel"',
    )


def test_no_clock():
    expect_error(TOY.replace("clock = true", ""), "expected exactly one module with clock = true, got none")


def test_two_clocks():
    expect_error(
        TOY.replace('[modules.b]\n', '[modules.b]\nclock = true\n'),
        "expected exactly one module with clock = true, got ['a', 'b']",
    )


@pytest.mark.parametrize("channel", [*RUNTIME_CHANNELS, "clock"])
def test_a_runtime_channel_name_published(channel):
    expect_error(
        TOY.replace('echo = "dorsal"', f'{channel} = "dorsal"'),
        f"modules.b.publishes.{channel}: '{channel}' is a runtime channel",
    )


@pytest.mark.parametrize(
    ("text", "part"),
    [
        ("title = 'no modules'\n", "[modules]: expected a table"),
        ("modules = 3\n", "[modules]: expected a table"),
        ("[modules]\na = 1\n", "[modules.a]: expected a table"),
        ("[modules.a]\nclock = true\npublishes = 'out'\n", "modules.a.publishes: expected a table"),
        ("[modules.a]\nclock = true\nconsumes = ['a/out']\n", "modules.a.consumes: expected a table"),
    ],
)
def test_wrong_shapes(text, part):
    expect_error(text, part)


def test_toml_syntax_error():
    expect_error("[modules.a\n", "not TOML")


def test_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(WiringError, match="no such wiring file") as info:
        load(path)
    assert str(path) in str(info.value)


def test_a_schema_that_is_not_a_string():
    expect_error(TOY.replace('echo = "dorsal"', 'echo = ["dorsal"]'), "modules.b.publishes.echo")


def _cores() -> list:
    return [pytest.param(m, id=m.name) for m in load(WIRING).modules.values()]


def _import_or_skip(module):
    """Skip a module whose package does not exist yet; any other import failure is a failure."""
    module_name = module.core.partition(":")[0]
    package = module_name.rpartition(".")[0] or module_name
    spec = importlib.util.find_spec(package)
    if spec is None or spec.origin is None:  # absent, or a bare folder with no __init__.py yet
        pytest.skip(f"{module.name}: package {package} does not exist yet")
    if module_name.startswith("sim."):
        pytest.importorskip("mujoco")
    return module.core_class()


@pytest.mark.parametrize("module", _cores())
def test_core_class_imports(module):
    cls = _import_or_skip(module)
    assert isinstance(cls, type)
    assert cls.__name__ == module.core.partition(":")[2]


@pytest.mark.parametrize("module", _cores())
def test_core_class_has_what_the_shell_and_the_in_process_mind_call(module):
    cls = _import_or_skip(module)
    missing = [
        name
        for name in ("Params", "keeps_memory", "first_tick", "next_step_tick", "next_output_tick", "step", "stop")
        if not hasattr(cls, name)
    ]
    assert not missing, f"{module.core} lacks {', '.join(missing)}"
    assert dataclasses.is_dataclass(cls.Params)


@pytest.mark.parametrize("module", _cores())
def test_the_grip_scenario_declares_each_core(module):
    """What service.run checks at start-up: the scenario's section builds the core's parameters."""
    cls = _import_or_skip(module)
    assert build(cls.Params, {}, Path("<defaults>"), module.name) == cls.Params()
    params = section(SCENARIOS / "grip.toml", module.name, cls.Params)
    assert isinstance(params, cls.Params)


def test_core_class_without_a_core():
    mind = load(BAD, text=TOY)
    with pytest.raises(WiringError, match="module b names no core"):
        mind["b"].core_class()


def test_clock_must_be_true_or_false():
    expect_error(TOY.replace("[modules.b]\n", '[modules.b]\nclock = "false"\n'), "modules.b.clock")


def test_unknown_module_key():
    expect_error(TOY.replace('consumes = { ticks = "a/out" }', 'consume = { ticks = "a/out" }'), "modules.b.consume")


def test_the_recorder_table_takes_no_keys(tmp_path):
    text = WIRING.read_text().replace("[recorder]", '[recorder]\nsubscribes = "**"')
    with pytest.raises(WiringError, match=r"recorder.subscribes: unknown key"):
        load(tmp_path / "mind.toml", text=text)
