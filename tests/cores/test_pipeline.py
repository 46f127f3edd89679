"""The five cognitive cores chained by hand: sensor frames in, behaviors out (the grip loop's mind side)."""

from __future__ import annotations

from services.global_workspace import GlobalWorkspaceCore
from services.perception import PerceptionCore
from services.procedural import ProceduralCore
from services.sensory_memory import SensoryMemoryCore
from services.workspace import WorkspaceCore
from tests.support.declared import declared

from .harness import Mind, frame

SENSING_PERIOD = 10  # the simulator's default sensing period (ticks)
SMALL = [{"id": "box", "width": 0.025, "height": 0.05, "distance": 0.3}]
LARGE = [{"id": "box", "width": 0.05, "height": 0.05, "distance": 0.3}]


def mind(**periods: int) -> Mind:
    """The five cores as the grip declaration has them (a module's period can be changed: name=period).

    A changed period keeps the declared phase where it fits, so each module still steps one tick
    after the module it consumes from.
    """
    classes = {
        "sensory_memory": SensoryMemoryCore,
        "perception": PerceptionCore,
        "workspace": WorkspaceCore,
        "global_workspace": GlobalWorkspaceCore,
        "procedural": ProceduralCore,
    }
    cores = {}
    for i, (name, core) in enumerate(classes.items()):
        params = declared(name)
        if name in periods:
            params = declared(name, period=periods[name], phase=params.phase % periods[name])
        cores[name] = core(params, seed=i)
    return Mind(cores)


def sensing(body_at):
    """Frames every SENSING_PERIOD ticks, body_at(tick) giving the body (or None)."""
    return lambda t: body_at(t) if t % SENSING_PERIOD == 0 else None


def behaviors(m: Mind) -> list[tuple[int, dict]]:
    return [(msg.tick, msg.body) for msg in m.log["procedural/behavior"]]


def first_tick(m: Mind, key: str) -> int:
    return m.log[key][0].tick


# LIDA's cycle (Madl, Baars & Franklin 2011), in ticks of 1 ms after the stimulus' onset, as the README
# gives it: the grip declaration's parameters are set to keep it.
RECOGNISED, BROADCAST, SELECTED, AFTER_BROADCAST = (80, 100), (200, 280), (260, 390), (60, 110)


def within(tick: int, bounds: tuple[int, int]) -> bool:
    return bounds[0] <= tick <= bounds[1]


def test_seeing_a_small_object_leads_to_a_grip_behavior_with_its_size_bound():
    m = mind()
    m.run(range(400), sensing(lambda t: frame(vision=SMALL)))
    chosen = behaviors(m)
    assert chosen, "no behavior was selected"
    tick, first = chosen[0]
    assert within(tick, SELECTED), tick
    assert first["action"] == "grip" and first["scheme"] == "grip"
    assert first["bindings"] == {"object": "object", "size": "small", "width": 0.025}
    assert first["context"] == ["grasp_target"] and first["result"] == ["holding"]
    assert 0.0 <= first["activation"] <= 1.0
    # one hop per tick: frame 0 -> features 1; then each module publishes on its own phase (period 10),
    # one tick after the module it consumes from: percept 2, situation 3, broadcast 4, behavior 5
    assert first_tick(m, "sensory_memory/features") == 1
    assert first_tick(m, "workspace/situation") == first_tick(m, "perception/percept") + 1
    phases = {"perception/percept": 2, "workspace/situation": 3, "global_workspace/broadcast": 4}
    assert {key: first_tick(m, key) % 10 for key in phases} == phases
    assert tick % 10 == 5


def test_the_stop_stimulus_keeps_the_timing_of_lidas_cycle():
    m = mind()
    m.run(range(400), sensing(lambda t: frame(stimuli=["stop"])))
    percepts = m.log["perception/percept"]
    recognised = next(msg.tick for msg in percepts if any(n["id"] == "stop" for n in msg.body["nodes"]))
    broadcast = first_tick(m, "global_workspace/broadcast")
    tick, chosen = behaviors(m)[0]
    assert within(recognised, RECOGNISED) and within(broadcast, BROADCAST) and within(tick, SELECTED)
    assert within(tick - broadcast, AFTER_BROADCAST)
    assert chosen["action"] == "stop" and chosen["scheme"] == "stop"


def test_the_percept_carries_the_semantic_size_and_the_dorsal_stream_the_true_width():
    m = mind()
    m.run(range(120), sensing(lambda t: frame(vision=SMALL)))
    obj = next(n for body in m.bodies("perception/percept") for n in body["nodes"] if n["id"] == "object")
    assert obj["size"] == "small" and obj["width"] == 0.025
    dorsal = m.bodies("sensory_memory/dorsal")[0]
    assert dorsal["frame_tick"] == 0
    assert dorsal["values"]["object_width"] == 0.025 and dorsal["values"]["aperture"] == 0.0656


def test_a_large_object_is_bound_as_large():
    m = mind()
    m.run(range(400), sensing(lambda t: frame(vision=LARGE)))
    assert behaviors(m)[0][1]["bindings"] == {"object": "object", "size": "large", "width": 0.05}


def test_stop_follows_grip_when_the_experimenter_says_stop_while_the_object_is_seen():
    stop_at = 400
    m = mind()
    m.run(range(1000), sensing(lambda t: frame(vision=SMALL, stimuli=["stop"] if t >= stop_at else [])))
    actions = [(t, b["action"]) for t, b in behaviors(m)]
    assert actions[0][1] == "grip" and actions[0][0] < stop_at
    # the object's coalitions still compete for attention, so the stop comes somewhat later than alone
    assert any(a == "stop" and stop_at < t < stop_at + 500 for t, a in actions), actions


def test_nothing_seen_nothing_done():
    m = mind()
    m.run(range(300), sensing(lambda t: frame()))
    assert behaviors(m) == []
    assert m.bodies("global_workspace/broadcast") == []


def test_the_grip_loop_also_works_with_other_periods():
    m = mind(sensory_memory=2, perception=5, workspace=5, global_workspace=20, procedural=20)
    m.run(range(500), sensing(lambda t: frame(vision=SMALL)))
    chosen = behaviors(m)
    assert chosen and within(chosen[0][0], SELECTED)
    assert chosen[0][1]["bindings"] == {"object": "object", "size": "small", "width": 0.025}


def test_the_same_inputs_give_the_same_messages():
    runs = []
    for _ in range(2):
        m = mind()
        m.run(range(600), sensing(lambda t: frame(vision=SMALL, stimuli=["stop"] if t > 150 else None)))
        runs.append({k: [(x.tick, x.seq, x.body) for x in v] for k, v in m.log.items()})
    assert runs[0] == runs[1]
