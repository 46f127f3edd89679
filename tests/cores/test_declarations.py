"""Scenario content lives in the declarations: the cores' defaults carry none, and grip.toml has it all."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from services.global_workspace import GlobalWorkspaceParams
from services.perception import PerceptionParams
from services.procedural import ProceduralParams
from services.runtime.declarations import DeclarationError, read, section
from services.runtime.paths import SCENARIOS
from services.runtime.wiring import wiring
from services.sensory_memory import SensoryMemoryCore, SensoryMemoryParams
from services.sms.core import SmsCore
from services.workspace import WorkspaceParams
from tests.support.declared import declared

from .harness import frame

PARAMS = {
    "sensory_memory": SensoryMemoryParams,
    "perception": PerceptionParams,
    "workspace": WorkspaceParams,
    "global_workspace": GlobalWorkspaceParams,
    "procedural": ProceduralParams,
}
MODULES = [m.name for m in wiring().modules.values() if m.core]


def collections(params: object, where: str) -> dict[str, object]:
    """Every list- or dict-valued field of a parameter dataclass, nested tables included, by dotted key."""
    found: dict[str, object] = {}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if dataclasses.is_dataclass(value):
            found |= collections(value, f"{where}.{f.name}")
        elif isinstance(value, (list, dict)):
            found[f"{where}.{f.name}"] = value
    return found


@pytest.mark.parametrize("module", MODULES)
def test_no_core_default_carries_scenario_content(module):
    defaults = wiring()[module].core_class().Params()
    full = {key: value for key, value in collections(defaults, module).items() if value}
    assert not full, f"code defaults that are scenario content (declare them in scenarios/): {full}"


def test_cores_built_from_their_defaults_know_no_scenario():
    assert SensoryMemoryCore(SensoryMemoryParams(), 0).features(frame(stimuli=["stop"])) == {}
    sms = SmsCore(wiring()["sms"].core_class().Params(), 0)
    assert sms.networks == {} and sms.params.templates == {} and sms.params.specification.size_widths == {}
    sms.stop()


@pytest.mark.parametrize("scenario", ["grip", "stop"])
@pytest.mark.parametrize("module", MODULES)
def test_the_shipped_scenarios_declare_every_module(scenario, module):
    assert isinstance(declared(module, scenario), wiring()[module].core_class().Params)


def test_the_grip_declaration_is_what_the_readme_describes():
    # every module steps every 10 ticks (of 1 ms), one tick after the module it consumes from
    schedule = {m: (declared(m).period, declared(m).phase) for m in [*PARAMS, "sms"]}
    assert schedule == {
        "sensory_memory": (10, 1), "perception": (10, 2), "workspace": (10, 3), "global_workspace": (10, 4),
        "procedural": (10, 5), "sms": (10, 2),
    }  # fmt: skip
    # sensory memory's declared detectors
    detectors = {d.name for d in declared("sensory_memory").detectors}
    assert {"object_seen", "object_width", "touching", "wrist_bump", "beam_broken", "stop"} <= detectors
    # PAM: upscale 0.6, the percept threshold 0.7, linear decay; the object's semantic size from its width;
    # the grip's check points recognised from the arm's pose; the broadcast reinforces base-level activations
    pam = declared("perception")
    assert (pam.upscale, pam.percept_threshold) == (0.6, 0.7)
    assert {n.id for n in pam.nodes} == {
        "object",
        "graspable",
        "touching",
        "holding",
        "stop",
        "at_home",
        "away",
        "stuck",
    }
    assert all(n.decay > 0 for n in pam.nodes)
    assert [(s.node, s.attribute, s.labels) for s in pam.semantics] == [("object", "size", ["small", "large"])]
    assert pam.learning == "base_level" and pam.base_level.maximum < pam.percept_threshold
    # the workspace builds its model from repeated percepts and keeps a conscious contents queue, which the
    # grasp target's structure-building codelet reads
    workspace = declared("workspace")
    assert workspace.integration_rate > 0 and workspace.queue_length > 0
    assert [(c.builds, c.conscious) for c in workspace.codelets] == [("grasp_target", ["object"])]
    # attention codelets for the object, the grasp target and the stop signal; the triggers with a refractory period
    gw = declared("global_workspace")
    assert {c.id: c.looks_for for c in gw.codelets} == {
        "attend_object": ["object"], "attend_target": ["grasp_target"], "attend_stop": ["stop"],
    }  # fmt: skip
    assert gw.refractory > 0 and gw.individual_threshold < gw.aggregate_threshold
    # schemes whose context the broadcast matches, binding which object and its semantic size; basic selection;
    # the grip's expectation codelet with the four check points of its expected result
    procedural = declared("procedural")
    schemes = {s.id: s for s in procedural.schemes}
    assert procedural.selection == "basic" and set(schemes) == {"grip", "stop"}
    assert schemes["grip"].context == ["grasp_target"] and schemes["grip"].result == ["holding"]
    assert {"object": "grasp_target.object", "size": "grasp_target.size"}.items() <= schemes["grip"].bindings.items()
    expectation = schemes["grip"].expectation
    assert [p.id for p in expectation.points] == ["initial", "holding", "stuck", "final"]
    assert expectation.ends == ["final", "stuck"] and schemes["stop"].expectation is None
    # the SMS: the grip action selects Herbert's controller from Sensory Motor Memory; stop stops it;
    # Eq. 10 (x 1.2 minus the closed gap) and Eq. 11 (a rate in 1.0-1.1) for each size label PAM gives
    sms = declared("sms")
    assert sms.templates == {"grip": "grip"} and sms.networks == ["grip.toml"] and sms.stop_actions == ["stop"]
    spec = sms.specification
    assert spec.enabled and spec.magnification == 1.2 and spec.approximate_rate == (1.0, 1.1)
    assert set(spec.size_widths) == set(pam.semantics[0].labels)
    core = SmsCore(sms, 0)
    assert set(core.networks) == set(sms.templates.values())
    core.stop()


def test_the_arm_pose_detectors_read_the_world_s_home_as_the_initial_situation():
    """From the world's first frame (the arm at home): at home, not away, still once it has not moved."""
    from services.runtime.declarations import build
    from sim.core import SimCore

    sim = SimCore(build(SimCore.Params, read(SCENARIOS / "grip.toml")["sim"], SCENARIOS / "grip.toml", "sim"), 0)
    home = sim.step(0, {})["sensors"][0]
    sim.stop()
    assert max(abs(home["joints"][f"joint{i + 1}"] - h) for i, h in enumerate(declared("sms").home)) < 1e-3
    memory = SensoryMemoryCore(declared("sensory_memory"), 0)
    seen = memory.features(home)
    assert (seen["arm_home"], seen["arm_away"], seen["arm_still"]) == (1.0, 0.0, 0.0)  # (still: no frame before)
    assert memory.features(home)["arm_still"] == 1.0
    for i in (1, 2, 3):
        for off, near, far in ((0.019, 1.0, 0.0), (0.021, 0.0, 0.0), (0.201, 0.0, 1.0)):
            moved = {**home, "joints": {**home["joints"], f"joint{i}": home["joints"][f"joint{i}"] - off}}
            got = memory.features(moved)
            assert (got["arm_home"], got["arm_away"], got["arm_still"]) == (near, far, 0.0), (i, off)
            memory.features(home)


