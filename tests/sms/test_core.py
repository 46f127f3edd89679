"""The SMS core: its parameters as a declaration, MPT selection, outputs, determinism, the whole mind."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from services.runtime.declarations import DeclarationError, build
from services.sms.core import SmsCore, SmsParams
from services.sms.network import NetworkError
from sim.core import SimCore, SimParams
from tests.cores.harness import message
from tests.sms.loop import GRIP
from tests.support.declared import declared

DORSAL = {
    "joint1": 0.1248, "joint2": math.pi - 0.1248 - 1.2404, "joint3": 1.2404, "aperture": 0.004, "wrist_force": 1.0,
    "wrist_fx": 0.0, "wrist_fy": 0.0, "wrist_fz": 1.0, "touch_left": 0.0, "touch_right": 0.0, "beam": 0.004,
    "ir_upper": -1.0, "ir_lower": -1.0, "object_width": 0.025, "object_height": 0.05, "object_distance": 0.08,
}  # fmt: skip


def dorsal(tick: int, **values: float):
    return message("dorsal", {"values": {**DORSAL, **values}, "frame_tick": tick - 1}, tick=tick - 1)


def behavior(action: str = "grip", **fields):
    return message("behavior", {**GRIP, "action": action, **fields})


def core(**params) -> SmsCore:
    return SmsCore(declared("sms", **params), seed=3)


def test_params_from_a_declaration():
    table = {
        "period": 10,
        "phase": 2,
        "memory": "smm.sqlite",
        "specification": {"dorsal_association": False, "approximate_rate": [1.0, 1.05]},
        "update": {"enabled": True, "end": 1.18},
        "templates": {"grip": "grip", "pick": "grip"},
    }
    p = build(SmsParams, table, Path("scenario.toml"), "sms")
    assert p.specification.dorsal_association is False and p.specification.approximate_rate == (1.0, 1.05)
    assert p.update.enabled and p.update.end == 1.18
    with pytest.raises(DeclarationError, match=r"scenario\.toml: sms\.specification\.magnificaton: unknown key"):
        build(SmsParams, {"specification": {"magnificaton": 1.3}}, Path("scenario.toml"), "sms")
    with pytest.raises(DeclarationError, match=r"scenario\.toml: sms\.update\.end: expected 0 < end <= start"):
        build(SmsParams, {"update": {"end": 1.5}}, Path("scenario.toml"), "sms")
    with pytest.raises(
        DeclarationError, match=r"sms\.home: expected joint angles with joint1 \+ joint2 \+ joint3 = pi"
    ):
        build(SmsParams, {"home": [0.1, 0.1, 0.1]}, Path("scenario.toml"), "sms")
    with pytest.raises(DeclarationError, match=r"sms\.memory: expected a plain file name"):
        build(SmsParams, {"memory": "var/a1/sms.sqlite"}, Path("scenario.toml"), "sms")


def test_the_body_model_matches_the_world():
    p, sim = declared("sms"), SimCore(SimParams())
    g = sim.world.geometry
    assert (p.arm1, p.arm2, p.hand) == pytest.approx((g.arm1L, g.arm2L, g.hand_length), abs=1e-6)
    assert p.base == pytest.approx((g.joint1_pos[0], g.joint1_pos[2]), abs=1e-6)
    assert p.max_aperture == pytest.approx(g.max_aperture)
    assert p.specification.closed_gap == pytest.approx(g.closed_gap)
    assert p.home == pytest.approx((sim.params.home.joint1, sim.params.home.joint2, sim.params.home.joint3))
    # the SMS's fingertip estimate from the joints is where the world has the tips
    sms = core()
    sms.dorsal = dict(DORSAL)
    derived = sms._inputs()
    tips = sim.world.truth()["tips"]
    assert derived["tip_x"] == pytest.approx((tips[0][0] + tips[1][0]) / 2, abs=1e-3)
    assert derived["tip_z"] == pytest.approx((tips[0][2] + tips[1][2]) / 2, abs=1e-3)


def test_a_bad_network_file_stops_start_up_naming_it(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\nlines = ["leg"]\nmodules = {}\nwires = {}\nlevels = []\n')
    with pytest.raises(NetworkError, match=r"bad\.toml: lines\[0\]: unknown line 'leg'"):
        core(networks=[str(bad)])
    with pytest.raises(NetworkError, match=r"missing\.toml: cannot read"):
        core(networks=[str(tmp_path / "missing.toml")])


def test_nothing_moves_without_a_behavior_or_without_dorsal_data():
    sms = core()
    assert sms.step(2, {"behavior": [behavior()]}) == {}  # selected, but no dorsal data yet
    assert sms.step(12, {"dorsal": [dorsal(12)]})["motor"][0]["plan"] == "grip"  # it starts with the data
    idle = core()
    assert idle.step(2, {"dorsal": [dorsal(2)]}) == {}
    assert idle.step(12, {"dorsal": [dorsal(12)], "behavior": [behavior("wave")]}) == {}  # no template for it


def test_mpt_selection_specifies_and_starts_the_plan():
    sms = core()
    out = sms.step(2, {"dorsal": [dorsal(2)], "behavior": [behavior()]})
    body = out["motor"][0]
    assert body["plan"] == "grip" and body["module"] == "engarde"
    gripper = [c["value"] for c in body["commands"] if c["motor"] == "gripper"]
    assert gripper == [pytest.approx(0.0656)]  # the first MGA peak: a fixed MGA when execution starts (line 955)
    assert sms.running().plan.values["grip_aperture"] == pytest.approx(0.026)  # specified before it: Eq. 10
    assert [c["motor"] for c in body["commands"]] == ["joint1", "joint2", "joint3", "gripper"]
    assert set(out) == {"motor", "estimate"}  # no expectation: awareness of execution is not the SMS's
    assert sms.running().last.found == ("initial",)  # the plan's own check point
    assert sms.running().specified.source == "dorsal"


def test_a_second_behavior_for_the_running_template_is_ignored_unless_restart_after_it_finished():
    sms = core()
    sms.step(2, {"dorsal": [dorsal(2)], "behavior": [behavior()]})
    plan = sms.running().plan
    for tick in (12, 22):
        sms.step(tick, {"dorsal": [dorsal(tick)], "behavior": [behavior(id="again")]})
    assert sms.running().plan is plan and plan.steps == 3
    restarting = core(restart=True)
    restarting.step(2, {"dorsal": [dorsal(2)], "behavior": [behavior()]})
    first = restarting.running().plan
    restarting.step(12, {"dorsal": [dorsal(12)], "behavior": [behavior(id="again")]})
    assert restarting.running().plan is first  # restart waits until the plan has finished
    restarting.running().finished = True
    restarting.step(22, {"dorsal": [dorsal(22)], "behavior": [behavior(id="again")]})
    assert restarting.running().plan is not first


def test_stop_then_nothing_until_a_new_behavior():
    sms = core()
    sms.step(2, {"dorsal": [dorsal(2)], "behavior": [behavior()]})
    stopping = sms.step(12, {"dorsal": [dorsal(12)], "behavior": [behavior("stop")]})
    assert "motor" not in stopping and stopping["estimate"][0]["stop"]["seen"] is None  # nothing shown: no error
    assert sms.step(22, {"dorsal": [dorsal(22)]}) == {}
    assert sms.running().stopped
    assert "motor" in sms.step(32, {"dorsal": [dorsal(32)], "behavior": [behavior(id="b9")]})


def test_the_hand_opens_to_the_fixed_mga_then_to_the_specified_value_and_a_touch_opens_it_fully():
    """Line 955: "a fixed MGA value to the grip aperture for a short while when the execution starts", then
    the specified value; "the grip aperture is set to become maximal" when the grippers touch a surface, "to
    adapt to an unpredicted collision", and back once the touch is over."""

    def gripper(out):
        return next(c["value"] for c in out["motor"][0]["commands"] if c["motor"] == "gripper")

    sms = core()
    sent = [gripper(sms.step(2, {"dorsal": [dorsal(2)], "behavior": [behavior()]}))]
    sent += [gripper(sms.step(t, {"dorsal": [dorsal(t)]})) for t in range(12, 160, 10)]
    first = [i for i, v in enumerate(sent) if v != pytest.approx(0.0656)][0]
    assert 1 <= first <= 12  # a short while at the fixed MGA (the maximum)
    assert sent[first:] == [pytest.approx(0.026)] * (len(sent) - first)  # then Eq. 10's value
    touched = gripper(sms.step(162, {"dorsal": [dorsal(162, touch_left=5.0)]}))
    assert touched == pytest.approx(0.0656)  # a collision of a fingertip: the hand opens fully
    after = [gripper(sms.step(t, {"dorsal": [dorsal(t)]})) for t in range(172, 240, 10)]
    assert after[-1] == pytest.approx(0.026)  # the touch over, the specified aperture again
    assert sms.running().specified.values == {"grip_aperture": pytest.approx(0.026)}  # neither peak is specified


