"""The finger world of chapter 7: the screen, the finger's two forces, the priming experimenter's trials."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import pytest

from services.runtime.envelope import Message
from services.runtime.schemas import registry
from sim.core import SimCore, SimParams
from sim.experimenter import LiftTrials, PrimingTrials, PushTrials
from sim.finger_world import DISPLAY, LIMIT, MOTORS, FingerWorld
from sim.sensors import SensorSpec, SensorSuite
from sim.world import WORLDS_DIR

POINT = WORLDS_DIR / "point.xml"
D = 0.10 / math.sqrt(2.0)  # each coordinate of a place, m (0.10 m from the fixation)
#: A quick schedule: fixation 20, prime 10, tail 30 ticks.
QUICK = PrimingTrials(enabled=True, trials=2, fixation=20, prime=10, tail=30)


def finger(priming: PrimingTrials = QUICK, sensing_period: int = 1, **kwargs: Any) -> SimParams:
    """Parameters of the finger world with ``priming``."""
    return SimParams(robot="finger", world="point.xml", sensing_period=sensing_period, priming=priming, **kwargs)


def motor(**forces: float) -> SimpleNamespace:
    """A motor message setting the named forces (N)."""
    return SimpleNamespace(body={"commands": [{"motor": m, "value": v} for m, v in forces.items()]})


def run(core: SimCore, ticks: int, commands: dict[int, SimpleNamespace] | None = None) -> dict[int, dict[str, Any]]:
    """Step ``core`` through ``ticks`` ticks with the commands at their ticks; each frame by tick (sensors, truth)."""
    commands = commands or {}
    out = {}
    for tick in range(ticks):
        step = core.step(tick, {"motor": [commands[tick]]} if tick in commands else {})
        if step:
            out[tick] = {"sensors": step["sensors"][0], "truth": step["truth"][0]}
    return out


def shown(frame: dict[str, Any]) -> set[str]:
    """The display items a frame shows."""
    return {name for name, on in frame["display"].items() if on == 1.0}


def drive(world: FingerWorld, ticks: int, **forces: float) -> list[float]:
    """Hold ``forces`` for ``ticks`` physics steps; the finger's speed after each, m/s."""
    world.apply([{"motor": m, "value": v} for m, v in forces.items()])
    speeds = []
    for _ in range(ticks):
        world.step()
        speeds.append(math.hypot(*world.velocity()))
    return speeds


@pytest.fixture
def world() -> FingerWorld:
    return FingerWorld(POINT, arrival=0.010)


# ---------------------------------------------------------------- the world


def test_model_builds_and_its_geometry_comes_from_the_file(world: FingerWorld) -> None:
    assert world.model.opt.timestep == 0.001
    assert world.motors == (*MOTORS, LIMIT) == ("force_ur", "force_dl", "force_limit")
    g = world.geometry.as_dict()
    assert g["places"]["ur"] == pytest.approx([D, D]) and g["places"]["dl"] == pytest.approx([-D, -D])
    assert (g["max_force"], g["finger_mass"], g["damping"], g["arrival"]) == pytest.approx((2.0, 0.05, 2.0, 0.010))
    assert world.position() == (0.0, 0.0) and world.distance("ur") == pytest.approx(0.10, abs=1e-12)
    assert world.places() == pytest.approx({"ur_x": D, "ur_y": D, "dl_x": -D, "dl_y": -D})
    drive(world, 500)
    assert world.position() == (0.0, 0.0)  # no force, no gravity on the screen: it stays


def test_the_top_speed_is_the_maximal_force_over_the_damping(world: FingerWorld) -> None:
    """10 N is clipped to the movement's limit, 1.2 N: the speed approaches 1.2 / 2 = 0.6 m/s and never exceeds it."""
    speeds = drive(world, 500, force_ur=10.0, force_limit=1.2)
    assert max(speeds) <= 0.6 + 1e-9
    assert speeds[-1] == pytest.approx(0.6, abs=1e-4)
    tau = world.geometry.finger_mass / world.geometry.damping  # 25 ms
    assert speeds[24] == pytest.approx(0.6 * (1.0 - math.exp(-25e-3 / tau)), rel=0.03)  # one time constant
    x, y = world.position()
    assert x == pytest.approx(y) and x > 0.0  # straight along the diagonal toward ur
    assert world.truth()["force"] == 1.2 and world.truth()["commanded"] == [10.0, 0.0]
    assert world.truth()["limit"] == 1.2


