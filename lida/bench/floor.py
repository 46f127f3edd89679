"""The floor under the mind's cost: a null mind, and bare zenoh-python beside it.

What does the distribution cost once cognition costs nothing? The *null mind* answers it: the
same processes, graph, pacing, shell and recorder as the real mind, each module's core replaced
by one that does nothing and returns, at each tick, the bodies the real core published at that
tick of a recorded run (so every message has the size it had). Its CPU is what the runtime and
Zenoh cost. *Bare Zenoh* is the floor under that: one zenoh-python publisher and N subscriber
processes (a Rust-side FIFO, no callback thread, no decoding), back to back and paced at the
null mind's own rate and message size. The gap between the two is the runtime's own cost.

Entry points (started by `lida bench`, never by hand):

    python -m lida.bench.floor null MODULE RECORDING        # one module of the null mind
    python -m lida.bench.floor bare-sub PORT INDEX COUNT N  # one subscriber of the bare run
    python -m lida.bench.floor bare-pub PORT COUNT N RATE SIZE
"""

from __future__ import annotations

import bisect
import json
import os
import subprocess
import sys
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from services.runtime.core import Core, Inputs, Outputs
from services.runtime.paths import ROOT

BARE_KEY = "lida/floor/data"


class NullCore(Core):
    """A core that computes nothing: it returns the bodies a real core published at each tick.

    It keeps the real module's schedule (period, phase) and, where the real core promises by
    its own rule (the simulator's sensing ticks), the ticks of the recorded outputs as its
    promise, so its watermarks are the real ones too.
    """

    def __init__(self, real: Core, outputs: dict[int, Outputs], own_promise: bool) -> None:
        super().__init__(real.params, real.seed)
        self._outputs = outputs
        self._ticks = sorted(outputs)
        self._own_promise = own_promise
        self._last = -1

    def next_output_tick(self, tick: int) -> int:
        if not self._own_promise:
            return super().next_output_tick(tick)
        index = bisect.bisect_right(self._ticks, tick)
        return self._ticks[index] if index < len(self._ticks) else tick + 1_000_000

    def step(self, tick: int, inputs: Inputs) -> Outputs:
        """Everything recorded after the last step up to `tick` (a realtime step may skip ticks)."""
        out: Outputs = defaultdict(list)
        start = bisect.bisect_right(self._ticks, self._last)
        for t in self._ticks[start : bisect.bisect_right(self._ticks, tick)]:
            for channel, bodies in self._outputs[t].items():
                out[channel].extend(bodies)
        self._last = tick
        return dict(out)


def recorded_outputs(recording: Path, module: str) -> dict[int, Outputs]:
    """The data bodies `module` published in a recording, by tick and channel."""
    from lida.recordings.reader import read
    from services.runtime.wiring import wiring

    channels = set(wiring()[module].publishes)
    outputs: dict[int, Outputs] = defaultdict(lambda: defaultdict(list))
    for rec in read(recording):
        parts = rec.topic.split("/")
        if len(parts) == 4 and parts[2] == module and parts[3] in channels:
            outputs[rec.message.tick][parts[3]].append(rec.message.body)
    return {tick: dict(by_channel) for tick, by_channel in outputs.items()}


def null_main(module: str, recording: str) -> None:
    """Run one module of the null mind: the real module's shell and schedule, a null core."""
    from services.runtime.service import StartupErrors, build_core, configure_logging, pin_cpus
    from services.runtime.settings import from_env
    from services.runtime.shell import Shell
    from services.runtime.wiring import wiring

    settings = from_env()
    configure_logging(settings)
    pin_cpus(settings)
    try:
        real_cls = wiring(settings.mind_path())[module].core_class()
        real = build_core(module, real_cls, settings)
    except StartupErrors as exc:
        print(f"{module}: cannot start: {exc}", file=sys.stderr)
        sys.exit(2)
    own = type(real).next_output_tick is not Core.next_output_tick
    real.stop()
    core = NullCore(real, recorded_outputs(Path(recording), module), own)
    sys.exit(Shell(module, core, settings).run())


# ----- bare zenoh-python -------------------------------------------------------------------
def _bare_session(port: int, index: int, processes: int) -> Any:
    import zenoh

    from services.runtime.zenoh_session import one_runtime

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{port + index}"]))
    others = [f"tcp/127.0.0.1:{port + i}" for i in range(processes) if i != index]
    conf.insert_json5("connect/endpoints", json.dumps(others))
    one_runtime()  # as the mind's processes run Zenoh
    return zenoh.open(conf)


