"""The shell over real Zenoh on loopback, with a two-module toy mind as real processes."""

from __future__ import annotations

from services.runtime.settings import from_env
from tests.support.listener import Listener
from tests.support.procs import free_port_base, mind_env, start_module, stop_all
from tests.support.toy import TOY_MIND


def run_toy(tmp_path, pacing: str, ticks: int, seed: int = 3) -> list:
    mind = tmp_path / "mind.toml"
    mind.write_text(TOY_MIND + "\n[recorder]\n")
    base = free_port_base(4)
    env = mind_env(base, LIDA_MIND=str(mind), LIDA_PACING=pacing, LIDA_TICKS=str(ticks), LIDA_SEED=str(seed),
                   LIDA_RATE="4.0")
    settings = from_env(env)
    listener = Listener(settings, ["tick", "echo", "recorder"])
    procs = [
        start_module("echo", "tests.support.toy:EchoCore", env, tmp_path / "echo.log"),
        start_module("tick", "tests.support.toy:TickCore", env, tmp_path / "tick.log"),
    ]
    try:
        procs[1].wait(60)
        assert procs[1].returncode == 0, (tmp_path / "tick.log").read_text()
    finally:
        codes = stop_all(procs)
        listener.close()
    assert codes == [0, 0], [(tmp_path / n).read_text() for n in ("echo.log", "tick.log")]
    return listener.messages


def test_lockstep_toy_mind_runs_to_the_end_and_consumes_everything(tmp_path):
    messages = run_toy(tmp_path, "lockstep", 200)
    outs = [m for m in messages if m.key.endswith("/tick/out")]
    echoes = [m for m in messages if m.key.endswith("/echo/echo")]
    assert [m.tick for m in outs] == list(range(0, 201, 5))
    # each tick output (stamped t) is echoed at echo's next step: the first odd tick > t
    assert [m.body["values"]["n"] for m in echoes] == [float(t) for t in range(0, 200, 5)]
    assert all(m.tick == (int(m.body["values"]["n"]) + 1) | 1 for m in echoes)
    # the tick core saw every echo stamped before its step: echoes counted in order, one tick of delay
    last = outs[-1].body["features"]["echoes"]
    assert last == len([e for e in echoes if e.tick < 200])


def test_lockstep_is_deterministic(tmp_path):
    def trace(run):
        return [(m.key, m.tick, m.body) for m in run if not m.key.endswith("/health")]

    a = trace(run_toy(tmp_path / "a" if (tmp_path / "a").mkdir() is None else None, "lockstep", 120))
    b = trace(run_toy(tmp_path / "b" if (tmp_path / "b").mkdir() is None else None, "lockstep", 120))
    per_key = lambda t: {k: [x for x in t if x[0] == k] for k in {x[0] for x in t}}  # noqa: E731
    assert per_key(a) == per_key(b)


def test_realtime_toy_mind_runs(tmp_path):
    messages = run_toy(tmp_path, "realtime", 400)
    clock = [m for m in messages if m.key.endswith("/tick/clock")]
    echoes = [m for m in messages if m.key.endswith("/echo/echo")]
    assert clock and clock[-1].tick == 400
    assert len(echoes) >= 60  # 81 outputs; a few may arrive after the end


def test_nothing_is_published_before_the_start_up_barrier(tmp_path):
    """A module waiting for a process that is not there yet sends nothing, not even health."""
    import time

    mind = tmp_path / "mind.toml"
    mind.write_text(TOY_MIND + "\n[recorder]\n")
    env = mind_env(free_port_base(4), LIDA_MIND=str(mind), LIDA_PACING="lockstep", LIDA_TICKS="50")
    listener = Listener(from_env(env), ["tick", "echo", "recorder"])  # tick never starts: the barrier stays shut
    proc = start_module("echo", "tests.support.toy:EchoCore", env, tmp_path / "echo.log")
    try:
        time.sleep(3.0)  # three health periods
        assert proc.poll() is None, (tmp_path / "echo.log").read_text()
        assert [m.key for m in listener.messages] == []
    finally:
        codes = stop_all([proc])
        listener.close()
    assert codes == [0]