def test_the_limit_is_the_agents_up_to_the_ctrlrange(world: FingerWorld) -> None:
    """No limit set: the ctrlrange (2 N); a limit above it is the ctrlrange; a restart forgets the agent's."""
    drive(world, 1, force_ur=10.0)
    assert world.truth()["force"] == 2.0 and world.truth()["limit"] == 2.0
    drive(world, 1, force_limit=1.5)
    assert world.truth()["force"] == 1.5
    drive(world, 1, force_limit=7.0)
    assert world.truth()["force"] == 2.0 and world.truth()["limit"] == 2.0
    drive(world, 1, force_limit=1.0, force_dl=12.0)
    assert world.truth()["force"] == -1.0  # the limit holds both ways
    world.restart()
    assert world.truth()["limit"] == 2.0 and world.truth()["commanded"] == [0.0, 0.0]


def test_the_arrival_period_slows_the_finger_linearly_to_rest_on_the_place(world: FingerWorld) -> None:
    """Dong's arrival period (line 1611): from its speed and distance then, the speed falls linearly to rest."""
    world.apply([{"motor": "force_ur", "value": 1.2}, {"motor": "force_limit", "value": 1.2}])
    while world.distance("ur") > 0.010:
        world.step()
    entry = math.hypot(*world.velocity())
    assert 0.55 < entry <= 0.6
    world.arrive_at("ur")
    speeds = [entry]
    while world.arriving():
        world.step()
        speeds.append(math.hypot(*world.velocity()))
        world.apply([{"motor": "force_ur", "value": 5.0}])  # ignored in the arrival period
        assert world.truth()["force"] == 0.0 and world.truth()["arriving"]
    falls = [a - b for a, b in zip(speeds, speeds[1:], strict=False)]
    assert max(falls) - min(falls[:-1]) < 1e-9  # linear in time (the last step only reaches 0)
    assert falls[0] == pytest.approx(entry * entry / (2 * 0.010) * 1e-3, rel=0.05)
    assert world.arrived() and speeds[-1] == 0.0
    assert world.distance("ur") < 0.0006  # on the place, within one step's travel
    drive(world, 50)
    assert world.arrived() and world.distance("ur") < 0.0006  # and it stays at rest

def test_forces_add_along_the_diagonal(world: FingerWorld) -> None:
    both = FingerWorld(POINT, arrival=0.010)
    drive(both, 200, force_ur=1.0, force_dl=0.4)
    drive(world, 200, force_ur=0.6)
    assert both.position() == pytest.approx(world.position(), abs=1e-12)
    assert both.truth()["force"] == pytest.approx(0.6)
    toward_dl = FingerWorld(POINT, arrival=0.010)
    drive(toward_dl, 200, force_ur=0.2, force_dl=0.8)
    x, y = toward_dl.position()
    assert x == pytest.approx(-world.position()[0]) and x == pytest.approx(y) and x < 0.0


@pytest.mark.parametrize("value", [-0.1, float("nan"), float("inf")])
@pytest.mark.parametrize("name", MOTORS)
def test_bad_force_values_are_rejected_naming_the_motor(world: FingerWorld, name: str, value: float) -> None:
    with pytest.raises(ValueError, match=name):
        world.apply([{"motor": name, "value": value}])
    assert world.truth()["commanded"] == [0.0, 0.0]
    with pytest.raises(KeyError, match="force_ur"):
        world.apply([{"motor": "joint1", "value": 0.1}])


def test_a_bad_command_to_the_core_is_dropped_and_recorded() -> None:
    core = SimCore(finger(), seed=0)
    out = core.step(0, {"motor": [motor(force_ur=-1.0, force_dl=0.5)]})
    assert len(core.rejected) == 1 and "force_ur" in core.rejected[0]
    assert out["truth"][0]["commanded"] == [0.0, 0.5]  # the valid command of the message still applies


# ---------------------------------------------------------------- the trials


