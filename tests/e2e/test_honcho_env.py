"""honcho obeys the environment: plain `honcho start`, and a subset per "machine", take the variables set.

There is no .env for honcho to let win: the defaults live in services/runtime/settings.py, and a variable
set in the environment reaches every process as it is.

Recipes run: none as written: plain `honcho start` and a subset of its processes per "machine", the way the
several-machines recipes start theirs.
"""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path

import pytest

from lida.recordings.reader import finished, metadata, read
from tests.support.procs import ROOT, free_port_base, mind_env

pytestmark = pytest.mark.e2e

HONCHO = str(ROOT / ".venv" / "bin" / "honcho")
COGNITIVE = ["sensory_memory", "perception", "workspace", "global_workspace", "procedural", "sms"]


def overrides(tmp_path: Path, agent: str) -> dict[str, str]:
    return mind_env(
        free_port_base(9), LIDA_PACING="lockstep", LIDA_TICKS="300", LIDA_AGENT=agent,
        LIDA_RECORDING=str(tmp_path / "run.mcap"), LIDA_SEED="4", LIDA_LOG_LEVEL="WARNING",
    )


def check_recording(path: Path, agent: str) -> None:
    run = metadata(path)["lida.run"]
    assert (run["pacing"], run["ticks"], run["agent"], run["seed"]) == ("lockstep", "300", agent, "4")
    ticks = [r.message.tick for r in read(path) if r.topic == f"lida/{agent}/sim/sensors"]
    assert ticks and ticks[-1] == 300


def test_plain_honcho_start_takes_the_environment(tmp_path):
    env = overrides(tmp_path, "plain")
    proc = subprocess.run([HONCHO, "start"], env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert finished(tmp_path / "run.mcap"), f"the recording was not finished; honcho said:\n{proc.stdout[-3000:]}"
    check_recording(tmp_path / "run.mcap", "plain")


def test_two_honchos_with_subsets_take_the_environment(tmp_path):
    """The several-machines recipe on one machine: simulator and recorder in one honcho, the mind in another."""
    env = overrides(tmp_path, "split")
    mind = subprocess.Popen([HONCHO, "start", *COGNITIVE], env=env, cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        world = subprocess.run([HONCHO, "start", "sim", "recorder"], env=env, cwd=ROOT, capture_output=True,
                               text=True, timeout=300)
        assert world.returncode == 0, world.stdout[-3000:]
    finally:
        mind.send_signal(signal.SIGTERM)
        out, _ = mind.communicate(timeout=30)
    assert mind.returncode in (0, -signal.SIGTERM, 128 + signal.SIGTERM), out[-3000:]  # honcho's own code on SIGTERM
    assert all(f"{name}.1 stopped (rc=0)" in out for name in COGNITIVE), out[-3000:]
    check_recording(tmp_path / "run.mcap", "split")
