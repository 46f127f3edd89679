"""The grip declaration's mind under either action selection: from the broadcast to the selected behavior."""

from __future__ import annotations

import pytest

from services.runtime.wiring import wiring
from tests.support.declared import declared

from .harness import Mind, frame

SMALL = [{"id": "box", "width": 0.025, "height": 0.05, "distance": 0.3}]


def grip_mind(selection: str) -> Mind:
    """The cognitive cores as scenarios/grip.toml declares them, with the given action selection."""
    cores = {}
    for module in wiring().modules.values():
        if module.name in ("sim", "sms") or not module.core:
            continue
        changes = {"selection": selection} if module.name == "procedural" else {}
        cores[module.name] = module.core_class()(declared(module.name, **changes), seed=0)
    return Mind(cores)


def latency(selection: str, body) -> tuple[int, int, dict]:
    """Ticks from the broadcast that recruited the first published behavior to its recruiting step and to it.

    (For the grip that is the grasp target's broadcast, which follows the object's.)
    """
    m = grip_mind(selection)
    m.run(range(600), lambda t: body() if t % 10 == 0 else None)
    behavior = m.log["procedural/behavior"][0]
    broadcast = next(
        b.tick
        for b in m.log["global_workspace/broadcast"]
        if any(n["id"] in behavior.body["context"] for n in b.body["coalition"]["nodes"])
    )
    p = m.cores["procedural"].params
    recruited = next(t for t in range(broadcast + 1, broadcast + p.period + 1) if t % p.period == p.phase)
    return recruited - broadcast, behavior.tick - broadcast, behavior.body


@pytest.mark.parametrize("selection", ["basic", "behavior_network"])
def test_the_grip_declaration_selects_grip_for_the_object_and_stop_for_the_stop_stimulus(selection):
    # Either selector takes LIDA's 60-110 ms from the broadcast with the grip declaration: basic as its
    # candidate threshold (from 1.0, 0.0035 per tick) falls under the behavior's activation; the network as
    # theta (0.45 x 0.99 per tick) falls under a lone module's pi = 0.2, after 81 ticks, rounded up to a step.
    period = declared("procedural").period
    for stimulus, scheme in ((lambda: frame(vision=SMALL), "grip"), (lambda: frame(stimuli=["stop"]), "stop")):
        recruited, chosen, body = latency(selection, stimulus)
        assert body["scheme"] == scheme
        assert 60 <= chosen <= 110, chosen
        if selection == "behavior_network":
            assert chosen == recruited + -(-81 // period) * period
        if scheme == "grip":
            assert body["bindings"]["object"] == "object" and body["bindings"]["size"] == "small"
