"""`lida bench`: what the distribution costs, measured on this machine.

Prints the one-hop latency between two processes speaking the mind's protocol
(encode, Zenoh on loopback, decode, validate), the whole mind's lockstep speed on
the grip scenario as real processes, the same cores stepped in one process
without Zenoh, and the ratio of the two.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from services.runtime import decode, encode, from_env
from services.runtime.declarations import read
from services.runtime.envelope import Message
from services.runtime.inprocess import InProcessMind
from services.runtime.paths import ROOT
from services.runtime.schemas import registry
from services.runtime.wiring import wiring
from services.runtime.zenoh_session import open_session

BENCH_PROCESSES = ["bench_ping", "bench_echo"]


def _free_base(count: int) -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        base = s.getsockname()[1]
    return base if base + count < 65000 else 20000


def echo_main(port_base: int) -> None:
    """The far end of the latency test: decode, validate, re-encode, publish back."""
    settings = from_env({**os.environ, "LIDA_ZENOH_PORT": str(port_base), "LIDA_AGENT": "bench"})
    schema = registry()["clock"]
    session = open_session(settings, "bench_echo", BENCH_PROCESSES)
    pub = session.declare_publisher("lida/bench/echo/pong")

    def on(sample) -> None:  # noqa: ANN001 - zenoh.Sample
        message = decode(sample.payload.to_bytes(), str(sample.key_expr))
        if schema.errors(message) is None:
            pub.put(encode(message))

    sub = session.declare_subscriber("lida/bench/ping/ping", on)
    token = session.liveliness().declare_token("lida/bench/alive/bench_echo")
    sys.stdin.read()  # runs until the benchmark closes our stdin
    token.undeclare()
    sub.undeclare()
    session.close()


def latency(messages: int) -> dict[str, float]:
    """One-hop latency (half the round trip), in microseconds."""
    base = _free_base(2)
    code = f"from lida.bench import echo_main; echo_main({base})"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, env=env, cwd=ROOT)
    settings = from_env({**os.environ, "LIDA_ZENOH_PORT": str(base), "LIDA_AGENT": "bench"})
    session = open_session(settings, "bench_ping", BENCH_PROCESSES)
    arrived = threading.Event()
    alive = threading.Event()
    sub = session.declare_subscriber("lida/bench/echo/pong", lambda _s: arrived.set())
    live = session.liveliness().declare_subscriber(
        "lida/bench/alive/bench_echo", lambda _s: alive.set(), history=True
    )
    pub = session.declare_publisher("lida/bench/ping/ping")
    try:
        if not alive.wait(20):
            raise RuntimeError("the echo process did not come up")
        time.sleep(0.3)
        hops = []
        for seq in range(messages + 50):
            arrived.clear()
            payload = encode(Message("clock", 1, "bench_ping", seq, seq, {"rate": 1.0}))
            start = time.perf_counter()
            pub.put(payload)
            if not arrived.wait(2):
                continue
            if seq >= 50:  # warm-up discarded
                hops.append((time.perf_counter() - start) / 2 * 1e6)
    finally:
        live.undeclare()
        sub.undeclare()
        session.close()
        proc.stdin.close()
        proc.wait(10)
    hops.sort()
    return {
        "p50_us": statistics.median(hops),
        "p99_us": hops[int(0.99 * (len(hops) - 1))],
        "lost": messages - len(hops),
    }


def whole_mind(ticks: int) -> dict[str, float]:
    """The grip mind as real processes in lockstep: ticks per wall second, start-up excluded."""
    base = _free_base(len(wiring().processes))
    folder = Path(tempfile.mkdtemp(prefix="lida-bench-"))
    env = {k: v for k, v in os.environ.items() if not k.startswith("LIDA_")}
    env.update(
        LIDA_PACING="lockstep", LIDA_TICKS=str(ticks), LIDA_ZENOH_PORT=str(base), LIDA_AGENT="bench",
        LIDA_RECORDING=str(folder / "bench.mcap"), PYTHONPATH=str(ROOT), LIDA_LOG_LEVEL="WARNING",
    )
    settings = from_env(env)
    marks: list[float] = []
    session = open_session(settings, "bench", wiring().processes)
    sub = session.declare_subscriber(
        "lida/bench/sim/watermark", lambda s: marks.append(time.perf_counter())
    )
    procs = []
    for line in (ROOT / "Procfile").read_text().splitlines():
        name, _, command = line.partition(":")
        if command.strip():
            argv = [word for word in command.split() if word != "exec"]
            argv[0] = sys.executable
            log = open(folder / f"{name}.log", "wb")  # noqa: SIM115 - closed with the process
            procs.append(subprocess.Popen(argv, env=env, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT))
    try:
        sim = next(p for p in procs if "sim.main" in p.args)
        sim.wait(timeout=max(120, ticks / 20))
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            p.wait(10)
        sub.undeclare()
        session.close()
    if len(marks) < 2:
        raise RuntimeError(f"the mind did not run; logs in {folder}")
    elapsed = marks[-1] - marks[0]
    return {"ticks": ticks, "seconds": elapsed, "ticks_per_s": ticks / elapsed, "logs": str(folder)}


def in_process(ticks: int) -> dict[str, float]:
    """The same cores, wired the same way, stepped in one process without Zenoh."""
    settings = from_env({k: v for k, v in os.environ.items() if not k.startswith("LIDA_")})
    mind = InProcessMind.build(wiring(), read(settings.scenario_file()), seed=0)
    start = time.perf_counter()
    mind.run(ticks)
    elapsed = time.perf_counter() - start
    return {"ticks": ticks, "seconds": elapsed, "ticks_per_s": ticks / elapsed}


def main(args: argparse.Namespace) -> int:
    """Run the three measurements and print them."""
    print(f"one-hop latency over Zenoh on loopback ({args.messages} messages, encode+decode+validate included)")
    lat = latency(args.messages)
    print(f"  p50 {lat['p50_us']:.0f} us   p99 {lat['p99_us']:.0f} us   lost {lat['lost']}")
    print(f"whole mind, lockstep, grip scenario, {args.ticks} ticks, {len(wiring().processes)} processes")
    dist = whole_mind(args.ticks)
    print(f"  {dist['ticks_per_s']:.0f} ticks/s ({dist['seconds']:.1f} s)")
    print("the same cores in one process, no Zenoh")
    local = in_process(args.ticks)
    print(f"  {local['ticks_per_s']:.0f} ticks/s ({local['seconds']:.1f} s)")
    print(f"ratio distributed / in-process: {dist['ticks_per_s'] / local['ticks_per_s']:.2f}")
    return 0
