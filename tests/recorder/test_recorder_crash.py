"""A writer killed with SIGKILL leaves a file whose complete chunks can still be read (and recovered)."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from lida.recordings.export import recover, to_json_mcap
from lida.recordings.inspect import summary
from lida.recordings.reader import TruncatedRecording, metadata, read
from services.runtime.paths import ROOT

WRITER = textwrap.dedent(
    """
    import sys, time
    from recorder.writer import RecordingWriter
    from services.runtime.envelope import Message, encode

    writer = RecordingWriter(sys.argv[1], {"lida.run": {"agent": "crash"}}, chunk_size=4096)
    seq, reported = 0, 0
    while True:
        body = {"rate": 1.0}
        writer.write("lida/crash/sim/clock", encode(Message("clock", 1, "sim", seq, seq, body)), time.time_ns())
        seq += 1
        if writer.flushed_messages != reported:
            reported = writer.flushed_messages
            print(reported, flush=True)
    """
)


def _kill_mid_run(path: Path, at_least: int) -> int:
    """Start the writer, SIGKILL it once `at_least` messages are known flushed; the last count it reported."""
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    flushed = 0
    deadline = time.monotonic() + 20
    try:
        while flushed < at_least and time.monotonic() < deadline:
            line = proc.stdout.readline()
            assert line, "writer exited early"
            flushed = int(line)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    assert flushed >= at_least
    return flushed


@pytest.fixture(scope="module")
def killed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    """One recording cut short by SIGKILL, and how many messages the writer had flushed."""
    path = tmp_path_factory.mktemp("crash") / "killed.mcap"
    return path, _kill_mid_run(path, at_least=2000)


def test_sigkill_leaves_readable_chunks(killed: tuple[Path, int]) -> None:
    path, flushed = killed
    with pytest.raises(TruncatedRecording):
        list(read(path))
    seqs = [r.message.seq for r in read(path, tolerate_truncation=True)]
    assert len(seqs) >= flushed
    assert seqs == list(range(len(seqs)))
    assert metadata(path)["lida.run"] == {"agent": "crash"}
    report = summary(path)
    assert not report["finished"] and not report["complete"]
    assert report["totals"]["messages"] == len(seqs)


def test_a_killed_recording_can_be_mended_in_python(killed: tuple[Path, int], tmp_path: Path) -> None:
    path, flushed = killed
    mended = tmp_path / "mended.json.mcap"
    to_json_mcap(path, mended, tolerate_truncation=True)
    assert len(list(read(mended))) >= flushed


def test_lida_recover_mends_a_killed_recording_keeping_msgpack(killed: tuple[Path, int], tmp_path: Path) -> None:
    path, flushed = killed
    mended = tmp_path / "mended.mcap"
    recover(path, mended)
    messages = list(read(mended))  # no tolerance needed: a finished file
    assert len(messages) >= flushed
    assert [m.message for m in messages] == [r.message for r in read(path, tolerate_truncation=True)]


@pytest.mark.skipif(shutil.which("mcap") is None, reason="the mcap CLI is not on PATH")
def test_mcap_recover_mends_a_killed_recording(killed: tuple[Path, int], tmp_path: Path) -> None:
    path, flushed = killed
    mended = tmp_path / "mended.mcap"
    subprocess.run(["mcap", "recover", str(path), "-o", str(mended)], check=True, capture_output=True, timeout=60)
    assert len(list(read(mended))) >= flushed
