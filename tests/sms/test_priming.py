"""Motor priming with tension in the extended SMS (Dong 2016, ch. 7), on the core."""

from __future__ import annotations

import json
import math
from pathlib import Path

import jsonschema_rs
import pytest

from services.runtime import Message
from services.sms.core import VOCABULARY, SmsCore, SmsParams
from services.sms.network import NetworkError
from services.sms.network_reader import parse_network
from services.sms.priming import PrimingParams, Tension, TensionParams

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = jsonschema_rs.validator_for(json.loads((ROOT / "schemas" / "priming.json").read_text()))
D = 0.1 / math.sqrt(2)  # the places' coordinates (m)
TEMPLATES = {"point_ur": "point_ur", "point_dl": "point_dl"}
N_PER_UNIT = 0.15  # the networks' newtons per unit of a plan's power (point_ur.toml, point_dl.toml)


def msg(body: dict, tick: int) -> Message:
    return Message("test", 1, "test", 0, tick, body)


def dorsal(finger: tuple[float, float] = (0.0, 0.0), **shown: float) -> dict[str, float]:
    """A frame of the finger world as the dorsal stream carries it."""
    values = {"finger_x": finger[0], "finger_y": finger[1], "display_fixation": 1.0,
              "places_ur_x": D, "places_ur_y": D, "places_dl_x": -D, "places_dl_y": -D}
    for colour in ("red", "green"):
        for shape in ("disk", "ring"):
            for place in ("ur", "dl"):
                values[f"display_{colour}_{shape}_{place}"] = float(shown.get(f"{colour}_{shape}_{place}", 0.0))
    return values


def core(expected: tuple[str, ...] = ("point_ur", "point_dl"), **priming) -> SmsCore:
    params = SmsParams(period=1, networks=["point_ur.toml", "point_dl.toml"], templates=TEMPLATES,
                       priming=PrimingParams(expected=list(expected), **priming))
    return SmsCore(params, 0)


def step(sms: SmsCore, tick: int, frame: dict | None = None, action: str | None = None) -> dict:
    inputs: dict[str, list[Message]] = {}
    if frame is not None:
        inputs["dorsal"] = [msg({"values": frame, "frame_tick": tick}, tick)]
    if action is not None:
        inputs["behavior"] = [msg({"action": action, "bindings": {}}, tick)]
    out = sms.step(tick, inputs)
    for body in out.get("priming", []):
        SCHEMA.validate(body)
    return out


def forces(out: dict) -> dict[str, float]:
    """The forces of this step's commands (motor -> value), without the movement's limit."""
    return {c["motor"]: c["value"] for m in out.get("motor", []) for c in m["commands"] if c["motor"] != "force_limit"}


def limit(out: dict) -> float | None:
    """The movement's maximal total force this step's commands set (N), if any."""
    return next((c["value"] for m in out.get("motor", []) for c in m["commands"] if c["motor"] == "force_limit"), None)


# ----- tension ------------------------------------------------------------------------------
def test_tension_is_zero_when_created_rises_while_waiting_and_falls_once_running():
    t = Tension(TensionParams(), created=100)
    assert t.value(100) == 0.0  # "set to 0 by default" when created
    waiting = [t.value(k) for k in range(100, 240, 10)]
    assert all(b > a for a, b in zip(waiting, waiting[1:], strict=False))  # rises while it waits
    assert t.value(101) > t.value(100)  # observable even at 1 ms
    t.start(150)
    at_start = t.value(150)
    running = [t.value(k) for k in range(150, 260, 10)]
    assert all(b < a for a, b in zip(running, running[1:], strict=False)) or running[-1] == 0.0  # falls once it runs
    assert t.value(151) < at_start
    assert t.value(150 + 200) == 0.0  # and quickly: all of it let go, never below 0