@pytest.mark.parametrize("blank", [0, 20, 50])
@pytest.mark.parametrize("consistent", [True, False])
def test_the_phase_schedule_shows_disks_then_rings(consistent: bool, blank: int) -> None:
    """fixation [0, 20), prime [20, 30), blank [30, 30 + blank), mask from 30 + blank; target ur (trial 0)."""
    priming = PrimingTrials(enabled=True, trials=1, blank=blank, consistent=consistent, fixation=20, prime=10,
                            timeout=40, tail=30)  # fmt: skip
    frames = run(SimCore(finger(priming), seed=0), 30 + blank + 40 + 30 + 10)
    mask = 30 + blank
    red, green = ("ur", "dl") if consistent else ("dl", "ur")
    expected: dict[str, set[str]] = {
        "fixation": {"fixation"},
        "prime": {"fixation", f"red_disk_{red}", f"green_disk_{green}"},
        "blank": {"fixation"},
        "mask": {"fixation", "red_ring_ur", "green_ring_dl"},
        "tail": {"fixation"},
        "done": {"fixation"},
    }
    for tick, frame in frames.items():
        phase = ("fixation" if tick < 20 else "prime" if tick < 30 else "blank" if tick < mask
                 else "mask" if tick < mask + 40 else "tail" if tick < mask + 70 else "done")  # fmt: skip
        truth = frame["truth"]
        assert truth["phase"] == phase, tick
        assert shown(frame["sensors"]) == expected[phase], tick
        assert set(frame["sensors"]["display"]) == set(DISPLAY)
    truth = frames[mask]["truth"]
    assert (truth["trial"], truth["target"], truth["prime_place"]) == (0, "ur", red)
    assert (truth["trial_start"], truth["prime_onset"], truth["mask_onset"]) == (0, 20, mask)
    assert (truth["blank"], truth["consistent"]) == (blank, consistent)


def test_phase_boundaries_do_not_depend_on_the_sensing_period() -> None:
    priming = PrimingTrials(enabled=True, trials=3, blank=10, consistent=False, fixation=23, prime=10, tail=17)
    commands = {33: motor(force_ur=1.2), 400: motor(force_ur=0.0, force_dl=1.2), 800: motor(force_ur=1.2)}
    every = run(SimCore(finger(priming), seed=0), 1200, commands)
    fives = run(SimCore(finger(priming, sensing_period=5), seed=0), 1200, commands)
    assert set(fives) == set(range(0, 1200, 5))
    assert all(fives[tick] == every[tick] for tick in fives)


def test_force_ur_alone_arrives_and_the_next_trial_starts_back_at_the_fixation() -> None:
    """It arrives at the tick the distance is first <= 10 mm; the trial ends when the arrival period brings it to
    rest on the target; tail ticks later the finger is back, at rest."""
    core = SimCore(finger(), seed=0)
    mask = 30  # fixation 20 + prime 10 + blank 0
    frames = run(core, 600, {mask: motor(force_ur=1.2, force_limit=1.2)})
    distances = {tick: f["truth"]["distance"] for tick, f in frames.items() if f["truth"]["trial"] == 0}
    arrival = min(tick for tick, d in distances.items() if tick >= mask and d <= 0.010)
    truth = frames[arrival]["truth"]
    assert truth["arrived"] == arrival and truth["ended"] == -1 and truth["phase"] == "mask" and truth["arriving"]
    assert frames[arrival - 1]["truth"]["arrived"] == -1 and distances[arrival - 1] > 0.010
    end = next(tick for tick, f in frames.items() if f["truth"]["ended"] >= 0)
    assert frames[end]["truth"]["ended"] == end and frames[end]["truth"]["phase"] == "tail"
    assert 30 <= end - arrival <= 40  # 2 d / v0: 20 mm at 0.6 m/s
    assert distances[end] < 0.0006 and frames[end]["truth"]["velocity"] == [0.0, 0.0]
    assert shown(frames[end]["sensors"]) == {"fixation"}  # the masks are gone once it rests
    assert "red_ring_ur" in shown(frames[end - 1]["sensors"])
    assert 0.17 <= (arrival - mask + 1) / 1000 <= 0.18  # from rest: 0.09 m at up to 0.6 m/s, tau 25 ms
    start = end + 30  # the tail
    assert frames[start - 1]["truth"]["trial"] == 0 and frames[start - 1]["truth"]["phase"] == "tail"
    nxt = frames[start]["truth"]
    assert (nxt["trial"], nxt["trial_start"], nxt["phase"], nxt["target"]) == (1, start, "fixation", "dl")
    assert nxt["finger"] == [0.0, 0.0] and nxt["velocity"] == [0.0, 0.0]
    assert nxt["commanded"] == [0.0, 0.0] and nxt["force"] == 0.0  # the experimenter zeroed the held force
    assert (nxt["arrived"], nxt["ended"]) == (-1, -1) and nxt["distance"] == pytest.approx(0.10)


