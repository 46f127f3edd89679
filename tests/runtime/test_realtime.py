"""Realtime pacing: modules follow the clock's pace, and one too slow for it catches up by skipping steps."""

from __future__ import annotations

import pytest

from services.runtime.settings import from_env
from services.runtime.trust import Clock
from tests.support.listener import Listener
from tests.support.procs import free_port_base, mind_env, start_module, stop_all
from tests.support.toy import TOY_MIND


def test_the_clock_extrapolates_at_its_rate_but_never_past_its_next_message():
    clock = Clock(tick=100, rate=2.0, every=50, at=10.0)
    assert clock.now(10.0) == 100
    assert clock.now(10.0105) == 121  # 10.5 ms of wall time at rate 2: 21 ticks
    assert clock.now(20.0) == 150  # no further than the next clock message's tick
    assert clock.wall_of(120) == pytest.approx(10.01)
    assert Clock().now(5.0) == -1  # nothing heard yet


@pytest.mark.e2e
def test_a_module_too_slow_for_realtime_skips_steps_and_says_so(tmp_path):
    """The echo module steps every 2 ticks but each step takes 5 ms: at 1 ms a tick it must skip."""
    scenario = tmp_path / "slow.toml"
    scenario.write_text('[agent]\ndescription = "slow echo"\n\n[echo]\nbusy_ms = 5.0\n')
    mind = tmp_path / "mind.toml"
    mind.write_text(TOY_MIND + "\n[recorder]\n")
    env = mind_env(free_port_base(4), LIDA_MIND=str(mind), LIDA_SCENARIO=str(scenario), LIDA_PACING="realtime",
                   LIDA_TICKS="2500", LIDA_RATE="1.0")
    listener = Listener(from_env(env), ["tick", "echo", "recorder"])
    procs = [
        start_module("echo", "tests.support.toy:EchoCore", env, tmp_path / "echo.log"),
        start_module("tick", "tests.support.toy:TickCore", env, tmp_path / "tick.log"),
    ]
    try:
        procs[1].wait(60)
        listener.wait_for(lambda: any(m.body["skipped"] > 0 for m in listener.on("/echo/health")), 5)
    finally:
        stop_all(procs)
        listener.close()
    health = listener.on("/echo/health")
    steps = [m.tick for m in listener.on("/echo/manifest")]
    assert health and max(m.body["skipped"] for m in health) > 50, (tmp_path / "echo.log").read_text()
    # it kept up with the present instead of replaying the past: its last step is near the end
    assert max(steps) > 2300
    # and never fell far behind (stepping every scheduled tick, it would end some 1,500 ticks late)
    assert max(m.body["tick_lag"] for m in health[:-1]) < 500
