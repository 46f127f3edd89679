"""An experiment stopped by a signal stops the minds it started: no honcho or module outlives it."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support.procs import ROOT, free_port_base

pytestmark = pytest.mark.e2e


def _processes_with(variable: str) -> list[int]:
    """Pids whose environment holds `variable` (NAME=value) exactly."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            environ = (proc / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if variable.encode() in environ:
            found.append(int(proc.name))
    return found


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_stops_the_experiment_and_its_minds(tmp_path, signum):
    port = free_port_base(12)
    out = tmp_path / "grip"
    lida = str(Path(sys.executable).with_name("lida"))
    experiment = subprocess.Popen(
        [lida, "experiment", "grip", "--quick", "--out", str(out), "--port", str(port), "--quiet"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True,
    )
    mark = f"LIDA_ZENOH_PORT={port}"
    try:
        deadline = time.monotonic() + 120
        while not _processes_with(mark) and time.monotonic() < deadline:
            time.sleep(0.5)
        assert _processes_with(mark), "no mind started"
        time.sleep(3)  # the mind well under way
        experiment.send_signal(signum)
        assert experiment.wait(timeout=60) == 128 + signum
        deadline = time.monotonic() + 20
        while _processes_with(mark) and time.monotonic() < deadline:
            time.sleep(0.5)
        assert not _processes_with(mark), "processes of the stopped experiment's mind are still running"
    finally:
        if experiment.poll() is None:
            experiment.kill()
        for pid in _processes_with(mark):
            subprocess.run(["kill", "-9", str(pid)], check=False)