def test_arrival_is_checked_on_every_tick_not_only_on_sensing_ticks() -> None:
    every = run(SimCore(finger(), seed=0), 400, {30: motor(force_ur=1.2)})
    arrival = next(f["truth"]["arrived"] for f in every.values() if f["truth"]["arrived"] >= 0)
    sparse = run(SimCore(finger(sensing_period=7), seed=0), 400, {30: motor(force_ur=1.2)})
    assert arrival % 7 != 0  # so the frames of period 7 could not have seen it happen
    assert next(f["truth"]["arrived"] for f in sparse.values() if f["truth"]["arrived"] >= 0) == arrival


def test_a_trial_times_out_without_arrival() -> None:
    priming = PrimingTrials(enabled=True, trials=2, fixation=20, prime=10, timeout=50, tail=30)
    frames = run(SimCore(finger(priming), seed=0), 200)
    mask = 30
    assert frames[mask + 49]["truth"]["phase"] == "mask" and frames[mask + 50]["truth"]["phase"] == "tail"
    truth = frames[mask + 50]["truth"]
    assert (truth["ended"], truth["arrived"]) == (mask + 50, -1)
    assert frames[mask + 80]["truth"]["trial"] == 1 and frames[mask + 80]["truth"]["trial_start"] == mask + 80


def test_after_the_last_trial_only_the_fixation_is_shown() -> None:
    priming = PrimingTrials(enabled=True, trials=1, fixation=20, prime=10, timeout=20, tail=30)
    frames = run(SimCore(finger(priming), seed=0), 300)
    assert frames[79]["truth"]["phase"] == "tail" and frames[80]["truth"]["phase"] == "done"  # ended 50, tail 30
    assert all(shown(frames[t]["sensors"]) == {"fixation"} and frames[t]["truth"]["trial"] == 0 for t in range(50, 300))


def test_before_the_first_trial_there_is_no_target() -> None:
    frames = run(SimCore(finger(PrimingTrials(enabled=True, first=50)), seed=0), 60)
    truth = frames[49]["truth"]
    assert (truth["trial"], truth["phase"], truth["target"], truth["distance"]) == (-1, "tail", None, None)
    assert frames[50]["truth"]["trial"] == 0 and frames[50]["truth"]["phase"] == "fixation"


@pytest.mark.parametrize(
    ("side", "targets"),
    [("alternate", ["ur", "dl", "ur", "dl"]), ("ur", ["ur"] * 4), ("dl", ["dl"] * 4)],
)
def test_the_target_side_trial_by_trial(side: str, targets: list[str]) -> None:
    priming = PrimingTrials(enabled=True, trials=4, fixation=5, prime=5, timeout=10, tail=5, side=side)
    frames = run(SimCore(finger(priming), seed=0), 200)
    assert [frames[30 * k + 10]["truth"]["target"] for k in range(4)] == targets
    assert [frames[30 * k + 10]["truth"]["trial"] for k in range(4)] == [0, 1, 2, 3]


def test_random_sides_come_from_the_seed() -> None:
    priming = PrimingTrials(enabled=True, trials=40, side="random")
    targets = [[f["truth"]["target"] for f in run(SimCore(finger(priming), seed=seed), 40).values()][-1]
               for seed in range(12)]  # fmt: skip
    again = [[f["truth"]["target"] for f in run(SimCore(finger(priming), seed=seed), 40).values()][-1]
             for seed in range(12)]  # fmt: skip
    assert targets == again and set(targets) == {"ur", "dl"}


def test_the_display_may_be_delayed() -> None:
    frames = run(SimCore(finger(sensors=SensorSuite(display=SensorSpec(delay_ticks=3))), seed=0), 40)
    assert "red_disk_ur" not in shown(frames[22]["sensors"]) and "red_disk_ur" in shown(frames[23]["sensors"])
    assert frames[23]["truth"]["phase"] == "prime" and frames[20]["truth"]["phase"] == "prime"


# ---------------------------------------------------------------- frames, schemas, determinism


