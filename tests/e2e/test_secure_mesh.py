"""deploy/README.md's secure profile (deploy/secure/), run as written: TLS both ways, a certificate per process
and access control by certificate, generated from mind.toml.

The test makes its certificates with `lida certs`, copies the profile's files with only the certificate
directory, the ports and the simulator host's address put in, and runs the two-host recipe on loopback: the
simulator's host's router (router.json5 --mind mind.toml) with `honcho start sim recorder`, the mind's
host's router (mind-host.json5, connected to the first over TLS with the routers' certificate) with the six
cognitive modules, every process a client of its own router showing its own certificate (client.json5,
`{process}.pem`). While the realtime mind runs:

- peers without a certificate, with a module's common name from another CA, or with plain TCP are refused;
- an observer (observer.json5, the observer's certificate) receives the mind's messages and tokens, and
  what it puts, deletes and declares on the mind's keys (a clock stamped tick 2**40 on sim/clock, a step
  message of the SMS's on sms/step, undecodable bytes on both, a liveliness token) never reaches the mind:
  not in the recording, not in the modules' count of invalid messages, not among the tokens;
- perception's own certificate putting the same on the SMS's and the simulator's keys is no better
  off: a module may publish only on its own keys, and the simulator (which consumes sms/step) sees nothing;
- and the simulator's certificate putting undecodable bytes on its own sim/clock once is heard by every
  module that consumes it (each counts exactly one invalid message): the same counter would have shown
  the observer's and perception's messages, had the routers let them through.

A second test runs the whole mind in lockstep on one router of the profile: it grips, and the recording
is complete.

Recipes run:
    ZENOH_CONFIG=deploy/secure/client.json5 .venv/bin/honcho start -f Procfile.rust-secure
    .venv/bin/lida certs deploy/secure/certs --address 192.0.2.10
    .venv/bin/python -m lida.deploy.router deploy/secure/router.json5 --mind mind.toml &
    ZENOH_CONFIG=deploy/secure/client.json5 .venv/bin/honcho start sim recorder
    .venv/bin/python -m lida.deploy.router deploy/secure/mind-host.json5 --mind mind.toml &
    ZENOH_CONFIG=deploy/secure/client.json5 .venv/bin/honcho start sensory_memory perception workspace \
        global_workspace procedural sms
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import threading
import time
from collections import defaultdict
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import zenoh

from lida.recordings.reader import finished, metadata, read
from services.runtime.envelope import Message, decode, encode
from services.runtime.step import Expander
from services.runtime.zenoh_session import free_port_base
from tests.support.procs import ROOT, stop_gently

pytestmark = pytest.mark.e2e

PYTHON = ".venv/bin/python"
HONCHO = ".venv/bin/honcho"
LIDA = ".venv/bin/lida"
SECURE = ROOT / "deploy" / "secure"
CERTS = "deploy/secure/certs"  # the certificate directory the profile's files name
PORT = "7447"  # the port they name
SIM_HOST = "192.0.2.10"  # the placeholder of deploy/secure/mind-host.json5 for the simulator's host
AGENT = "a1"
COGNITIVE = ["sensory_memory", "perception", "workspace", "global_workspace", "procedural", "sms"]
TICKS = 4000
FORGED_TICK = 2**40
RUN_TIMEOUT_S = 90
REFUSE_TIMEOUT_MS = 3000


def _key(module: str, channel: str) -> str:
    return f"lida/{AGENT}/{module}/{channel}"


CLOCK, SMS_STEP, SENSORS = _key("sim", "clock"), _key("sms", "step"), _key("sim", "sensors")
MOTOR = _key("sms", "motor")  # the SMS's motor commands, carried by its step messages, as the recording has them
SIM_STEP = _key("sim", "step")  # the sensors travel in the simulator's step messages
FORGED = {
    CLOCK: encode(Message("clock", 1, "sim", 10**9, FORGED_TICK, {"rate": 1.0, "every": 50})),
    SMS_STEP: encode(
        Message(
            "step",
            1,
            "sms",
            10**9,
            FORGED_TICK,
            {
                "out": {
                    "motor": {"seq": 10**9, "body": {"commands": [{"motor": "grip", "value": 1e9}], "plan": "forged"}}
                }
            },
        )
    ),
}
GARBAGE = b"\xc1 not an envelope"


def _profile(folder: Path, name: str, out: str, certs: Path, **replace: str) -> Path:
    """A copy of deploy/secure/<name> naming `certs` and the given replacements (each must occur)."""
    text = (SECURE / name).read_text()
    for old, new in {CERTS: str(certs), **replace}.items():
        assert old in text, f"{name} no longer names {old}"
        text = text.replace(old, new)
    path = folder / out
    path.write_text(text)
    return path


def _env(**run: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("LIDA_") and k != "ZENOH_CONFIG"}
    env.update(PYTHONUNBUFFERED="1", **run)
    return env


def _start(args: list[str], log: Path, **run: str) -> subprocess.Popen:
    out = open(log, "w")  # noqa: SIM115 - closed with the process
    return subprocess.Popen(
        args, cwd=ROOT, env=_env(**run), stdout=out, stderr=subprocess.STDOUT, text=True, start_new_session=True
    )


def _routing(log: Path, proc: subprocess.Popen, timeout: float = 60.0) -> bool:
    """Wait for lida.deploy.router to say it is routing (False if it stopped or took too long)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if "lida.deploy.router: routing with" in log.read_text():
            return True
        time.sleep(0.1)
    return False


