"""Per-tick cost of the simulator core and per-message cost of the recorder's writer.

    .venv/bin/python bench/hotpaths.py capture MOTOR.pkl [--ticks 6000]
    .venv/bin/python bench/hotpaths.py sim MOTOR.pkl [--ticks 3000] [--profile]
    .venv/bin/python bench/hotpaths.py recorder [--messages 50000] [--payloads PAYLOADS.pkl] [--profile]

``capture`` runs the grip scenario's mind in one process and saves the motor
commands the simulator received at each tick.  ``sim`` steps SimCore alone on
that fixed sequence under several parameter sets and prints microseconds per
step and a hash of every published body (with the final physics state), so two
versions of the code can be compared for identical output on the same inputs.
``recorder`` feeds recorded payloads through RecordingWriter (and through the
recorder's Inbox) and prints messages per second and a hash of the output file.
"""

from __future__ import annotations

import argparse
import cProfile
import hashlib
import pickle
import pstats
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import msgpack

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from services.runtime.declarations import build, read  # noqa: E402

SCENARIO = ROOT / "scenarios" / "grip.toml"

#: Parameter sets of the simulator run on the same motor commands.
_DELAYED = {
    "joints": {"noise_std": 0.001, "delay_ticks": 3},
    "aperture": {"noise_std": 0.0005, "delay_ticks": 7},
    "wrist_force": {"noise_std": 0.2},
    "touch": {"delay_ticks": 2},
    "beam": {"noise_std": 0.001, "delay_ticks": 12},
    "ir": {"noise_std": 0.002},
    "vision": {"noise_std": 0.001, "delay_ticks": 25},
}
CONFIGS: dict[str, dict[str, Any]] = {
    "grip": {},
    "noisy": {"sensors": {k: {"noise_std": v.get("noise_std", 0.0)} for k, v in _DELAYED.items()}},
    "delayed": {
        "sensors": _DELAYED,
        "stimuli": [{"name": "stop", "start": 500, "duration": 300}],
        "trials": {"enabled": True, "hold_ticks": 100, "placement_jitter": 0.01},
    },
    "pedestal": {"world": "grip_pedestal.xml"},
    "none": {"world": "grip_none.xml"},
    "takeaway": {"take_away_at": 2500, "sensing_period": 7},
}


def capture(path: Path, ticks: int) -> None:
    from services.runtime.inprocess import InProcessMind
    from services.runtime.wiring import wiring

    mind = InProcessMind.build(wiring(), read(SCENARIO), seed=0)
    sim = mind.cores["sim"]
    calls: list[tuple[int, list[dict[str, Any]]]] = []
    step = sim.step

    def recording_step(tick: int, inputs: Any) -> Any:
        calls.append((tick, [m.body for m in inputs.get("motor", [])]))
        return step(tick, inputs)

    sim.step = recording_step  # type: ignore[method-assign]
    mind.run(ticks)
    path.write_bytes(pickle.dumps({"sim": read(SCENARIO).get("sim", {}), "calls": calls}))
    print(f"{path}: {len(calls)} ticks, {sum(len(c) for _, c in calls)} motor messages")


def run_sim(table: dict[str, Any], calls: list, ticks: int) -> tuple[str, float, int]:
    """(hash of every output and the final state, seconds in step, ticks stepped)."""
    from sim.core import SimCore, SimParams

    core = SimCore(build(SimParams, table, SCENARIO, "sim"), seed=7)
    digest = hashlib.sha256()
    spent = 0.0
    n = 0
    for tick, bodies in calls[: ticks + 1]:
        inputs = {"motor": [{"body": b} for b in bodies]} if bodies else {}
        start = time.thread_time()  # CPU time: the cores are shared, wall time is noisy
        out = core.step(tick, inputs)
        spent += time.thread_time() - start
        n += 1
        for channel in sorted(out):
            for body in out[channel]:
                digest.update(msgpack.packb((tick, channel, body), use_bin_type=True))
    d = core.world.data
    for array in (d.qpos, d.qvel, d.act, d.ctrl, d.qacc_warmstart):
        digest.update(array.tobytes())
    digest.update(repr(core.rng.bit_generator.state).encode())
    digest.update(repr(core.rejected).encode())
    return digest.hexdigest()[:16], spent, n


def sim_bench(path: Path, ticks: int, profile: bool, configs: list[str]) -> None:
    saved = pickle.loads(path.read_bytes())
    calls = saved["calls"]
    for name in configs:
        table = {**saved["sim"], **CONFIGS[name]}
        if profile:
            profiler = cProfile.Profile()
            profiler.enable()
        digest, spent, n = run_sim(table, calls, ticks)
        if profile:
            profiler.disable()
            pstats.Stats(profiler).sort_stats("tottime").print_stats(18)
        print(f"{name:9s} {n} ticks  {spent / n * 1e6:7.1f} us/step  output {digest}")


