"""The cognitive cycle's timing is calibrated, not emergent: the named parameters put it in LIDA's ranges.

The stop scenario in the in-process mind (the same steps as the distributed lockstep mind): with the
grip declaration's calibrated parameters the stop signal is recognised, broadcast and acted on in
Madl, Baars & Franklin's (2011) ranges; with the LIDA Framework's defaults in their place the same
mechanisms run the whole cycle in five ticks, one per hop.
"""

from __future__ import annotations

import pytest

from lida.recordings.timing import timing_of
from services.runtime.declarations import overlay, read
from services.runtime.inprocess import InProcessMind
from services.runtime.paths import SCENARIOS
from services.runtime.wiring import wiring


def stop_timing(changes: dict):
    declaration = overlay(read(SCENARIOS / "stop.toml"), changes)
    return timing_of(InProcessMind.build(wiring(), declaration, seed=0).run(1300), "stop")


def framework_defaults() -> dict:
    """The calibrated parameters set back to the Framework's defaults (the cores' own defaults)."""
    bindings = read(SCENARIOS / "stop.toml")["perception"]["bindings"]
    return {
        # a feature detector excites its node by its detection (weight 1), not a tenth of it
        "perception": {"bindings": [{**b, "weight": 1.0} if b["weight"] > 0 else b for b in bindings]},
        # the CSM merges a percept by max instead of building it up at 0.005 of it per tick
        "workspace": {"integration_rate": 0.0},
        # the candidate threshold starts at 0.8 and lowers 0.1 per 10-tick run, not 1.0 and 0.0035 per tick
        "procedural": {"candidate_threshold": 0.8, "threshold_decay": 0.01},
    }


def test_the_calibrated_parameters_give_lida_s_published_timing():
    timing = stop_timing({})
    assert (timing.recognised, timing.broadcast, timing.behavior) == (82, 234, 315), timing.report()
    assert 80 <= timing.recognised <= 100 and 200 <= timing.broadcast <= 280 and 260 <= timing.behavior <= 390
    assert 60 <= timing.selection_after_broadcast <= 110


@pytest.mark.parametrize(
    ("part", "expected"),
    [
        (None, (2, 4, 5)),  # all three: a tick per hop
        ("perception", (2, 154, 215)),  # recognition on the first frame; the rest as calibrated
        ("workspace", (82, 84, 115)),  # the broadcast as soon as the percept reaches the CSM
        ("procedural", (82, 234, 235)),  # the behavior at the first step after the broadcast
    ],
)
def test_the_framework_s_defaults_would_run_the_cycle_in_a_few_ticks(part, expected):
    changes = framework_defaults()
    timing = stop_timing(changes if part is None else {part: changes[part]})
    assert (timing.recognised, timing.broadcast, timing.behavior) == expected, timing.report()
