"""`lida conformance`: every Python module conforms; deliberately broken ones fail, saying how."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.support.procs import ROOT

from .conftest import LIDA, PYTHON_MODULES, conformance

pytestmark = pytest.mark.e2e


@pytest.mark.parametrize("module", sorted(PYTHON_MODULES))
def test_every_python_module_conforms_in_both_pacings(module, grip_reference, tmp_path):
    done = conformance(module, grip_reference, tmp_path, sys.executable, "-m", PYTHON_MODULES[module])
    assert done.returncode == 0, done.stdout + done.stderr
    assert "lockstep: ok" in done.stdout and "realtime: ok" in done.stdout
    assert f"conformance {module}: conforms" in done.stdout


def test_a_python_module_conforms_in_the_secure_profile(grip_reference, tmp_path):
    """`--secure DIR`: its own certificate (made in DIR by lida certs), TLS, a router with the access control."""
    done = conformance("perception", grip_reference, tmp_path, sys.executable, "-m", PYTHON_MODULES["perception"],
                       secure=tmp_path / "certs")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "secure profile" in done.stdout and "lockstep: ok" in done.stdout and "realtime: ok" in done.stdout
    assert (tmp_path / "certs" / "perception.pem").is_file()


BROKEN = {
    "missing-watermark": "watermark[2]: tick 30 seq 2, recorded tick 20 seq 2 (through 30, recorded through 20)",
    "wrong-seq": "seq 3 where 2 was due",
    "late-output": "features[0]: tick 2 seq 0, recorded tick 1 seq 0",
    "crash-on-bad-input": "before it was sent SIGTERM",
    "no-barrier": "published before the start-up barrier opened",
    "trusting": "health counts 8 invalid messages; it was sent 11: 8 bad inputs",
}


@pytest.mark.parametrize("fault", sorted(BROKEN))
def test_a_broken_candidate_fails_with_what_is_wrong(fault, grip_reference, tmp_path):
    done = conformance("sensory_memory", grip_reference, tmp_path, sys.executable, "-m",
                       "tests.support.broken_module", "sensory_memory", fault, pacing="lockstep")
    assert done.returncode == 1, done.stdout + done.stderr
    assert BROKEN[fault] in done.stdout, done.stdout
    assert "does not conform" in done.stdout


def test_a_crash_shows_the_candidates_last_words(grip_reference, tmp_path):
    done = conformance("sensory_memory", grip_reference, tmp_path, sys.executable, "-m",
                       "tests.support.broken_module", "sensory_memory", "crash-on-bad-input", pacing="realtime")
    assert done.returncode == 1
    assert "RuntimeError: cannot handle decode on lida/a1/sim/step" in done.stdout
    # It dies on the first bad input, before or just after its first health: either way that is said.
    assert "no health message" in done.stdout or "health counts 0 invalid messages; it was sent" in done.stdout


def test_a_candidate_that_trusts_everything_fails_in_realtime_too(grip_reference, tmp_path):
    """It follows the forged clock as well: 8 bad inputs counted, of 12 invalid messages."""
    done = conformance("sensory_memory", grip_reference, tmp_path, sys.executable, "-m",
                       "tests.support.broken_module", "sensory_memory", "trusting", pacing="realtime")
    assert done.returncode == 1, done.stdout + done.stderr
    assert "health counts 8 invalid messages; it was sent 12: 8 bad inputs" in done.stdout, done.stdout
    assert "kinds seq, src, tick, clock" in done.stdout


def test_a_program_that_never_joins_is_named(grip_reference, tmp_path):
    done = conformance("procedural", grip_reference, tmp_path, sys.executable, "-c", "raise SystemExit(3)",
                       pacing="lockstep")
    assert done.returncode == 1
    assert "exited with code 3 before declaring lida/a1/alive/procedural" in done.stdout


def test_usage_errors_are_refused_plainly(grip_reference, tmp_path):
    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([LIDA, "conformance", *args], cwd=ROOT, capture_output=True, text=True, timeout=60)

    no_command = run("sms", "--recording", str(grip_reference))
    assert no_command.returncode != 0 and "after --" in no_command.stderr
    unknown = run("cortex", "--recording", str(grip_reference), "--out", str(tmp_path), "--", "true")
    assert unknown.returncode == 2 and "no module 'cortex'" in unknown.stderr
    assert "Traceback" not in unknown.stderr + no_command.stderr


def test_the_readme_recipe_records_its_own_reference(tmp_path):
    """As README.md gives it (with --out kept out of the checkout): a reference per shipped scenario is made,
    then reused."""
    args = [LIDA, "conformance", "sensory_memory", "--out", str(tmp_path), "--ticks", "600", "--",
            ".venv/bin/python", "-m", "services.sensory_memory.main"]
    first = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=1200)
    assert first.returncode == 0, first.stdout + first.stderr
    for scenario in ("grip", "lift", "push", "priming"):  # every shipped scenario, each its own reference
        assert f"recording the reference ({scenario}, lockstep, 600 ticks)" in first.stderr
        assert (tmp_path / f"reference-{scenario}-600-seed0.mcap").exists()
        assert f"conformance sensory_memory: conforms ({scenario})" in first.stdout
    assert "behaviors selected: grip" in first.stdout and "conforms in 4 of 4 scenarios" in first.stdout
    again = subprocess.run([*args[:3], "--pacing", "lockstep", *args[3:]], cwd=ROOT, capture_output=True,
                           text=True, timeout=1200)
    assert again.returncode == 0 and "recording the reference" not in again.stderr


@pytest.mark.parametrize(("fault", "said", "pacing"), [
    ("bare-health", 'sensory_memory/health seq 0 (tick', "realtime"),
    ("bare-health", 'body: "tick_lag" is a required property', "realtime"),
    ("bad-manifest", 'body/consumed/0/inputs/0: "seq" is a required property', "realtime"),
    ("bad-watermark", '"through" is a required property', "lockstep"),
])
def test_a_candidates_malformed_runtime_messages_are_named_never_a_traceback(
    fault, said, pacing, grip_reference, tmp_path
):
    """A conformance tool reports a candidate's malformed health, manifest or watermark; it must not crash on one."""
    done = conformance("sensory_memory", grip_reference, tmp_path, sys.executable, "-m",
                       "tests.support.broken_module", "sensory_memory", fault, pacing=pacing)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "Traceback" not in done.stdout + done.stderr, done.stdout + done.stderr
    assert "does not conform" in done.stdout
    assert said in done.stdout, done.stdout


def test_a_health_without_its_optional_fields_conforms(grip_reference, tmp_path):
    """`skipped` is optional in the health schema: a candidate that leaves it out conforms (the tool once
    crashed on it with a KeyError)."""
    done = conformance("sensory_memory", grip_reference, tmp_path, sys.executable, "-m",
                       "tests.support.broken_module", "sensory_memory", "health-without-skipped", pacing="realtime")
    assert done.returncode == 0 and "Traceback" not in done.stdout + done.stderr, done.stdout + done.stderr
