"""`lida bench`: what the distribution costs, measured on this machine.

Prints (and with --json writes) the one-hop latency between two processes speaking the
mind's protocol (encode, Zenoh on loopback, decode, validate); the whole grip mind as real
processes in lockstep (ticks per second) beside the same cores stepped in one process
without Zenoh (with each core's cost per step), and their ratio; the whole mind in
realtime: CPU of all processes per simulated second at LIDA_RATE=1, and every module's
largest tick lag at LIDA_RATE=5. `--reliability N` runs the realtime grip N times (seeds
1..N, optionally beside a CPU-bound process) and counts the lifts; `--recordings N` runs
`lida run` N times in each pacing beside a CPU-bound process and counts the recordings left
finished, recovered or lost (`lida.bench.survival`). Start-up is excluded
from every figure: CPU and time are counted from the first sensor frame to the last.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from lida.launch import mind_env
from services.runtime import decode, encode, from_env
from services.runtime.declarations import read
from services.runtime.envelope import Message
from services.runtime.inprocess import InProcessMind
from services.runtime.paths import ROOT
from services.runtime.schemas import registry
from services.runtime.settings import Settings
from services.runtime.wiring import wiring
from services.runtime.zenoh_session import free_port_base, open_session

BENCH_PROCESSES = ["bench_ping", "bench_echo"]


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
    base = free_port_base(2)
    code = f"from lida.bench.speed import echo_main; echo_main({base})"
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


@dataclass
class MindRun:
    """One bounded run of the whole mind as real processes."""

    pacing: str
    ticks: int
    rate: float
    seed: int
    seconds: float = 0.0  # wall time from the first sensor frame to the last
    ticks_seen: int = 0  # simulated ticks between the first and the last sensor frame
    cpu_s: float = 0.0  # CPU of every process of the mind in that time
    lag: dict[str, int] = field(default_factory=dict)  # largest tick_lag in each module's health
    lifted_at: int | None = None  # first tick the simulator's truth says the object is lifted
    folder: str = ""
    procfile: str = "Procfile"
    cpu_by_process: dict[str, float] = field(default_factory=dict)
    scenario: str = "grip"
    messages: int = 0  # messages recorded (everything any module published)
    deliveries: int = 0  # those messages times the processes that receive each (the recorder included)
    payload_bytes: int = 0  # their payloads' total size

    @property
    def simulated_s(self) -> float:
        return self.ticks_seen / 1000.0

    @property
    def cpu_per_simulated_s(self) -> float:
        return self.cpu_s / self.simulated_s

    @property
    def ticks_per_s(self) -> float:
        return self.ticks_seen / self.seconds


def _cpu(pid: int) -> float:
    """CPU seconds (user + system, all threads) of a live process."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _argv(command: str) -> list[str]:
    """A Procfile command as an argv: our Python modules run on this interpreter, other programs as written."""
    argv = [word for word in command.split() if word != "exec"]
    if Path(argv[0]).name.startswith("python"):
        argv[0] = sys.executable
    return argv