def _cpu_s() -> float:
    times = os.times()
    return times.user + times.system


def bare_sub_main(port: int, index: int, count: int, processes: int) -> None:
    """Receive `count` messages from a FIFO (no callback, no decoding); print the CPU they cost."""
    import zenoh

    session = _bare_session(port, index, processes)
    sub = session.declare_subscriber(BARE_KEY, zenoh.handlers.FifoChannel(1 << 20))
    token = session.liveliness().declare_token(f"lida/floor/alive/{index}")
    sub.handler.recv().payload.to_bytes()  # the first message starts the measure
    start, got = _cpu_s(), 1
    while got < count:
        sub.handler.recv().payload.to_bytes()
        got += 1
    print(json.dumps({"cpu_s": _cpu_s() - start, "received": got - 1}), flush=True)
    token.undeclare()
    sub.undeclare()
    session.close()


def bare_pub_main(port: int, count: int, processes: int, rate: float, size: int) -> None:
    """Wait for every subscriber, then publish `count` payloads of `size` bytes at `rate` a second (0: back to back)."""
    import threading

    import zenoh

    session = _bare_session(port, 0, processes)
    seen: set[str] = set()
    everyone = threading.Event()

    def alive(sample: zenoh.Sample) -> None:
        seen.add(str(sample.key_expr))
        if len(seen) >= processes - 1:
            everyone.set()

    live = session.liveliness().declare_subscriber("lida/floor/alive/*", alive, history=True)
    if not everyone.wait(30):
        raise SystemExit("bare-pub: the subscribers did not come up")
    time.sleep(0.5)
    pub = session.declare_publisher(BARE_KEY, congestion_control=zenoh.CongestionControl.BLOCK)
    payload = bytes(size)
    start_cpu, start = _cpu_s(), time.perf_counter()
    for i in range(count):
        pub.put(payload)
        if rate > 0:
            delay = start + (i + 1) / rate - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
    wall = time.perf_counter() - start
    print(json.dumps({"cpu_s": _cpu_s() - start_cpu, "sent": count, "wall_s": wall}), flush=True)
    time.sleep(0.5)  # let the last messages leave before the session closes
    live.undeclare()
    session.close()


@dataclass
class BareRun:
    """CPU per message of one bare run: publisher and subscribers together."""

    subscribers: int
    rate: float  # messages a second (0: back to back)
    size: int
    messages: int
    cpu_s: float
    wall_s: float

    @property
    def us_per_message(self) -> float:
        """All processes' CPU per message published (its send and its N deliveries)."""
        return self.cpu_s / self.messages * 1e6

    @property
    def us_per_delivery(self) -> float:
        return self.cpu_s / (self.messages * self.subscribers) * 1e6


def bare_run(subscribers: int, messages: int, rate: float, size: int) -> BareRun:
    """One publisher and `subscribers` subscriber processes on a loopback mesh of their own."""
    from services.runtime.zenoh_session import free_port_base

    processes = subscribers + 1
    port = free_port_base(processes)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    me = [sys.executable, "-m", "lida.bench.floor"]
    subs = [
        subprocess.Popen([*me, "bare-sub", str(port), str(i + 1), str(messages), str(processes)],
                         cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
        for i in range(subscribers)
    ]
    pub = subprocess.run([*me, "bare-pub", str(port), str(messages), str(processes), str(rate), str(size)],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    if pub.returncode != 0:
        for s in subs:
            s.kill()
        raise RuntimeError(f"bare zenoh publisher failed: {pub.stderr.strip()[-300:]}")
    sent = json.loads(pub.stdout)
    received = [json.loads(s.communicate(timeout=60)[0]) for s in subs]
    cpu = sent["cpu_s"] + sum(r["cpu_s"] for r in received)
    return BareRun(subscribers, rate, size, messages, cpu, sent["wall_s"])


def main(argv: list[str]) -> None:
    kind, args = argv[0], argv[1:]
    if kind == "null":
        null_main(args[0], args[1])
    elif kind == "bare-sub":
        bare_sub_main(int(args[0]), int(args[1]), int(args[2]), int(args[3]))
    elif kind == "bare-pub":
        bare_pub_main(int(args[0]), int(args[1]), int(args[2]), float(args[3]), int(args[4]))
    else:
        raise SystemExit(f"lida.bench.floor: unknown entry {kind!r} (null, bare-sub, bare-pub)")


if __name__ == "__main__":
    main(sys.argv[1:])


__all__ = ["BareRun", "NullCore", "bare_run", "recorded_outputs"]
