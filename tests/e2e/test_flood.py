"""A certified peer floods a key it may publish on (`lida bench --flood`, at a reduced size).

What is asserted is what does not depend on the machine's load: the flood reaches perception's
consumer (each message counted invalid, none crashing it), the mind still runs to its end, and
the router's downsampling cuts what gets through to about its rate. The lag is printed: its
bound (20 ticks) is a figure of `lida bench --flood 10000`, on a quiet machine, in docs/faults.md.

Recipes run:
    .venv/bin/lida bench --flood 10000
"""

from __future__ import annotations

import pytest

from lida.bench.flood import LIMIT_HZ, run_once

pytestmark = pytest.mark.e2e

RATE, TICKS = 5000.0, 3000


def test_a_flood_on_perception_s_own_key_is_dropped_as_invalid_and_downsampled_by_the_router():
    plain = run_once("flood", RATE, TICKS, limit=False)
    limited = run_once("flood, downsampled", RATE, TICKS, limit=True)
    for run in (plain, limited):
        print(f"{run.label}: sent {run.sent}, through {run.got_through.get('workspace')}, lag {run.lag}")
        assert run.rc == 0, f"the mind did not end cleanly (logs in {run.folder})"
        assert run.sent > RATE  # the flood lasted more than a second
        assert set(run.lag) >= {"sim", "workspace", "sms"}, run.lag  # every module reported health throughout
    assert plain.got_through["workspace"] > 0.5 * plain.sent  # most of it reached the consumer, and was dropped
    seconds = limited.sent / RATE
    assert limited.got_through["workspace"] <= LIMIT_HZ * (seconds + 1)
    assert limited.got_through["workspace"] < 0.5 * plain.got_through["workspace"]