def run_mind(
    pacing: str,
    ticks: int,
    rate: float = 1.0,
    seed: int = 0,
    procfile: str = "Procfile",
    scenario: str = "grip",
    null: Path | None = None,
) -> MindRun:
    """Start the Procfile's processes on `scenario`, run to `ticks`, measure.

    With `null` (a recording of the same scenario), every module runs a null core that replays
    that recording's outputs (`lida.bench.floor`): the cost of the mind without its cognition.
    """
    base = free_port_base(len(wiring().processes))
    folder = Path(tempfile.mkdtemp(prefix="lida-bench-"))
    settings = Settings(pacing=pacing, ticks=ticks, zenoh_port=base, agent="bench", rate=rate, seed=seed,
                        recording=str(folder / "bench.mcap"), store=str(folder / "store"), log_level="WARNING",
                        scenario=scenario)
    env = mind_env(settings)
    run = MindRun(pacing, ticks, rate, seed, folder=str(folder), procfile=procfile, scenario=scenario)
    frames: list[tuple[float, int]] = []  # (arrival, tick) of each step message of the sim's that carries data
    session = open_session(settings, "bench", wiring().processes)

    def on_frame(sample) -> None:  # noqa: ANN001 - zenoh.Sample
        message = decode(sample.payload.to_bytes())
        if message.body.get("out"):
            frames.append((time.perf_counter(), message.tick))

    sub = session.declare_subscriber("lida/bench/sim/step", on_frame)
    procs = {}
    modules = set(wiring().names)
    for line in (ROOT / procfile).read_text().splitlines():
        name, _, command = line.partition(":")
        if command.strip():
            argv = _argv(command)
            if null is not None and name in modules:
                argv = [sys.executable, "-m", "lida.bench.floor", "null", name, str(null)]
            log = open(folder / f"{name}.log", "wb")  # noqa: SIM115 - closed with the process
            procs[name] = subprocess.Popen(argv, env=env, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    try:
        run.cpu_by_process = _measure(procs, frames, timeout=max(120.0, ticks / 20))
        run.cpu_s = sum(run.cpu_by_process.values())
    except RuntimeError as exc:
        raise RuntimeError(f"{exc} (logs in {folder})") from None
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
        for p in procs.values():
            p.wait(10)
        sub.undeclare()
        session.close()
    if len(frames) < 2:
        raise RuntimeError(f"the mind did not run; logs in {folder}")
    run.seconds, run.ticks_seen = frames[-1][0] - frames[0][0], frames[-1][1] - frames[0][1]
    run.lag, run.lifted_at, run.messages, run.deliveries, run.payload_bytes = _from_recording(
        folder / "bench.mcap", pacing
    )
    return run


def _measure(procs: dict[str, subprocess.Popen], frames: list[tuple[float, int]], timeout: float) -> dict[str, float]:
    """CPU of each process from the first frame to the simulator's exit."""
    sim = procs["sim"]
    deadline = time.monotonic() + timeout
    while not frames and sim.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    first = {name: _cpu(p.pid) for name, p in procs.items() if p.poll() is None}
    last = dict(first)
    while sim.poll() is None and time.monotonic() < deadline:
        last["sim"] = _cpu(sim.pid)
        failed = [name for name, p in procs.items() if p.poll() not in (None, 0)]
        if failed:
            raise RuntimeError(f"{', '.join(failed)} exited with an error; see its log")
        time.sleep(0.05)
    if sim.poll() is None:
        raise RuntimeError("the simulator did not finish in time")
    for name, p in procs.items():
        if name != "sim" and p.poll() is None:
            last[name] = _cpu(p.pid)
    return {n: last[n] - first[n] for n in first}


def _from_recording(path: Path, pacing: str) -> tuple[dict[str, int], int | None, int, int, int]:
    """Each module's largest health tick_lag (the last report excepted: it is sent at stop), the lift,
    and the messages recorded, their deliveries (receivers of each key, the recorder included) and bytes.

    One pass over the file: only health and truth messages are decoded."""
    from mcap.records import Channel
    from mcap.records import Message as McapMessage

    from lida.recordings.reader import decode_message, records

    lags: dict[str, list[int]] = {}
    lifted = None
    channels: dict[int, Channel] = {}
    size = 0
    for record in records(path):
        if isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, McapMessage):
            size += len(record.data)
            channel = channels[record.channel_id]
            module, name = channel.topic.split("/")[2:4]
            if name == "health" or (name == "truth" and lifted is None):
                message = decode_message(channel, record.data)
                if name == "health":
                    lags.setdefault(module, []).append(int(message.body["tick_lag"]))
                elif message.body.get("object_lifted"):
                    lifted = message.tick
    messages, deliveries = _wire_counts(path, pacing)
    return {m: max(v[:-1] or [0]) for m, v in sorted(lags.items())}, lifted, messages, deliveries, size


def _wire_counts(path: Path, pacing: str) -> tuple[int, int]:
    """The messages that crossed the wire in a recorded run and their deliveries (the recorder included).

    A recording holds a step message as the per-channel messages it carried; the recorder's counts
    (lida.counts) still say how many step messages came on each step key. A protocol 1 recording
    has no step keys: every recorded message crossed the wire as it is.
    """
    from lida.recordings.reader import metadata

    counts = metadata(path).get("lida.counts", {})
    per_key = {name[: -len(".messages")]: int(v) for name, v in counts.items() if name.endswith(".messages")}
    stepped = any(key.endswith("/step") for key in per_key)
    wire = {k: n for k, n in per_key.items() if not stepped or k.rsplit("/", 1)[-1] in ("step", "health", "clock")}
    receivers = receivers_by_key(pacing)
    messages = sum(wire.values())
    deliveries = sum(n * (1 + receivers.get("/".join(key.split("/")[2:]), 0)) for key, n in wire.items())
    return messages, deliveries


