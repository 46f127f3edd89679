"""Runs of the whole mind as real processes, started the way users start it (honcho)."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from lida.recordings.reader import read
from services.runtime.envelope import Message
from tests.support.procs import ROOT, free_port_base, mind_env

E2E_TICKS = 1500


@dataclass
class MindRun:
    """One finished run: its recording, its messages and what honcho printed."""

    recording: Path
    returncode: int
    output: str

    def messages(self) -> list[Message]:
        return [r.message for r in read(self.recording)]


def run_mind(folder: Path, ticks: int = E2E_TICKS, seed: int = 0, pacing: str = "lockstep", **extra: str) -> MindRun:
    """`lida run` (honcho start) with its own ports and recording, to the end tick."""
    folder.mkdir(parents=True, exist_ok=True)
    recording = folder / "run.mcap"
    env = mind_env(
        free_port_base(9),
        LIDA_PACING=pacing,
        LIDA_TICKS=str(ticks),
        LIDA_SEED=str(seed),
        LIDA_RECORDING=str(recording),
        **extra,
    )
    lida = Path(sys.executable).with_name("lida")
    proc = subprocess.run([str(lida), "run"], env=env, cwd=ROOT, capture_output=True, text=True, timeout=400)
    (folder / "honcho.log").write_text(proc.stdout + proc.stderr)
    return MindRun(recording, proc.returncode, proc.stdout + proc.stderr)


@pytest.fixture(scope="session")
def lockstep_runs(tmp_path_factory) -> tuple[MindRun, MindRun]:
    """Two lockstep runs of the grip mind with the same seed and ticks."""
    base = tmp_path_factory.mktemp("mind")
    return run_mind(base / "a"), run_mind(base / "b")


def lida_experiment(name: str, out: Path, *extra: str, ports: int = 12, timeout: int = 900) -> dict:
    """`lida experiment <name> --quick --out <out> ...` on its own ports; its summary.json (asserts it succeeded)."""
    lida = str(Path(sys.executable).with_name("lida"))
    args = [lida, "experiment", name, "--quick", "--out", str(out), *extra]
    if "--replot" not in extra:
        args += ["--port", str(free_port_base(ports))]
    done = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return json.loads((out / "summary.json").read_text())
