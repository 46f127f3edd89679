"""`lida bench`: what the distribution costs, measured on this machine.

Prints (and with --json writes) the one-hop latency between two processes speaking the
mind's protocol (encode, Zenoh on loopback, decode, validate); the whole grip mind as real
processes in lockstep (ticks per second) beside the same cores stepped in one process
without Zenoh (with each core's cost per step), and their ratio; the whole mind in
realtime: CPU of all processes per simulated second at LIDA_RATE=1, and every module's
largest tick lag at LIDA_RATE=5. `--reliability N` runs the realtime grip N times (seeds
1..N, optionally beside a CPU-bound process) and counts the lifts. Start-up is excluded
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

from services.runtime import decode, encode, from_env
from services.runtime.declarations import read
from services.runtime.envelope import Message
from services.runtime.inprocess import InProcessMind
from services.runtime.paths import ROOT
from services.runtime.schemas import registry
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

    @property
    def simulated_s(self) -> float:
        return self.ticks_seen / 1000.0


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


def run_mind(pacing: str, ticks: int, rate: float = 1.0, seed: int = 0, procfile: str = "Procfile") -> MindRun:
    """Start the Procfile's processes on the grip scenario, run to `ticks`, measure."""
    base = free_port_base(len(wiring().processes))
    folder = Path(tempfile.mkdtemp(prefix="lida-bench-"))
    env = {k: v for k, v in os.environ.items() if not k.startswith("LIDA_")}
    env.update(
        LIDA_PACING=pacing, LIDA_TICKS=str(ticks), LIDA_ZENOH_PORT=str(base), LIDA_AGENT="bench",
        LIDA_RATE=str(rate), LIDA_SEED=str(seed), LIDA_RECORDING=str(folder / "bench.mcap"),
        LIDA_STORE=str(folder / "store"), PYTHONPATH=str(ROOT), LIDA_LOG_LEVEL="WARNING",
    )
    run = MindRun(pacing, ticks, rate, seed, folder=str(folder), procfile=procfile)
    frames: list[tuple[float, int]] = []  # (arrival, tick) of each sensor frame
    session = open_session(from_env(env), "bench", wiring().processes)

    def on_frame(sample) -> None:  # noqa: ANN001 - zenoh.Sample
        frames.append((time.perf_counter(), decode(sample.payload.to_bytes()).tick))

    sub = session.declare_subscriber("lida/bench/sim/sensors", on_frame)
    procs = {}
    for line in (ROOT / procfile).read_text().splitlines():
        name, _, command = line.partition(":")
        if command.strip():
            argv = _argv(command)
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
    run.lag, run.lifted_at = _from_recording(folder / "bench.mcap")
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


def _from_recording(path: Path) -> tuple[dict[str, int], int | None]:
    """Each module's largest health tick_lag (the last report excepted: it is sent at stop) and the lift."""
    from recorder.reader import read as read_recording

    lags: dict[str, list[int]] = {}
    lifted = None
    for rec in read_recording(path):
        module, channel = rec.topic.split("/")[2:4]
        if channel == "health":
            lags.setdefault(module, []).append(int(rec.message.body["tick_lag"]))
        elif channel == "truth" and lifted is None and rec.message.body.get("object_lifted"):
            lifted = rec.message.tick
    return {m: max(v[:-1] or [0]) for m, v in sorted(lags.items())}, lifted


def in_process(ticks: int) -> dict[str, Any]:
    """The same cores, wired the same way, stepped in one process without Zenoh; each core's cost."""
    settings = from_env({k: v for k, v in os.environ.items() if not k.startswith("LIDA_")})
    mind = InProcessMind.build(wiring(), read(settings.scenario_file()), seed=0)
    spent: Counter[str] = Counter()
    steps: Counter[str] = Counter()
    for name, core in mind.cores.items():
        core.step = _timed(core.step, name, spent, steps)  # type: ignore[method-assign]
    start = time.perf_counter()
    mind.run(ticks)
    elapsed = time.perf_counter() - start
    per_step = {name: spent[name] / steps[name] * 1e6 for name in mind.cores if steps[name]}
    return {"ticks": ticks, "seconds": elapsed, "ticks_per_s": ticks / elapsed, "us_per_step": per_step}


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
    print(f"one-hop latency over Zenoh on loopback ({args.messages} messages, encode+decode+validate included)")
    lat = report["latency"] = latency(args.messages)
    print(f"  p50 {lat['p50_us']:.0f} us   p99 {lat['p99_us']:.0f} us   lost {lat['lost']}")
    print(f"whole mind, lockstep, grip scenario, {args.ticks} ticks, {len(wiring().processes)} processes")
    dist = run_mind("lockstep", args.ticks)
    report["lockstep"] = {**asdict(dist), "ticks_per_s": dist.simulated_s * 1000 / dist.seconds}
    print(f"  {report['lockstep']['ticks_per_s']:.0f} ticks/s ({dist.seconds:.1f} s), {dist.cpu_s:.1f} CPU-s")
    print("the same cores in one process, no Zenoh")
    local = report["in_process"] = in_process(args.ticks)
    print(f"  {local['ticks_per_s']:.0f} ticks/s ({local['seconds']:.1f} s); per step: "
          + ", ".join(f"{n} {us:.0f} us" for n, us in local["us_per_step"].items()))
    ratio = report["ratio"] = report["lockstep"]["ticks_per_s"] / local["ticks_per_s"]
    print(f"ratio distributed / in-process: {ratio:.2f}")
    for rate in (1.0, 5.0):
        ticks = int(args.realtime_s * 1000 * rate)
        run = run_mind("realtime", ticks, rate=rate)
        cpu = run.cpu_s / run.simulated_s
        report[f"realtime_rate_{rate:g}"] = {**asdict(run), "cpu_per_simulated_s": cpu}
        print(f"whole mind, realtime, LIDA_RATE={rate:g}, {ticks} ticks: {cpu:.2f} CPU-s per simulated s; "
              f"largest tick lag " + ", ".join(f"{m} {lag}" for m, lag in run.lag.items()))
    if not args.no_native:
        report["native"] = native(args)
    _write(args, report)
    return 0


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