def test_tension_rises_quickly_at_first_then_slower_and_stops():
    """The shape of Dong's agent: the n-th tick of waiting adds growth - slowing * n (never less than 0)."""
    p = TensionParams(growth=14.5, slowing=0.1)
    assert p.waited(1) == pytest.approx(14.4)
    assert p.waited(2) - p.waited(1) == pytest.approx(14.3)
    assert p.waited(300) == p.waited(145) == pytest.approx(1044.0)  # it stops rising
    gains = [p.waited(k + 10) - p.waited(k) for k in range(0, 140, 10)]
    assert all(b < a for a, b in zip(gains, gains[1:], strict=False))  # slower and slower
    assert TensionParams(growth=2.0, slowing=0.0).waited(50) == pytest.approx(100.0)  # slowing 0: linear
    assert TensionParams(growth=0.0).waited(50) == 0.0  # growth off: no tension at all


def test_two_plans_tensions_differ_by_how_long_each_waited_not_only_by_the_gap():
    """With the rise slowing, the same 40 ticks between two plans weigh less the longer both wait."""
    p = TensionParams()
    soon = p.waited(100) - p.waited(60)
    late = p.waited(130) - p.waited(90)
    assert soon > late > 0


def test_a_running_plan_lets_go_of_its_tension_at_its_release_rate():
    t = Tension(TensionParams(release=8.0), created=0)
    t.start(100)
    assert t.value(101) == pytest.approx(t.at_start - 8.0)
    assert t.force(101) == pytest.approx(0.02 * (t.at_start - 8.0))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [("growth", -1.0, "tension.growth"), ("release", 0.0, "tension.release"),
     ("to_force", float("nan"), "tension.to_force"), ("force", -1.0, "force")],
)
def test_bad_priming_parameters_name_the_key(field, value, message):
    kwargs = {"force": value} if field == "force" else {"tension": TensionParams(**{field: value})}
    with pytest.raises(ValueError, match=f"priming.{message}"):
        SmsParams(priming=PrimingParams(expected=["point_ur"], **kwargs)).check()


def test_an_expected_template_needs_a_priming_table():
    with pytest.raises(ValueError, match="priming.expected: 'push'"):
        SmsCore(SmsParams(networks=["push.toml", "point_ur.toml"], priming=PrimingParams(expected=["push"])), 0)


def test_a_priming_table_binding_no_value_names_the_key():
    text = (ROOT / "services/sms/networks/point_ur.toml").read_text()
    bad = text.replace('bind = { target_x = "places_ur_x"', 'bind = { aim = "places_ur_x"')
    with pytest.raises(NetworkError, match=r"priming\.bind\.aim"):
        parse_network(bad, "bad.toml", VOCABULARY)


# ----- priming, starting, summing -------------------------------------------------------------
def test_the_prime_specifies_a_ready_plan_before_any_behavior():
    sms = core()
    step(sms, 0, dorsal())
    out = step(sms, 5, dorsal(red_disk_ur=1, green_disk_dl=1))
    ready = sms.plans["point_ur"]
    assert ready.ready and not ready.stopped
    assert ready.plan.values["target_x"] == pytest.approx(D)  # specified from the data that primed it
    assert "point_dl" not in sms.plans  # a green prime is not the awaited (red) target
    assert "motor" not in out  # ready, not running: it sends nothing
    (body,) = out["priming"]
    assert body["events"][0] == {"event": "primed", "plan": "point_ur", "tick": 5, "frame_tick": 5}
    later = step(sms, 40, dorsal())
    assert later["priming"][0]["plans"][0]["tension"] > 0  # its tension rises while it waits


def test_without_an_expectation_nothing_is_primed():
    sms = core(expected=())
    step(sms, 5, dorsal(red_disk_ur=1))
    assert sms.plans == {}


def test_the_behavior_starts_every_ready_plan_and_gives_its_own_the_force():
    sms = core(force=10.0)
    step(sms, 5, dorsal(red_disk_ur=1, green_disk_dl=1))  # prime: red up-right
    step(sms, 15, dorsal())  # blank
    step(sms, 25, dorsal(red_ring_dl=1, green_ring_ur=1))  # mask (inconsistent): red down-left
    assert sms.plans["point_ur"].ready and sms.plans["point_dl"].ready
    out = step(sms, 105, dorsal(red_ring_dl=1, green_ring_ur=1), action="point_dl")
    ur, dl = sms.plans["point_ur"], sms.plans["point_dl"]
    assert not ur.ready and not dl.ready  # both started
    assert dl.own and dl.force == 10.0 and ur.force == 0.0
    assert ur.tension.at_start > dl.tension.at_start  # the prime's plan waited longer
    started = [e for e in out["priming"][0]["events"] if e["event"] == "started"]
    assert {e["plan"] for e in started} == {"point_ur", "point_dl"}
    f = forces(out)
    assert f["force_ur"] == pytest.approx(N_PER_UNIT * 0.02 * ur.tension.at_start)  # the tension's force
    assert f["force_dl"] == pytest.approx(N_PER_UNIT * max(0.02 * dl.tension.at_start, 10.0))  # at least the behavior's


