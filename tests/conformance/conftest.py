"""A reference recording for the conformance tests: the whole Python mind in lockstep, made once."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from lida.protocol.conformance import reference
from tests.support.procs import ROOT

LIDA = str(Path(sys.executable).with_name("lida"))
PYTHON_MODULES = {
    "sim": "sim.main",
    "sensory_memory": "services.sensory_memory.main",
    "perception": "services.perception.main",
    "workspace": "services.workspace.main",
    "global_workspace": "services.global_workspace.main",
    "procedural": "services.procedural.main",
    "sms": "services.sms.main",
}


@pytest.fixture(scope="session")
def grip_reference(tmp_path_factory) -> Path:
    """1,200 lockstep ticks of the grip: the behavior reaches the SMS and the arm moves (335 ms on)."""
    return reference("grip", 1200, 0, tmp_path_factory.mktemp("reference"))


def conformance(module: str, recording: Path, out: Path, *command: str, pacing: str = "both",
                secure: Path | None = None):
    """`lida conformance` as a user runs it (in the secure profile, certificates in `secure`); the finished process."""
    args = [LIDA, "conformance", module, "--recording", str(recording), "--pacing", pacing, "--out", str(out),
            *(["--secure", str(secure)] if secure is not None else []), "--", *command]
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=300)