def _payloads(count: int) -> list[tuple[str, bytes, int]]:
    """Payloads as the mind publishes them: an in-process grip run, encoded, repeated with rising seqs."""
    from services.runtime.envelope import Message, encode
    from services.runtime.inprocess import InProcessMind
    from services.runtime.wiring import wiring

    mind = InProcessMind.build(wiring(), read(SCENARIO), seed=0)
    log = mind.run(2000)
    items: list[tuple[str, bytes, int]] = []
    seqs: dict[str, int] = {}
    rounds = 0
    while len(items) < count:
        for m in log:
            seq = seqs.get(m.key, -1) + 1
            seqs[m.key] = seq
            tick = m.tick + rounds * 2001
            again = Message(m.schema, m.version, m.src, seq, tick, m.body, m.key)
            items.append((m.key, encode(again), 1_000_000_000 + len(items) * 100_000))
            if len(items) == count:
                break
        rounds += 1
    # A few a recorder must refuse: not msgpack, not an envelope, a negative tick.
    bad = [
        b"\xc1not msgpack",
        msgpack.packb({"schema": "x"}),
        encode(Message("clock", 1, "sim", 0, -1, {}, "")),
    ]
    for i, payload in enumerate(bad):
        items.insert(1000 * (i + 1), (f"lida/a1/bad/{i}", payload, items[1000 * (i + 1)][2]))
    return items


class _Sample:
    """What the Inbox reads of a zenoh.Sample."""

    def __init__(self, key: str, payload: bytes) -> None:
        self.key_expr = key
        self.payload = self
        self._bytes = payload

    def to_bytes(self) -> bytes:
        return self._bytes


class _Count:
    """A writer that only counts."""

    written = 0

    def write(self, key: str, payload: bytes, log_time_ns: int) -> bool:
        self.written += 1
        return True


def recorder_bench(count: int, repeat: int, saved: Path | None, profile: bool) -> None:
    from recorder.main import Inbox
    from recorder.writer import RecordingWriter

    if saved is not None and saved.exists():
        items = pickle.loads(saved.read_bytes())
    else:
        items = _payloads(count)
        if saved is not None:
            saved.write_bytes(pickle.dumps(items))
    size = sum(len(p) for _, p, _ in items)
    print(f"{len(items)} payloads, {size / len(items):.0f} bytes each on average (CPU time, best of {repeat})")
    with tempfile.TemporaryDirectory() as tmp:
        best = float("inf")
        digest = ""
        for _ in range(repeat):
            out = Path(tmp) / "bench.mcap"
            if profile:
                profiler = cProfile.Profile()
                profiler.enable()
            start = time.thread_time()
            with RecordingWriter(out, {"bench": {"a": "b"}}) as writer:
                for item in items:
                    writer.write(*item)
            best = min(best, time.thread_time() - start)
            if profile:
                profiler.disable()
                pstats.Stats(profiler).sort_stats("tottime").print_stats(20)
            digest = hashlib.sha256(out.read_bytes()).hexdigest()[:16]
        recorded = writer.counts()["messages"]
        print(f"writer          {len(items) / best:9.0f} messages/s  file {digest}  recorded {recorded}")

        samples = [_Sample(key, payload) for key, payload, _ in items]
        best_inbox = float("inf")
        for _ in range(repeat):
            inbox, sink = Inbox(), _Count()
            start = time.thread_time()
            for sample in samples:
                inbox(sample)  # type: ignore[arg-type]
            while inbox.drain(sink, 0.0):  # type: ignore[arg-type]
                pass
            best_inbox = min(best_inbox, time.thread_time() - start)
            assert sink.written == len(items), sink.written
        print(f"inbox put+drain {len(items) / best_inbox:9.0f} messages/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="what", required=True)
    p = sub.add_parser("capture")
    p.add_argument("path", type=Path)
    p.add_argument("--ticks", type=int, default=6000)
    p = sub.add_parser("sim")
    p.add_argument("path", type=Path)
    p.add_argument("--ticks", type=int, default=3000)
    p.add_argument("--profile", action="store_true")
    p.add_argument("--configs", default=",".join(CONFIGS))
    p = sub.add_parser("recorder")
    p.add_argument("--messages", type=int, default=50_000)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--payloads", type=Path, help="load the payloads from this file (made on the first run)")
    p.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    if args.what == "capture":
        capture(args.path, args.ticks)
    elif args.what == "sim":
        sim_bench(args.path, args.ticks, args.profile, args.configs.split(","))
    else:
        recorder_bench(args.messages, args.repeat, args.payloads, args.profile)


if __name__ == "__main__":
    main()
