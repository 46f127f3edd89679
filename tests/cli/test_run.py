"""`lida run`: another Procfile, and a clear refusal (not a traceback) when the mesh's ports are taken."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

from tests.support.procs import ROOT, free_port_base, mind_env

LIDA = str(Path(sys.executable).with_name("lida"))


def lida_run(*args: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([LIDA, "run", *args], env=mind_env(free_port_base(9), **env), cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def test_a_taken_port_is_named_with_its_process_and_what_to_do():
    base = free_port_base(9)
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", base + 2))  # perception's place in the mesh
        holder.listen()
        done = subprocess.run([LIDA, "run"], env=mind_env(base, LIDA_TICKS="100"), cwd=ROOT,
                              capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert f"perception: port {base + 2} is in use" in done.stderr
    assert "LIDA_ZENOH_PORT" in done.stderr
    assert "Traceback" not in done.stderr


def test_a_missing_procfile_or_process_is_refused():
    missing = lida_run("--procfile", "no/such/Procfile")
    assert missing.returncode == 2 and "no such Procfile" in missing.stderr
    unknown = lida_run("nosuch")
    assert unknown.returncode == 2 and "no process 'nosuch'" in unknown.stderr


def test_another_procfile_must_run_the_same_processes(tmp_path):
    partial = tmp_path / "Procfile.partial"
    lines = [line for line in (ROOT / "Procfile").read_text().splitlines() if not line.startswith("sms:")]
    partial.write_text("\n".join(lines) + "\n")
    done = lida_run("--procfile", str(partial))
    assert done.returncode == 2 and "no process 'sms', which mind.toml declares" in done.stderr


def test_another_procfile_runs_the_mind_from_the_checkout(tmp_path):
    """A Procfile kept elsewhere (here a copy in a temporary folder) starts the same mind."""
    copy = tmp_path / "Procfile.copy"
    copy.write_text((ROOT / "Procfile").read_text())
    recording = tmp_path / "run.mcap"
    done = lida_run("--procfile", str(copy), LIDA_PACING="lockstep", LIDA_TICKS="300", LIDA_RECORDING=str(recording))
    assert done.returncode == 0, done.stderr[-2000:]
    assert f"processes from {copy}" in done.stderr
    assert recording.stat().st_size > 0