def test_frames_fit_the_schemas_and_runs_are_deterministic() -> None:
    reg = registry()
    params = finger(PrimingTrials(enabled=True, trials=3, side="random", first=5), sensing_period=5,
                    sensors=SensorSuite(finger=SensorSpec(noise_std=0.0005)))  # fmt: skip
    commands = {40: motor(force_ur=1.2, force_dl=0.3), 300: motor(force_dl=2.0)}
    a = run(SimCore(params, seed=4), 1500, commands)
    assert a == run(SimCore(params, seed=4), 1500, commands)
    b = run(SimCore(params, seed=5), 1500, commands)
    assert [f["sensors"]["finger"] for f in a.values()] != [f["sensors"]["finger"] for f in b.values()]
    for frame in a.values():
        for channel, schema in (("sensors", "sensor_frame"), ("truth", "ground_truth")):
            s = reg[schema]
            assert s.errors(Message(s.name, s.version, "sim", 0, 0, frame[channel])) is None
    frame = a[100]
    assert set(frame["sensors"]) == {"finger", "display", "places"}
    assert set(frame["sensors"]["places"]) == {"ur_x", "ur_y", "dl_x", "dl_y"}
    assert set(frame["truth"]) == {
        "trial", "phase", "blank", "consistent", "target", "prime_place", "trial_start", "prime_onset",
        "mask_onset", "arrived", "ended", "finger", "velocity", "distance", "commanded", "force", "limit", "arriving",
    }  # fmt: skip
    noise = [f["sensors"]["finger"]["x"] - f["truth"]["finger"][0] for f in a.values()]
    assert 0.0003 < math.sqrt(sum(n * n for n in noise) / len(noise)) < 0.0007


def test_the_geometry_is_published_by_the_core() -> None:
    g = SimCore(finger(), seed=0).geometry
    assert set(g) == {"fixation", "places", "arrival", "max_force", "finger_mass", "damping"}
    assert g["max_force"] == 2.0 and g["places"]["ur"] == pytest.approx([D, D])


@pytest.mark.parametrize(
    ("params", "message"),
    [
        (finger(PrimingTrials(blank=-5)), "priming.blank: expected an integer >= 0, got -5"),
        (finger(PrimingTrials(trials=0)), "priming.trials: expected an integer >= 1"),
        (finger(PrimingTrials(prime=0)), "priming.prime: expected an integer >= 1"),
        (finger(PrimingTrials(fixation=-1)), "priming.fixation: expected an integer >= 0"),
        (finger(PrimingTrials(timeout=0)), "priming.timeout: expected an integer >= 1"),
        (finger(PrimingTrials(tail=0)), "priming.tail: expected an integer >= 1"),
        (finger(PrimingTrials(first=-1)), "priming.first: expected an integer >= 0"),
        (finger(PrimingTrials(blank=1.5)), "priming.blank: expected an integer"),  # type: ignore[arg-type]
        (finger(PrimingTrials(arrival=0.0)), "priming.arrival: expected a number > 0"),
        (finger(PrimingTrials(arrival=float("nan"))), "priming.arrival: expected a number > 0"),
        (finger(PrimingTrials(side="left")), "priming.side: expected one of alternate, ur, dl, random"),
        (finger(PrimingTrials(consistent="yes")), "priming.consistent: expected true or false"),  # type: ignore[arg-type]
        (SimParams(robot="finger"), "world: expected point.xml for robot 'finger'"),
        (SimParams(world="point.xml"), "world: expected a grip world"),
        (SimParams(robot="wheeled", world="point.xml"), "world: expected push.xml"),
        (SimParams(priming=PrimingTrials(enabled=True)), "priming.enabled: expected robot \"finger\""),
        (SimParams(robot="wheeled", world="push.xml", priming=PrimingTrials(enabled=True)), "priming.enabled"),
        (finger(push=PushTrials(enabled=True)), "push.enabled: expected robot \"wheeled\""),
        (finger(take_away_at=5), "take_away_at: expected the default for robot 'finger'"),
        (finger(lift=LiftTrials(enabled=True, masses=[0.1], stops=[100])), "lift.enabled: expected the default"),
        (finger(sensors=SensorSuite(display=SensorSpec(noise_std=0.1))), "display.noise_std: expected 0"),
    ],
)
def test_bad_params_are_rejected_naming_the_field(params: SimParams, message: str) -> None:
    with pytest.raises(ValueError, match=rf"^{message}"):
        params.check()