def _peer(
    port: int, ca: Path, cert: Path | None = None, protocol: str = "tls", timeout_ms: int = REFUSE_TIMEOUT_MS
) -> zenoh.Config:
    """A client of the router on `port` trusting `ca`, showing `cert` (.pem and .key) if given."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([f"{protocol}/127.0.0.1:{port}"]))
    conf.insert_json5("connect/timeout_ms", str(timeout_ms))
    tls: dict[str, object] = {"root_ca_certificate": str(ca)}
    if cert is not None:
        tls.update(connect_certificate=f"{cert}.pem", connect_private_key=f"{cert}.key", enable_mtls=True)
    conf.insert_json5("transport/link/tls", json.dumps(tls))
    return conf


def _refused(conf: zenoh.Config) -> str:
    """Why opening a session with `conf` failed ('' if it opened)."""
    try:
        session = zenoh.open(conf)
    except zenoh.ZError as exc:
        return str(exc) or "refused"
    session.close()
    return ""


class Observer:
    """The observer's session: everything it receives on lida/<agent>/**, and its attempts to publish."""

    def __init__(self, conf: zenoh.Config) -> None:
        self.session = zenoh.open(conf)
        self.lock = threading.Lock()
        self.samples: list[tuple[str, bytes]] = []
        self.tokens: set[str] = set()
        self.invalid: dict[str, int] = {}  # the latest health's count of invalid messages, per module
        self.attempts = 0
        self.stop = threading.Event()
        self._sub = self.session.declare_subscriber(f"lida/{AGENT}/**", self._on_sample)
        self._alive = self.session.liveliness().declare_subscriber(
            f"lida/{AGENT}/alive/*", self._on_token, history=True
        )
        self._thread = threading.Thread(target=self._attack, daemon=True)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        with self.lock:
            self.samples.append((key, payload))
            if key.endswith("/health") and sample.kind == zenoh.SampleKind.PUT:
                message = decode(payload, key)
                self.invalid[message.src] = message.body["invalid"]

    def _on_token(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            with self.lock:
                self.tokens.add(str(sample.key_expr).rsplit("/", 1)[-1])

    def received(self, key: str) -> list[bytes]:
        with self.lock:
            return [payload for k, payload in self.samples if k == key]

    def wait(self, condition, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if condition():
                    return True
            time.sleep(0.05)
        return False

    def start_attack(self) -> None:
        self._token = self.session.liveliness().declare_token(f"lida/{AGENT}/alive/intruder")
        self._thread.start()

    def _attack(self) -> None:
        publishers = {key: self.session.declare_publisher(key) for key in FORGED}
        while not self.stop.wait(0.02):
            for key, forged in FORGED.items():
                publishers[key].put(forged)
                self.session.put(key, GARBAGE)
                self.session.delete(key)
                self.attempts += 3

    def close(self) -> None:
        self.stop.set()
        if self._thread.is_alive():
            self._thread.join(5)
        if not self.session.is_closed():
            self.session.close()


def test_the_secure_profile_admits_the_mind_refuses_strangers_and_ignores_the_observer(tmp_path):
    started = time.monotonic()
    certs, foreign = tmp_path / "certs", tmp_path / "foreign"
    for folder in (certs, foreign):  # foreign: another CA, whose certificates name the same common names
        made = subprocess.run(
            [LIDA, "certs", str(folder), "--address", "127.0.0.1"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert made.returncode == 0, made.stdout + made.stderr
    base = free_port_base(2)
    port_a, port_b = base, base + 1
    router_a = _profile(tmp_path, "router.json5", "router.json5", certs, **{PORT: str(port_a)})
    router_b = _profile(
        tmp_path,
        "mind-host.json5",
        "mind-host.json5",
        certs,
        **{f"tls/{SIM_HOST}:{PORT}": f"tls/127.0.0.1:{port_a}", PORT: str(port_b)},
    )
    client_a = _profile(tmp_path, "client.json5", "client-a.json5", certs, **{PORT: str(port_a)})
    client_b = _profile(tmp_path, "client.json5", "client-b.json5", certs, **{PORT: str(port_b)})
    observer_conf = _profile(tmp_path, "observer.json5", "observer.json5", certs, **{PORT: str(port_a)})
    recording = tmp_path / "run.mcap"
    run = {
        "LIDA_PACING": "realtime",
        "LIDA_TICKS": str(TICKS),
        "LIDA_SEED": "0",
        "LIDA_RECORDING": str(recording),
        "LIDA_STORE": str(tmp_path / "store"),
    }

    procs: dict[str, subprocess.Popen] = {}
    control: zenoh.Session | None = None
    observer: Observer | None = None
    impostor: Observer | None = None
    world_rc: int | None = None
    heard, before, after, tokens, codes = False, {}, {}, [], {}
    try:
        guard = ["--mind", "mind.toml"]  # the access control generated from the mind's graph
        procs["router-a"] = _start(
            [PYTHON, "-m", "lida.deploy.router", str(router_a), *guard], tmp_path / "router-a.log"
        )
        procs["router-b"] = _start(
            [PYTHON, "-m", "lida.deploy.router", str(router_b), *guard], tmp_path / "router-b.log"
        )
        for name in ("router-a", "router-b"):
            assert _routing(tmp_path / f"{name}.log", procs[name]), (tmp_path / f"{name}.log").read_text()
        ca = certs / "ca.pem"
        control = zenoh.open(_peer(port_a, ca, certs / "sim", timeout_ms=30_000))  # the simulator's own certificate
        impostor = Observer(_peer(port_a, ca, certs / "perception", timeout_ms=30_000))  # perception's
        observer = Observer(zenoh.Config.from_file(str(observer_conf)))
        strangers = {
            "no certificate": _peer(port_a, ca),
            "the simulator's common name from another CA": _peer(port_a, ca, foreign / "sim"),
            "the observer's common name from another CA": _peer(port_a, ca, foreign / "observer"),
            "plain TCP": _peer(port_a, ca, protocol="tcp"),
        }
        with ThreadPoolExecutor(len(strangers)) as pool:
            refusals = dict(zip(strangers, pool.map(_refused, strangers.values()), strict=True))

        procs["mind"] = _start([HONCHO, "start", *COGNITIVE], tmp_path / "mind.log", ZENOH_CONFIG=str(client_b), **run)
        procs["world"] = _start(
            [HONCHO, "start", "sim", "recorder"], tmp_path / "world.log", ZENOH_CONFIG=str(client_a), **run
        )
        if observer.wait(lambda: any(k == SIM_STEP for k, _ in observer.samples), RUN_TIMEOUT_S):
            observer.start_attack()
            impostor.start_attack()
            with contextlib.suppress(subprocess.TimeoutExpired):
                world_rc = procs["world"].wait(RUN_TIMEOUT_S)
        # The modules' counts are cumulative: after the run, each of the six has counted all it refused.
        if world_rc == 0 and observer.wait(lambda: all(m in observer.invalid for m in COGNITIVE), 15):
            with observer.lock:
                before = {m: observer.invalid[m] for m in COGNITIVE}
            # The modules go on after the simulator's end (each pumps until stopped, health every second):
            # one undecodable clock from the mind's certificate is counted once by each of the six.
            control.put(CLOCK, GARBAGE)
            heard = observer.wait(lambda: all(observer.invalid.get(m) == 1 for m in COGNITIVE), 10)
            time.sleep(2.5)  # the observer attacking still: two more health messages each
            with observer.lock:
                after = dict(observer.invalid)
            replies = control.liveliness().get(f"lida/{AGENT}/alive/*", timeout=5)
            tokens = sorted({str(r.ok.key_expr).rsplit("/", 1)[-1] for r in replies if r.ok})
        observer.close()
        impostor.close()
        codes = {name: stop_gently(procs[name]) for name in ("world", "mind", "router-b", "router-a")}
    finally:
        for session in (observer, impostor, control):
            if session is not None:
                with contextlib.suppress(Exception):  # closed already, or closing anyway
                    session.close()
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)  # anything honcho left behind
            proc.wait(10)
    logs = "\n".join(f"== {p.name}\n{p.read_text()[-2500:]}" for p in sorted(tmp_path.glob("*.log")))

    # Strangers are refused at the handshake: the session does not open.
    assert all(refusals.values()), f"{refusals}\n{logs}"

    assert observer.received(SIM_STEP), f"the observer never received the simulator's sensors\n{logs}"

    # The mind ran, over the two routers, to its end, and the recording is complete.
    assert world_rc == 0, f"the simulator's host did not finish on its own (rc {world_rc})\n{logs}"
    mind_log = (tmp_path / "mind.log").read_text()
    assert all(f"{name}.1 stopped (rc=0)" in mind_log for name in COGNITIVE), logs
    assert codes["router-a"] == 0 and codes["router-b"] == 0, logs
    assert finished(recording), logs
    meta = metadata(recording)
    assert meta["lida.gaps"]["complete"] == "true", meta["lida.gaps"]
    counts = meta["lida.counts"]
    assert counts["undecodable"] == "0" and counts["dropped"] == "0", counts
    recorded = list(read(recording))
    by_key: dict[str, list[Message]] = defaultdict(list)
    for r in recorded:
        by_key[r.topic].append(r.message)
    assert by_key[SENSORS][-1].tick >= TICKS - 10, "the simulator did not reach the end tick"
    assert by_key[CLOCK], "no clock messages from the simulator itself"

    # Nothing the observer or perception's certificate sent reached the mind: no forged message recorded,
    # no invalid one counted.
    forged = [r for r in recorded if r.message.tick >= FORGED_TICK or r.message.body.get("plan") == "forged"]
    assert not forged, forged[:3]
    for key in (CLOCK, SMS_STEP):
        assert counts.get(f"{key}.undecodable", "0") == "0"
    for key in (CLOCK, MOTOR):
        seqs = [m.seq for m in by_key[key]]
        assert seqs == list(range(len(seqs))), f"{key}: not the mind's own sequence"
    # Health may be dropped under load (it is sent with congestion control DROP): the simulator's last one
    # recorded, and each module's first after the run as the observer heard it, count every invalid message.
    assert by_key[_key("sim", "health")], "the simulator's health was not recorded"
    recorded_invalid = {m: msgs[-1].body["invalid"] for m in ["sim", *COGNITIVE] if (msgs := by_key[_key(m, "health")])}
    assert recorded_invalid == dict.fromkeys(recorded_invalid, 0), recorded_invalid
    assert before == dict.fromkeys(COGNITIVE, 0), f"after the run, the modules counted invalid messages: {before}"
    invalid = {"sim": recorded_invalid["sim"], **before}
    # ...while one message from the simulator's certificate on its own key, after the run, was counted by all six.
    assert heard and all(after[m] == 1 for m in COGNITIVE), after
    assert "intruder" not in tokens and set(COGNITIVE) <= set(tokens), tokens

    # The observer received the mind's messages and tokens.
    expander = Expander(f"lida/{AGENT}")
    seen = [m.seq for p in observer.received(SIM_STEP) for m in expander.view(decode(p, SIM_STEP)) if m.key == SENSORS]
    assert seen == [m.seq for m in by_key[SENSORS]], "the observer's sensors differ from the recording's"
    assert set(COGNITIVE) | {"sim", "recorder"} <= observer.tokens, observer.tokens
    assert observer.attempts > 0 and impostor.attempts > 0
    # Perception's certificate may subscribe only to what perception consumes: its lida/<agent>/** heard
    # nothing of the mind (only its own puts, which a session delivers to itself).
    overheard = {key for key, _ in impostor.samples} - set(FORGED)
    assert not overheard, overheard

    seen_last = by_key[SENSORS][-1].tick
    why = {name: reason.split(" at ")[0] for name, reason in refusals.items()}
    print(
        f"\nsecure mesh: refused {why}; recorded {len(recorded)} messages, sensors to tick {seen_last};"
        f" the observer received {len(observer.samples)}; none of its {observer.attempts} puts and deletes, nor"
        f" perception's {impostor.attempts}, on {CLOCK} and {SMS_STEP} reached the mind (invalid {invalid}); one"
        f" undecodable clock from the simulator's certificate: invalid {after}; tokens {tokens};"
        f" {time.monotonic() - started:.1f} s"
    )


@pytest.mark.parametrize("procfile", ["Procfile", "Procfile.rust-secure"])
def test_the_whole_mind_grips_in_lockstep_in_the_secure_profile(procfile, tmp_path):
    """One host: its router (router.json5 --mind mind.toml) and all eight processes, each with its own
    certificate; the lockstep grip runs to its end, lifts, and the recording is complete. With
    Procfile.rust-secure, sensory memory is the Rust module built with Zenoh's TLS transport
    (`bin/native sensory_memory --tls`), and the Python core replays what it published."""
    if procfile != "Procfile":
        if shutil.which("cargo") is None and not (Path.home() / ".cargo" / "bin" / "cargo").exists():
            pytest.skip("no cargo on this machine: the Rust module cannot be built (https://rustup.rs)")
        built = subprocess.run(
            ["bin/native", "sensory_memory", "--tls", "--build-only"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=3600,
        )
        assert built.returncode == 0, built.stderr[-3000:]
    certs = tmp_path / "certs"
    made = subprocess.run([LIDA, "certs", str(certs)], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert made.returncode == 0, made.stdout + made.stderr
    port = free_port_base(1)
    router = _profile(tmp_path, "router.json5", "router.json5", certs, **{PORT: str(port)})
    client = _profile(tmp_path, "client.json5", "client.json5", certs, **{PORT: str(port)})
    recording = tmp_path / "lockstep.mcap"
    procs: dict[str, subprocess.Popen] = {}
    try:
        procs["router"] = _start(
            [PYTHON, "-m", "lida.deploy.router", str(router), "--mind", "mind.toml"], tmp_path / "router.log"
        )
        assert _routing(tmp_path / "router.log", procs["router"]), (tmp_path / "router.log").read_text()
        procs["mind"] = _start(
            [HONCHO, "start", "-f", procfile],
            tmp_path / "mind.log",
            ZENOH_CONFIG=str(client),
            LIDA_PACING="lockstep",
            LIDA_TICKS="3000",
            LIDA_RECORDING=str(recording),
            LIDA_STORE=str(tmp_path / "store"),
        )
        rc = procs["mind"].wait(RUN_TIMEOUT_S * 2)
    finally:
        for proc in procs.values():
            stop_gently(proc)
    logs = "\n".join(f"== {p.name}\n{p.read_text()[-2500:]}" for p in sorted(tmp_path.glob("*.log")))
    assert rc == 0 and finished(recording), logs
    assert metadata(recording)["lida.gaps"]["complete"] == "true", logs
    summary = subprocess.run([LIDA, "summary", str(recording)], cwd=ROOT, capture_output=True, text=True).stdout
    assert "object lifted yes" in summary, summary
    if procfile != "Procfile":
        from lida.recordings.replay import replay  # noqa: PLC0415 - only the Rust variant is replayed

        result = replay(recording, "sensory_memory")
        assert result.ok and result.compared > 0, result.report()