def test_forces_of_plans_on_one_motor_add_up():
    """Two plans of one motor: a network whose command drives force_ur, twice."""
    sms = core()
    text = (ROOT / "services/sms/networks/point_dl.toml").read_text().replace('force_dl = 0.15', 'force_ur = 0.075')
    sms.networks["point_dl"] = parse_network(text, "twin.toml", VOCABULARY)
    step(sms, 5, dorsal(red_disk_ur=1))
    step(sms, 25, dorsal(red_ring_dl=1))
    out = step(sms, 200, dorsal(red_ring_dl=1), action="point_dl")
    ur, dl = sms.plans["point_ur"], sms.plans["point_dl"]
    expected = ur.power(200) * 0.15 + dl.power(200) * 0.075
    (command,) = [c for m in out["motor"] for c in m["commands"] if c["motor"] == "force_ur"]
    assert command["value"] == pytest.approx(expected)
    assert out["motor"][0]["modules"]["finger"] == "point_ur.reach+point_dl.reach"


def test_the_tension_force_dies_away_and_the_behaviors_lasts():
    sms = core(force=10.0)
    step(sms, 5, dorsal(red_disk_ur=1))
    step(sms, 25, dorsal(red_ring_dl=1))
    first = forces(step(sms, 100, dorsal(red_ring_dl=1), action="point_dl"))
    later = forces(step(sms, 300, dorsal((-0.02, -0.02), red_ring_dl=1)))
    assert first["force_ur"] > 0.15 * 10.0 and later["force_ur"] == 0.0  # the prime's plan: tension only, gone
    assert first["force_dl"] > 0.15 * 10.0  # the mask's plan starts above the behavior's force, by its tension
    assert later["force_dl"] == pytest.approx(0.15 * 10.0)  # then the behavior's force stays


def test_the_movement_ends_when_the_behaviors_plan_arrives():
    sms = core()
    step(sms, 5, dorsal(red_disk_ur=1))
    step(sms, 25, dorsal(red_ring_ur=1))  # consistent: the same place, a second target there
    assert list(sms.plans) == ["point_ur", "point_ur#2"]  # no special case: two plans wait
    out = step(sms, 200, dorsal(red_ring_ur=1), action="point_ur")
    assert sms.plans["point_ur#2"].own and not sms.plans["point_ur"].own  # its own: the newest, the mask's
    out = step(sms, 400, dorsal((D - 0.005, D - 0.005), red_ring_ur=1))  # within 10 mm
    assert forces(out) == {"force_ur": 0.0}
    assert sms.plans["point_ur"].stopped and sms.plans["point_ur#2"].stopped
    assert [e["event"] for e in out["priming"][0]["events"]] == ["ended", "ended"]
    again = step(sms, 405, dorsal((D - 0.005, D - 0.005), red_ring_ur=1), action="point_ur")
    assert forces(again) == {"force_ur": 0.0}  # a late duplicate of the behavior: a fresh plan, there at once
    assert sms.plans["point_ur"].stopped


def test_a_behavior_during_a_movement_changes_nothing_and_cues_during_it_prime_nothing():
    sms = core()
    step(sms, 5, dorsal(red_disk_ur=1))
    step(sms, 200, dorsal(red_disk_ur=1), action="point_ur")
    step(sms, 210, dorsal(red_ring_dl=1))  # a cue onset while moving
    assert "point_dl" not in sms.plans
    before = sms.plans["point_ur"]
    step(sms, 220, dorsal(), action="point_dl")
    assert sms.plans["point_ur"] is before and "point_dl" not in sms.plans