def test_the_context_binding_is_used_when_the_skill_is_unfamiliar():
    sms = core(specification=dataclasses.replace(declared("sms").specification, dorsal_association=False))
    bindings = {"object": "object", "size": "large", "width": 0.04}
    sms.step(2, {"dorsal": [dorsal(2)], "behavior": [behavior(bindings=bindings)]})
    specified = sms.running().specified
    assert specified.source == "context" and 1.0 <= specified.rate <= 1.1
    assert specified.values["grip_aperture"] == pytest.approx(specified.rate * 0.04 * 1.2 - 0.004)


def test_the_same_seed_and_inputs_give_the_same_outputs():
    def outputs():
        specification = dataclasses.replace(declared("sms").specification, dorsal_association=False)
        sms = SmsCore(declared("sms", specification=specification), seed=11)
        got = [sms.step(2, {"dorsal": [dorsal(2)], "behavior": [behavior()]})]
        got += [sms.step(t, {"dorsal": [dorsal(t, touch_left=0.5 * (t % 3 == 0))]}) for t in range(12, 400, 10)]
        return got

    assert outputs() == outputs()


def test_the_whole_mind_grips_through_the_conscious_path():
    """Every core of mind.toml in one process: the behavior comes from the broadcast; the SMS grips."""
    from services.runtime.declarations import read
    from services.runtime.inprocess import InProcessMind
    from services.runtime.paths import SCENARIOS
    from services.runtime.wiring import wiring

    declaration = read(SCENARIOS / "grip.toml")
    mind = InProcessMind.build(wiring(), declaration, seed=0)
    log = mind.run(2500)
    truth = [m for m in log if m.key.endswith("/sim/truth")][-1].body
    assert truth["object_lifted"]
    # the agent became aware of its own execution: the expectation codelet's findings won the competition
    broadcasts = [m.body["coalition"] for m in log if m.key.endswith("/global_workspace/broadcast")]
    found = [n["id"] for c in broadcasts if c["codelet"] == "expectation:grip" for n in c["nodes"]]
    assert found == ["initial", "holding", "final"], found
