"""deploy/README.md's several-machines recipe, run as written on two network namespaces joined by a veth pair.

Host A (the simulator's) runs its router and `honcho start sim recorder`; host B (the mind's) runs its
router, connected to A's, and `honcho start` of the six cognitive modules; every process is a client of
its own host's router (deploy/client.json5). A bounded lockstep run over the two hosts records exactly
the messages of the same run on one machine, and a realtime run grips.

Recipes run:
    .venv/bin/python -m lida.deploy.router deploy/sim-host.json5 &
    ZENOH_CONFIG=deploy/client.json5 .venv/bin/honcho start sim recorder
    .venv/bin/python -m lida.deploy.router deploy/mind-host.json5 &
    ZENOH_CONFIG=deploy/client.json5 .venv/bin/honcho start sensory_memory perception workspace \
        global_workspace procedural sms
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import subprocess
from collections import defaultdict
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from lida.recordings.reader import finished, read
from tests.e2e.conftest import run_mind
from tests.support.procs import ROOT, stop_gently

pytestmark = pytest.mark.e2e

PYTHON = ".venv/bin/python"
HONCHO = ".venv/bin/honcho"
COGNITIVE = ["sensory_memory", "perception", "workspace", "global_workspace", "procedural", "sms"]
DEPLOY_ADDRESS = "192.0.2.10"  # the placeholder of deploy/mind-host.json5
SEED = "0"
LOCKSTEP_TICKS = 1500
REALTIME_TICKS = 4000
TIMEOUT_S = 300


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


@dataclass(frozen=True)
class Hosts:
    """Two network namespaces joined by a veth pair: A (10.213.x.1) and B (10.213.x.2)."""

    a: str
    b: str
    address_a: str


@contextlib.contextmanager
def two_hosts() -> Iterator[Hosts]:
    """Make the namespaces (skip if not permitted); always delete them."""
    if shutil.which("ip") is None:
        pytest.skip("no `ip` (iproute2) on this machine: cannot make network namespaces")
    tag = secrets.token_hex(3)
    a, b = f"lida-a-{tag}", f"lida-b-{tag}"
    made: list[str] = []
    try:
        first = _ip("netns", "add", a)
        if first.returncode != 0:
            pytest.skip(f"`ip netns add` is not permitted here (needs root): {first.stderr.strip()}")
        made.append(a)
        subnet = f"10.213.{int(tag[:2], 16)}"
        steps = [
            ("netns", "add", b),
            ("link", "add", f"lva{tag}", "type", "veth", "peer", "name", f"lvb{tag}"),
            ("link", "set", f"lva{tag}", "netns", a),
            ("link", "set", f"lvb{tag}", "netns", b),
            ("-n", a, "addr", "add", f"{subnet}.1/30", "dev", f"lva{tag}"),
            ("-n", b, "addr", "add", f"{subnet}.2/30", "dev", f"lvb{tag}"),
            ("-n", a, "link", "set", "lo", "up"),
            ("-n", b, "link", "set", "lo", "up"),
            ("-n", a, "link", "set", f"lva{tag}", "up"),
            ("-n", b, "link", "set", f"lvb{tag}", "up"),
        ]
        for step in steps:
            done = _ip(*step)
            assert done.returncode == 0, f"ip {' '.join(step)}: {done.stderr}"
            if step[:2] == ("netns", "add"):
                made.append(b)
        yield Hosts(a, b, f"{subnet}.1")
    finally:
        for name in made:  # deleting a namespace deletes its end of the veth pair, and so the pair
            _ip("netns", "del", name)


def _env() -> dict[str, str]:
    """This environment without the mind's variables: the recipe sets its own on the command line."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("LIDA_") and k != "ZENOH_CONFIG"}
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _start(host: str, args: list[str], log: Path) -> subprocess.Popen:
    out = open(log, "w")  # noqa: SIM115 - closed with the process
    return subprocess.Popen(
        ["ip", "netns", "exec", host, *args], cwd=ROOT, env=_env(), stdout=out, stderr=subprocess.STDOUT, text=True
    )


