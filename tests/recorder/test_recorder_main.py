"""The recorder as a real process: it says it is alive only once subscribed, and finishes on SIGTERM."""

from __future__ import annotations

import json
import logging
import os
import secrets
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh

from lida.recordings.reader import metadata, read
from recorder.main import pin_cpus
from services.runtime import declarations
from services.runtime.envelope import Message, encode
from services.runtime.paths import ROOT, WIRING
from services.runtime.settings import Settings, from_env
from services.runtime.wiring import wiring
from services.runtime.zenoh_session import open_session
from tests.support.envelopes import free_port, message


def _names() -> list[str]:
    """The mesh as the recorder sees it (the default mind, then the recorder)."""
    return wiring().names + ["recorder"]


def _settings(tmp_path: Path) -> tuple[Settings, dict[str, str]]:
    """A run of its own: a fresh agent name, and a port base whose recorder port is free."""
    place = _names().index("recorder")
    base = 0
    while base < 1024:
        base = free_port() - place
    env = {k: v for k, v in os.environ.items() if not k.startswith("LIDA_") and k != "ZENOH_CONFIG"}
    env.update(
        LIDA_AGENT=f"rec{secrets.token_hex(4)}",
        LIDA_RECORDING=str(tmp_path / "new" / "folder" / "run.mcap"),
        LIDA_ZENOH_PORT=str(base),
        LIDA_SEED="7",
        PYTHONUNBUFFERED="1",
    )
    return from_env(env), env


def _wait_alive(session: zenoh.Session, key: str, timeout: float) -> bool:
    """Poll the liveliness token, as the modules do before they start."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for reply in session.liveliness().get(key, timeout=0.5):
            if reply.ok is not None:
                return True
        time.sleep(0.05)
    return False


def _run(
    tmp_path: Path, settings: Settings, env: dict[str, str], send: list[tuple[str, bytes]], stop: signal.Signals
) -> tuple[int, float, str]:
    """Start `python -m recorder.main`, publish `send` once it is alive, stop it: (exit code, seconds, log)."""
    log_path = tmp_path / "recorder.log"
    with open(log_path, "wb") as log:
        proc = subprocess.Popen([sys.executable, "-m", "recorder.main"], cwd=ROOT, env=env, stderr=log)
    session = open_session(settings, "test", _names())
    try:
        assert _wait_alive(session, f"{settings.prefix}/alive/recorder", timeout=30), log_path.read_text()
        for key, data in send:
            session.put(key, data)
        time.sleep(0.05)
        started = time.monotonic()
        proc.send_signal(stop)
        code = proc.wait(timeout=10)
        seconds = time.monotonic() - started
    finally:
        session.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return code, seconds, log_path.read_text()


def _plan(prefix: str) -> list[tuple[str, Message]]:
    sent = [(f"{prefix}/sim/clock", message("clock", seq, seq)) for seq in range(5)]
    sent += [(f"{prefix}/sim/health", message("health", seq, 10 * seq)) for seq in range(2)]
    sent += [(f"{prefix}/perception/watermark", message("watermark", 0, 7, src="perception"))]
    return sent


@pytest.mark.e2e
def test_recorder_process_records_what_was_sent_and_finishes_on_sigterm(tmp_path: Path) -> None:
    settings, env = _settings(tmp_path)
    sent = _plan(settings.prefix)
    code, seconds, log = _run(tmp_path, settings, env, [(k, encode(m)) for k, m in sent], signal.SIGTERM)
    assert code == 0, log
    assert seconds < 5, log
    path = settings.recording_path()
    got = [(r.topic, r.message) for r in read(path)]
    for key in {k for k, _ in sent}:
        assert [m for k, m in got if k == key] == [m for k, m in sent if k == key]
    assert len(got) == len(sent)
    meta = metadata(path)
    run = meta["lida.run"]
    assert (run["agent"], run["seed"], run["scenario"], run["pacing"]) == (
        settings.agent,
        "7",
        settings.scenario,
        settings.pacing,
    )
    files = meta["lida.files"]
    assert (files["mind"], files["scenario"]) == (WIRING.read_text(), settings.scenario_file().read_text())
    assert json.loads(files["declaration"]) == declarations.read(settings.scenario_file())
    assert (run["mind_file"], run["scenario_file"]) == ("mind.toml", f"scenarios/{settings.scenario}.toml")
    assert meta["lida.gaps"]["total"] == "0" and meta["lida.gaps"]["complete"] == "true"
    assert meta["lida.counts"]["messages"] == str(len(sent))
    assert str(path) in log
    assert f"recorded {len(sent)} messages on 3 channels" in log


@pytest.mark.e2e
def test_recorder_process_counts_junk_and_stops_on_sigint(tmp_path: Path) -> None:
    settings, env = _settings(tmp_path)
    clock = f"{settings.prefix}/sim/clock"
    send = [(clock, encode(message("clock", 0, 0))), (clock, b"junk"), (clock, encode(message("clock", 2, 2)))]
    code, _, log = _run(tmp_path, settings, env, send, signal.SIGINT)
    assert code == 0, log
    path = settings.recording_path()
    assert [r.message.seq for r in read(path)] == [0, 2]
    meta = metadata(path)
    assert meta["lida.counts"][f"{clock}.undecodable"] == "1"
    assert meta["lida.gaps"] == {clock: "1", "total": "1", "complete": "false"}


def test_pinning_skips_cpus_that_do_not_exist(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    pinned: list[list[int]] = []
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setattr(os, "sched_setaffinity", lambda pid, cpus: pinned.append(list(cpus)))
    with caplog.at_level(logging.WARNING, logger="recorder"):
        pin_cpus((1, 5, 9))
    assert pinned == [[1]]
    assert "[5, 9]" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="recorder"):
        pin_cpus((7,))
    assert pinned == [[1]]
    assert "not pinned" in caplog.text