def receivers_by_key(pacing: str) -> dict[str, int]:
    """How many modules subscribe to each `module/channel` key in `pacing` (the recorder not counted)."""
    from services.runtime.shell import subscribed_keys

    mind = wiring()
    counts: Counter[str] = Counter()
    for name in mind.names:
        for key in subscribed_keys(mind, name, pacing):
            counts[key] += 1
    return dict(counts)


def in_process(ticks: int, scenario: str = "grip") -> dict[str, Any]:
    """The same cores, wired the same way, stepped in one process without Zenoh; each core's cost."""
    settings = Settings(scenario=scenario)
    mind = InProcessMind.build(wiring(), read(settings.scenario_file()), seed=0)
    spent: Counter[str] = Counter()
    steps: Counter[str] = Counter()
    for name, core in mind.cores.items():
        core.step = _timed(core.step, name, spent, steps)  # type: ignore[method-assign]
    start, cpu = time.perf_counter(), time.process_time()
    mind.run(ticks)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    per_step = {name: spent[name] / steps[name] * 1e6 for name in mind.cores if steps[name]}
    return {"ticks": ticks, "seconds": elapsed, "ticks_per_s": ticks / elapsed, "us_per_step": per_step,
            "cpu_per_simulated_s": cpu / (ticks / 1000.0)}


def _timed(step: Any, name: str, spent: Counter[str], steps: Counter[str]) -> Any:
    def timed(tick: int, inputs: Any) -> Any:
        start = time.perf_counter()
        out = step(tick, inputs)
        spent[name] += time.perf_counter() - start
        steps[name] += 1
        return out

    return timed


class CpuHog:
    """A CPU-bound process beside the mind (for the loaded-machine figures)."""

    def __enter__(self) -> CpuHog:
        self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        return self

    def __exit__(self, *_: object) -> None:
        self.proc.kill()
        self.proc.wait()


def reliability(runs: int, ticks: int, hog: bool) -> list[MindRun]:
    """The realtime grip with seeds 1..runs: each run's lift tick and largest lag."""
    results = []
    for seed in range(1, runs + 1):
        if hog:
            with CpuHog():
                run = run_mind("realtime", ticks, seed=seed)
        else:
            run = run_mind("realtime", ticks, seed=seed)
        results.append(run)
        lifted = f"lifted at tick {run.lifted_at}" if run.lifted_at is not None else "NOT LIFTED"
        print(f"  seed {seed:2d}: {lifted}, largest lag {max(run.lag.values(), default=0)} ticks", flush=True)
    return results


