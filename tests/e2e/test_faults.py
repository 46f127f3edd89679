"""Faults of the whole mind: a module that dies stops the set, and the recording is still finished.

Recipes run: none of the documents': a module is killed under `lida run` (the README's Faults section says
what then happens).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from lida.recordings.reader import metadata, read
from tests.support.procs import ROOT, env_of, free_port_base, messages_so_far, mind_env

pytestmark = pytest.mark.e2e


def _pids_of(pattern: str) -> list[int]:
    out = subprocess.run(["pgrep", "-f", "--", pattern], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def _kill_mind(honcho: subprocess.Popen, agent: str) -> None:
    """Whatever is left of a test's mind (its processes found by their LIDA_AGENT), gone; a frozen one too."""
    if honcho.poll() is None:
        os.killpg(honcho.pid, signal.SIGKILL)
    for pid in _pids_of("-m (sim|services|recorder)"):
        if env_of(pid).get("LIDA_AGENT") == agent:
            os.kill(pid, signal.SIGCONT)
            os.kill(pid, signal.SIGKILL)


def test_a_killed_module_stops_the_set_and_the_recording_is_finished(tmp_path):
    recording = tmp_path / "killed.mcap"
    env = mind_env(free_port_base(9), LIDA_PACING="realtime", LIDA_TICKS="0", LIDA_RECORDING=str(recording),
                   LIDA_AGENT="faults")
    lida = Path(sys.executable).with_name("lida")
    honcho = subprocess.Popen([str(lida), "run"], env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and messages_so_far(recording) <= 150:  # the mind is well under way
            time.sleep(0.5)
        victims = [p for p in _pids_of("services.sms.main") if env_of(p).get("LIDA_AGENT") == "faults"]
        assert victims, "the sms process was not found"
        os.kill(victims[0], signal.SIGKILL)
        output, _ = honcho.communicate(timeout=30)
    finally:
        _kill_mind(honcho, "faults")
    text = output.decode(errors="replace")
    assert "sms.1 stopped (rc=-9)" in text, text[-2000:]
    assert "recorder.1 stopped (rc=0)" in text, text[-2000:]
    meta = metadata(recording)  # a finished file: its summary and metadata are there
    assert "lida.gaps" in meta and "lida.counts" in meta
    assert sum(1 for _ in read(recording)) > 100



def test_a_lockstep_run_ends_only_once_the_recorder_has_written_it(tmp_path):
    """The recorder is frozen (SIGSTOP) mid-run, so the run's last messages wait unwritten in its
    sockets: the clock module waits for done/recorder instead of ending the run (under honcho its
    exit stops the set, and a recorder still behind was SIGKILLed 5 s later), and once the recorder
    goes on the recording is finished and holds the sim's last step."""
    recording = tmp_path / "behind.mcap"
    ticks = 2000
    env = mind_env(free_port_base(9), LIDA_PACING="lockstep", LIDA_TICKS=str(ticks), LIDA_RECORDING=str(recording),
                   LIDA_AGENT="behind", LIDA_LOG_LEVEL="INFO")
    lida = Path(sys.executable).with_name("lida")
    honcho = subprocess.Popen([str(lida), "run"], env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              start_new_session=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(honcho.stdout.readline, b"")), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and messages_so_far(recording) <= 100:
            time.sleep(0.2)
        recorder = [p for p in _pids_of("-m recorder.main") if env_of(p).get("LIDA_AGENT") == "behind"]
        assert recorder, "the recorder process was not found"
        os.kill(recorder[0], signal.SIGSTOP)
        waiting = b"waiting for the done token (the run written) of recorder"
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and not any(waiting in line for line in lines):
            assert honcho.poll() is None, b"".join(lines).decode(errors="replace")[-3000:]
            time.sleep(0.2)
        assert any(waiting in line for line in lines), b"".join(lines).decode(errors="replace")[-3000:]
        time.sleep(1.0)
        assert honcho.poll() is None  # the run is not ended while its recorder is behind
        os.kill(recorder[0], signal.SIGCONT)
        honcho.wait(60)
        reader.join(10)
    finally:
        _kill_mind(honcho, "behind")
    text = b"".join(lines).decode(errors="replace")
    assert "recorder.1 stopped (rc=0)" in text, text[-3000:]
    assert metadata(recording)["lida.gaps"]["complete"] == "true"
    sim_ticks = [r.message.tick for r in read(recording) if r.topic == "lida/behind/sim/watermark"]
    assert max(sim_ticks) >= ticks - 10, max(sim_ticks)