def test_stop_extends_grip_and_changes_only_the_world():
    grip, stop = read(SCENARIOS / "grip.toml"), read(SCENARIOS / "stop.toml")
    assert {k: v for k, v in stop.items() if k not in ("agent", "sim")} == {
        k: v for k, v in grip.items() if k not in ("agent", "sim")
    }
    assert stop["sim"]["stimuli"][0]["name"] == "stop"


def test_leaving_a_section_out_gives_the_defaults(tmp_path: Path):
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    for module, cls in PARAMS.items():
        assert section(empty, module, cls) == cls()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[perception]\nbindings = [{ feature = 'x', node = 'nowhere' }]", r"perception\.bindings\[0\]\.node"),
        ("[perception]\nnodes = [{ id = 'a', decay = -1 }]", r"perception\.nodes\[0\]\.decay"),
        ("[global_workspace]\ncodelets = [{ id = 'a', looks_for = [] }]", r"codelets\[0\]\.looks_for"),
        ("[global_workspace]\ndelay_no_broadcast = 0", r"global_workspace\.delay_no_broadcast"),
        ("[procedural]\nschemes = [{ id = 's', context = ['a'], action = 'x', colour = 1 }]", r"schemes\[0\]\.colour"),
        ("[workspace]\nqueue_length = 0", r"workspace\.queue_length"),
        ("[sensory_memory]\nperiod = 0", r"sensory_memory\.period"),
    ],
)
def test_a_bad_declaration_names_the_key(tmp_path: Path, text: str, message: str):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    module = text.split("]")[0].strip("[")
    with pytest.raises(DeclarationError, match=message):
        section(path, module, PARAMS[module])