def main(args: argparse.Namespace) -> int:
    """Run the measurements, print them, and write them as JSON if asked."""
    report: dict[str, Any] = {}
    if args.reliability:
        return _main_reliability(args, report)
    if args.flood:
        from .flood import flood  # noqa: PLC0415 - its own command

        report["flood"] = flood(args.flood, args.flood_ticks)
        _write(args, report)
        return 0
    if args.recordings:
        from .survival import survival  # noqa: PLC0415 - its own command

        report["recordings"] = survival(args.recordings, args.recordings_ticks)
        _write(args, report)
        return 0
    print(f"one-hop latency over Zenoh on loopback ({args.messages} messages, encode+decode+validate included)")
    lat = report["latency"] = latency(args.messages)
    print(f"  p50 {lat['p50_us']:.0f} us   p99 {lat['p99_us']:.0f} us   lost {lat['lost']}")
    report.update(_speed(args))
    report["floor"] = _floor(args, report)
    if not args.no_native:
        report["native"] = native(args)
    _write(args, report)
    return 0


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def _speed(args: argparse.Namespace) -> dict[str, Any]:
    """The targets' figures: lockstep speed and realtime CPU against the in-process mind, each run
    `--repeat` times, the in-process mind run beside each, the ratio taken within each pair."""
    out: dict[str, Any] = {}
    n = len(wiring().processes)
    print(f"whole mind, lockstep, grip scenario, {args.ticks} ticks, {n} processes, against the same cores "
          f"in one process without Zenoh; {args.repeat} runs")
    pairs = []
    for _ in range(args.repeat):
        dist, local = run_mind("lockstep", args.ticks), in_process(args.ticks)
        pairs.append((dist, local))
        print(f"  {dist.ticks_per_s:.0f} ticks/s distributed ({dist.cpu_s:.1f} CPU-s), {local['ticks_per_s']:.0f} "
              f"in-process: ratio {dist.ticks_per_s / local['ticks_per_s']:.2f}")
    local = pairs[-1][1]
    print("  in-process cost per step: " + ", ".join(f"{m} {us:.0f} us" for m, us in local["us_per_step"].items()))
    ratio = _median([d.ticks_per_s / loc["ticks_per_s"] for d, loc in pairs])
    out["lockstep"] = {"runs": [{**asdict(d), "ticks_per_s": d.ticks_per_s} for d, _ in pairs],
                       "in_process": [loc for _, loc in pairs], "ratio_median": ratio}
    out["in_process"] = local
    out["ratio"] = ratio
    print(f"  median ratio distributed / in-process: {ratio:.2f} (target >= 0.5)")
    ticks = int(args.realtime_s * 1000)
    print(f"whole mind, realtime, LIDA_RATE=1, {ticks} ticks: CPU of all processes per simulated second, "
          f"against the in-process CPU of the same ticks; {args.repeat} runs")
    runs = []
    for _ in range(args.repeat):
        run, local = run_mind("realtime", ticks), in_process(ticks)
        runs.append((run, local))
        print(f"  {run.cpu_per_simulated_s:.3f} CPU-s per simulated s, in-process {local['cpu_per_simulated_s']:.3f}: "
              f"{run.cpu_per_simulated_s / local['cpu_per_simulated_s']:.1f}x; largest lag "
              f"{max(run.lag.values(), default=0)} ticks")
    times = _median([r.cpu_per_simulated_s / loc["cpu_per_simulated_s"] for r, loc in runs])
    out["realtime_rate_1"] = {"runs": [{**asdict(r), "cpu_per_simulated_s": r.cpu_per_simulated_s} for r, _ in runs],
                              "times_in_process_median": times}
    print(f"  median: {times:.1f}x the in-process CPU (target <= 3x)")
    for scenario, rate in (("grip", 5.0), ("priming", args.priming_rate)):
        ticks = int(args.realtime_s * 1000 * rate)
        run = run_mind("realtime", ticks, rate=rate, scenario=scenario)
        worst = max(run.lag.values(), default=0)
        out[f"realtime_{scenario}_rate_{rate:g}"] = {**asdict(run), "cpu_per_simulated_s": run.cpu_per_simulated_s}
        print(f"whole mind, realtime, {scenario}, LIDA_RATE={rate:g}, {ticks} ticks: {run.cpu_per_simulated_s:.2f} "
              f"CPU-s per simulated s; largest tick lag {worst} (" + ", ".join(f"{m} {g}" for m, g in run.lag.items())
              + ")")
    return out