def run_deployed(hosts: Hosts, folder: Path, pacing: str, ticks: int) -> Path:
    """The recipe of deploy/README.md, the address of host A edited into a copy of mind-host.json5."""
    folder.mkdir(parents=True)
    mind_host = folder / "mind-host.json5"
    text = (ROOT / "deploy" / "mind-host.json5").read_text()
    assert DEPLOY_ADDRESS in text
    mind_host.write_text(text.replace(DEPLOY_ADDRESS, hosts.address_a))
    recording = folder / "run.mcap"
    run_env = [
        f"LIDA_PACING={pacing}",
        f"LIDA_TICKS={ticks}",
        f"LIDA_SEED={SEED}",
        f"LIDA_RECORDING={recording}",
        f"LIDA_STORE={folder / 'store'}",
    ]
    client = ["env", "ZENOH_CONFIG=deploy/client.json5", *run_env]
    procs = {
        "router-a": _start(
            hosts.a, [PYTHON, "-m", "lida.deploy.router", "deploy/sim-host.json5"], folder / "router-a.log"
        ),
        "router-b": _start(hosts.b, [PYTHON, "-m", "lida.deploy.router", str(mind_host)], folder / "router-b.log"),
        "mind": _start(hosts.b, [*client, HONCHO, "start", *COGNITIVE], folder / "mind.log"),
    }
    try:
        world = _start(hosts.a, [*client, HONCHO, "start", "sim", "recorder"], folder / "world.log")
        procs["world"] = world
        try:
            world_rc = world.wait(TIMEOUT_S)
        except subprocess.TimeoutExpired:
            world_rc = None
        codes = {name: stop_gently(procs[name]) for name in ("world", "mind", "router-b", "router-a")}
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
    logs = "\n".join(f"== {p.name}\n{p.read_text()[-2500:]}" for p in sorted(folder.glob("*.log")))
    assert world_rc == 0, f"the simulator's host did not finish on its own (rc {world_rc})\n{logs}"
    assert codes["mind"] in (0, -signal.SIGTERM, 128 + signal.SIGTERM), logs  # honcho's own code on SIGTERM
    mind_log = (folder / "mind.log").read_text()
    assert all(f"{name}.1 stopped (rc=0)" in mind_log for name in COGNITIVE), logs
    assert codes["router-a"] == 0 and codes["router-b"] == 0, logs
    assert finished(recording), f"the recording was not finished\n{logs}"
    return recording


def channels(path: Path) -> dict[str, list[tuple[int, int, object]]]:
    """Per topic (health left out), the (tick, seq, body) of every message, in order."""
    out: dict[str, list[tuple[int, int, object]]] = defaultdict(list)
    for r in read(path):
        if not r.topic.endswith("/health"):
            out[r.topic].append((r.message.tick, r.message.seq, r.message.body))
    return dict(out)


def test_the_recipe_on_two_hosts_records_the_one_machine_run_and_grips(tmp_path):
    with two_hosts() as hosts:
        deployed = run_deployed(hosts, tmp_path / "two-hosts", "lockstep", LOCKSTEP_TICKS)
        realtime = run_deployed(hosts, tmp_path / "realtime", "realtime", REALTIME_TICKS)

    local = run_mind(
        tmp_path / "one-machine",
        ticks=LOCKSTEP_TICKS,
        seed=int(SEED),
        LIDA_STORE=str(tmp_path / "one-machine" / "store"),
    )
    assert local.returncode == 0, local.output[-3000:]
    assert finished(local.recording)
    two, one = channels(deployed), channels(local.recording)
    assert two.keys() == one.keys()
    for topic in one:
        assert two[topic] == one[topic], topic
    sensors = [tick for tick, _, _ in one["lida/a1/sim/sensors"]]
    assert sensors[-1] == LOCKSTEP_TICKS

    lifted = [tick for tick, _, body in channels(realtime).get("lida/a1/sim/truth", []) if body["object_lifted"]]
    assert lifted, "the realtime run over two hosts never lifted the object"
    print(
        f"two hosts: {sum(map(len, two.values()))} messages on {len(two)} topics equal the one-machine run's; "
        f"realtime: lifted from tick {lifted[0]}"
    )