def test_the_original_sms_specifies_at_the_behavior_and_ignores_the_prime():
    """Chapter 7's failure of the original SMS: the prime does not reach action execution."""
    outs = {}
    for name, prime in (("consistent", "red_disk_ur"), ("inconsistent", "red_disk_dl"), ("control", None)):
        sms = core(expected=())
        step(sms, 5, dorsal(**({prime: 1} if prime else {})))
        outs[name] = forces(step(sms, 200, dorsal(red_ring_ur=1), action="point_ur"))
    assert outs["consistent"] == outs["inconsistent"] == outs["control"] == {"force_ur": pytest.approx(1.5)}


def test_a_ready_plan_no_behavior_starts_is_given_up():
    sms = core(wait_limit=100)
    step(sms, 5, dorsal(red_disk_ur=1))
    out = step(sms, 200, dorsal())
    assert "point_ur" not in sms.plans
    assert out["priming"][0]["events"][0]["event"] == "given_up"


def test_a_behavior_whose_target_is_not_in_view_is_not_executed():
    """A late behavior of the last trial, arriving at the next one's fixation, has nothing to point at."""
    sms = core()
    out = step(sms, 100, dorsal(), action="point_dl")
    assert sms.plans == {} and "motor" not in out
    assert out["priming"][0]["events"] == [{"event": "unspecified", "plan": "point_dl", "tick": 100}]


def test_every_frame_may_prime_even_two_in_one_step():
    """Frames that arrive together (realtime pacing) are each read: a 10 ms prime is not missed."""
    sms = core()
    frames = [msg({"values": dorsal(red_disk_ur=1), "frame_tick": 5}, 5),
              msg({"values": dorsal(), "frame_tick": 10}, 10)]
    sms.step(12, {"dorsal": frames})
    assert sms.plans["point_ur"].ready


def test_a_movement_that_never_sees_its_arrival_is_abandoned():
    """Frames that come too late can step over the arrival: the movement does not hold up every later trial."""
    sms = core(movement_limit=300)
    step(sms, 5, dorsal(red_disk_ur=1))
    step(sms, 200, dorsal(red_disk_ur=1), action="point_ur")
    assert "motor" in step(sms, 400, dorsal((0.01, 0.01)))
    out = step(sms, 505, dorsal((0.0, 0.0)))  # the finger is back at the fixation: the next trial
    assert [e["event"] for e in out["priming"][0]["events"]] == ["abandoned"]
    assert forces(out) == {"force_ur": 0.0}
    step(sms, 600, dorsal(red_disk_dl=1))
    assert sms.plans["point_dl"].ready  # the next prime readies a plan again


# ----- the movement's maximal total force (lines 1605, 1609) ---------------------------------
def _stray(speedup: float, path: list[float]) -> list[float | None]:
    """The limit the movement sets at each frame while the finger goes along the diagonal by `path` (m toward ur)."""
    sms = core(speedup=speedup)
    step(sms, 5, dorsal(red_disk_dl=1))  # the prime: a plan for dl waits
    step(sms, 10, dorsal())
    step(sms, 20, dorsal(red_ring_ur=1))  # the mask: a plan for ur
    out = step(sms, 30, dorsal(red_ring_ur=1), action="point_ur")
    limits = [limit(out)]
    for k, s in enumerate(path):
        limits.append(limit(step(sms, 31 + k, dorsal((s / math.sqrt(2), s / math.sqrt(2)), red_ring_ur=1))))
    return limits


def test_the_movement_sets_its_maximal_total_force_and_raises_it_the_further_it_strayed():
    """Going the wrong way (toward dl) by up to 20 mm raises the limit by speedup per m; coming back keeps it."""
    path = [-0.005, -0.010, -0.020, -0.010, 0.0, 0.030]
    limits = _stray(5.0, path)
    assert limits[0] == pytest.approx(0.15 * 8.0)  # 1.2 N before it has moved
    assert limits[1:] == pytest.approx([1.2 * (1 + 5.0 * d) for d in (0.005, 0.010, 0.020, 0.020, 0.020, 0.020)])
    assert _stray(0.0, path) == pytest.approx([1.2] * 7)  # no speedup: the same limit throughout


def test_a_movement_that_never_strays_keeps_the_base_limit():
    assert _stray(5.0, [0.005, 0.010, 0.030, 0.060]) == pytest.approx([1.2] * 5)
