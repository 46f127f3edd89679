"""Faults of the whole mind: a module that dies stops the set, and the recording is still finished."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from recorder.reader import metadata, read
from tests.support.procs import ROOT, env_of, free_port_base, messages_so_far, mind_env

pytestmark = pytest.mark.e2e


def _pids_of(pattern: str) -> list[int]:
    out = subprocess.run(["pgrep", "-f", pattern], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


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
        if honcho.poll() is None:
            os.killpg(honcho.pid, signal.SIGKILL)
        for pid in _pids_of("-m (sim|services|recorder)"):
            if env_of(pid).get("LIDA_AGENT") == "faults":
                os.kill(pid, signal.SIGKILL)
    text = output.decode(errors="replace")
    assert "sms.1 stopped (rc=-9)" in text, text[-2000:]
    assert "recorder.1 stopped (rc=0)" in text, text[-2000:]
    meta = metadata(recording)  # a finished file: its summary and metadata are there
    assert "lida.gaps" in meta and "lida.counts" in meta
    assert sum(1 for _ in read(recording)) > 100

