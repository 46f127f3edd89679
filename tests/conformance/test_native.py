"""Sensory memory in Rust (native/): it conforms, its own tests pass, and the mind grips with it.

Built on demand by bin/native (cargo's release build; .ci/run builds it before the tests).
Skipped, saying why, on a machine without cargo: the mind itself needs only Python.
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from lida.recordings.reader import finished, read
from lida.recordings.replay import replay
from tests.support.procs import ROOT, free_port_base, mind_env, stopped_once_said, unreachable_router

from .conftest import LIDA, conformance

pytestmark = pytest.mark.e2e
NATIVE = ROOT / "bin" / "native"


@pytest.fixture(scope="module")
def built() -> None:
    if shutil.which("cargo") is None:
        pytest.skip("no cargo on this machine: the Rust module cannot be built (https://rustup.rs)")
    done = subprocess.run([str(NATIVE), "sensory_memory", "--build-only"], cwd=ROOT, capture_output=True,
                          text=True, timeout=1800)
    assert done.returncode == 0, done.stderr[-3000:]


def test_its_own_tests_pass_on_the_shared_vectors(built):
    # through bin/native, so the tests build into the same output outside the checkout (CARGO_TARGET_DIR)
    done = subprocess.run([str(NATIVE), "sensory_memory", "--test"], cwd=ROOT, capture_output=True, text=True,
                          timeout=1800)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]


def test_built_with_tls_it_conforms_in_the_secure_profile_and_without_tls_it_cannot_join(built, grip_reference,
                                                                                          tmp_path):
    """`lida conformance --secure`: TLS, its own certificate, a router with the access control of mind.toml."""
    tls = subprocess.run([str(NATIVE), "sensory_memory", "--tls", "--build-only"], cwd=ROOT, capture_output=True,
                         text=True, timeout=3600)
    assert tls.returncode == 0, tls.stderr[-3000:]
    certs = tmp_path / "certs"
    done = conformance("sensory_memory", grip_reference, tmp_path / "tls", str(NATIVE), "sensory_memory", "--tls",
                       secure=certs)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "lockstep: ok" in done.stdout and "realtime: ok" in done.stdout and "secure profile" in done.stdout
    plain = conformance("sensory_memory", grip_reference, tmp_path / "plain", str(NATIVE), "sensory_memory",
                        pacing="lockstep", secure=certs)
    assert plain.returncode == 1 and "lockstep: FAILED" in plain.stdout, plain.stdout


def test_the_rust_sensory_memory_conforms_in_both_pacings(built, grip_reference, tmp_path):
    done = conformance("sensory_memory", grip_reference, tmp_path, str(NATIVE), "sensory_memory")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "lockstep: ok" in done.stdout and "realtime: ok" in done.stdout


@pytest.mark.parametrize("pacing", ["lockstep", "realtime"])
def test_the_mind_grips_with_it(built, pacing, tmp_path):
    """README's recipe: `lida run --procfile Procfile.rust`; the Python core replays what Rust published."""
    recording = tmp_path / "run.mcap"
    env = mind_env(free_port_base(9), LIDA_PACING=pacing, LIDA_TICKS="3000", LIDA_RECORDING=str(recording),
                   LIDA_STORE=str(tmp_path / "store"))
    done = subprocess.run([LIDA, "run", "--procfile", "Procfile.rust"], env=env, cwd=ROOT, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert finished(recording)
    truths = [r.message for r in read(recording) if r.topic == "lida/a1/sim/truth"]
    assert any(t.body["object_lifted"] for t in truths), "the object was never lifted"
    result = replay(recording, "sensory_memory")
    assert result.ok and result.compared > 0, result.report()


def test_without_cargo_bin_native_says_what_is_needed(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    if Path("/usr/bin/cargo").exists() or Path("/bin/cargo").exists():
        pytest.skip("cargo is installed system-wide here")
    done = subprocess.run([str(NATIVE), "sensory_memory"], env=env, cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 2 and "cargo is needed" in done.stderr



def test_the_core_bench_of_its_readme_runs(built):
    """native/sensory_memory/README.md's figure outside Zenoh, as written (one repeat here)."""
    done = subprocess.run([str(NATIVE), "sensory_memory", "--example", "core_bench",
                           "protocol/vectors/sensory_memory/grip.json", "1"], cwd=ROOT,
                          capture_output=True, text=True, timeout=1800)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "per frame" in done.stdout + done.stderr


def test_in_lockstep_it_greets_a_returning_consumer_and_rejoins_itself(built, tmp_path):
    """PROTOCOL.md rule 9 and section 3.7 in Rust: when the SMS (its consumer) is killed and started again,
    sensory memory publishes its promise again so the new SMS can join; killed and started again itself,
    it waits for its producer's promise, adopts what it announced and resumes where the mind is."""
    from tests.support.mind import START_TIMEOUT_S, Mind

    mind = Mind(tmp_path, "Procfile.rust", LIDA_PACING="lockstep", LIDA_TICKS="0")
    try:
        mind.start_all()
        mind.wait(lambda: mind.through() >= 1500, START_TIMEOUT_S, "the lockstep mind to reach tick 1500")
        for victim in ("sms", "sensory_memory"):
            mind.kill(victim)
            time.sleep(1.0)
            stalled = mind.through()
            mind.start(victim)
            mind.wait(lambda: mind.through() >= stalled + 1000, 60,  # noqa: B023
                      f"lockstep to go on with {victim} back")
            mind.said(victim, "joining a running mind at tick")
        native = "".join(line for _, line in mind.lines[("sensory_memory", 1)])
        assert "sms left the mind" in native and "sms is back" in native, native[-2000:]
        for module in ("perception", "sms"):
            last = mind.last(f"/{module}/health")
            assert last is not None and last.body["invalid"] == 0, (module, last and last.body)
        codes = mind.stop()
    finally:
        mind.close()
    assert set(codes.values()) == {0}, codes


def test_waiting_for_its_router_it_says_so_and_stops_on_a_signal(built, tmp_path):
    """As every Python process of the mind does (tests/e2e/test_signals.py): a client whose router is down."""
    env = mind_env(free_port_base(9), ZENOH_CONFIG=str(unreachable_router(tmp_path)), LIDA_AGENT="signals",
                   LIDA_LOG_LEVEL="INFO")
    for signum in (signal.SIGTERM, signal.SIGINT):
        seconds, code = stopped_once_said(f"exec {NATIVE} sensory_memory", env, tmp_path / f"native.{signum}.log",
                                          "waiting for Zenoh to connect (client of tcp/127.0.0.1:", signum)
        print(f"{signal.Signals(signum).name}: stopped after {seconds:.2f} s, rc {code}")
        assert code == 0 and seconds < 5.0