def _floor(args: argparse.Namespace, report: dict[str, Any]) -> dict[str, Any]:
    """The null mind (the same processes, pacing and recorder; cores that only replay the real outputs)
    beside bare zenoh-python at the null mind's own rate and message size: CPU per message."""
    from .floor import bare_run

    out: dict[str, Any] = {}
    print("the floor: the null mind (cores replay a real run's outputs) against bare zenoh-python "
          "(one publisher, N FIFO subscribers), CPU of all processes per message published")
    reference = Path(report["lockstep"]["runs"][-1]["folder"]) / "bench.mcap"
    for pacing, ticks in (("lockstep", args.ticks), ("realtime", int(args.realtime_s * 1000))):
        nulls = [run_mind(pacing, ticks, null=reference) for _ in range(args.repeat)]
        null = sorted(nulls, key=lambda r: r.cpu_s / max(r.messages, 1))[len(nulls) // 2]
        per_message = null.cpu_s / null.messages * 1e6
        fanout = null.deliveries / null.messages
        receivers = max(1, round(fanout))
        size = null.payload_bytes // max(null.messages, 1)
        rate = null.messages / null.seconds
        paced = bare_run(receivers, null.messages, rate, size)
        b2b = bare_run(receivers, null.messages, 0.0, size)
        ratio = per_message / paced.us_per_message
        out[pacing] = {"null": asdict(null), "us_per_message": per_message, "deliveries_per_message": fanout,
                       "bare_paced": asdict(paced) | {"us_per_message": paced.us_per_message},
                       "bare_back_to_back": asdict(b2b) | {"us_per_message": b2b.us_per_message},
                       "null_over_bare": ratio}
        print(f"  {pacing}: null mind {null.messages} messages ({fanout:.2f} receivers each, {size} bytes, "
              f"{rate:.0f}/s): {per_message:.0f} us a message; bare Zenoh, {receivers} subscribers, paced at "
              f"{rate:.0f}/s: {paced.us_per_message:.0f} us, back to back: {b2b.us_per_message:.1f} us; "
              f"null / bare paced {ratio:.1f}x (target <= 2x)")
        print("    null mind's CPU by process: " + ", ".join(f"{p} {c:.2f}" for p, c in null.cpu_by_process.items()))
    return out


NATIVE_PROCFILE = "Procfile.rust"
NATIVE_MODULE = "sensory_memory"


def native(args: argparse.Namespace) -> dict[str, Any]:
    """The mind with sensory memory in Rust (Procfile.rust) beside the Python one: speed, CPU, lag."""
    print(f"{NATIVE_MODULE} in Rust ({NATIVE_PROCFILE}) against Python, the same runs")
    build = subprocess.run([str(ROOT / "bin" / "native"), NATIVE_MODULE, "--build-only"], cwd=ROOT,
                           capture_output=True, text=True)
    if build.returncode != 0:
        print(f"  skipped: {(build.stderr or build.stdout).strip().splitlines()[-1:]}")
        return {"skipped": build.stderr.strip()}
    figures: dict[str, Any] = {}
    runs = [("lockstep", args.ticks, 1.0), ("realtime", int(args.realtime_s * 1000), 1.0),
            ("realtime", int(args.realtime_s * 5000), 5.0)]
    for pacing, ticks, rate in runs:
        pair = {label: run_mind(pacing, ticks, rate=rate, procfile=procfile)
                for label, procfile in (("python", "Procfile"), ("rust", NATIVE_PROCFILE))}
        label = f"{pacing}_rate_{rate:g}" if pacing == "realtime" else pacing
        figures[label] = {name: _native_figures(run) for name, run in pair.items()}
        py, rs = figures[label]["python"], figures[label]["rust"]
        gain = py["module_cpu_per_s"] / max(rs["module_cpu_per_s"], 1e-9)
        print(f"  {label}: {NATIVE_MODULE} CPU per simulated s {py['module_cpu_per_s']:.3f} -> "
              f"{rs['module_cpu_per_s']:.3f} core-s ({gain:.1f}x); "
              f"mind {py['ticks_per_s']:.0f} -> {rs['ticks_per_s']:.0f} ticks/s; "
              f"its largest lag {py['module_lag']} -> {rs['module_lag']} ticks")
    return figures


def _native_figures(run: MindRun) -> dict[str, Any]:
    return {
        "ticks_per_s": run.simulated_s * 1000 / run.seconds,
        "module_cpu_per_s": run.cpu_by_process.get(NATIVE_MODULE, 0.0) / run.simulated_s,
        "mind_cpu_per_s": run.cpu_s / run.simulated_s,
        "module_lag": run.lag.get(NATIVE_MODULE, 0),
        "lifted_at": run.lifted_at,
    }


def _main_reliability(args: argparse.Namespace, report: dict[str, Any]) -> int:
    for hog in (False, True) if args.hog else (False,):
        label = "beside a CPU-bound process" if hog else "on a quiet machine"
        print(f"realtime grip, {args.reliability} runs of {args.reliability_ticks} ticks, {label}")
        runs = reliability(args.reliability, args.reliability_ticks, hog)
        lifted = sum(r.lifted_at is not None for r in runs)
        worst = max((max(r.lag.values(), default=0) for r in runs), default=0)
        print(f"  lifted in {lifted} of {len(runs)}; largest lag in any module {worst} ticks")
        report["loaded" if hog else "quiet"] = {"lifted": lifted, "runs": [asdict(r) for r in runs]}
    _write(args, report)
    return 0


def _write(args: argparse.Namespace, report: dict[str, Any]) -> None:
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2, default=str))
        print(f"wrote {args.json}")
