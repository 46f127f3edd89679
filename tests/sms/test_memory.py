"""Sensory Motor Memory: templates persisted in SQLite (WAL), surviving restarts and a kill."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from services.sms.core import NETWORKS, SmsCore
from services.sms.memory import SensoryMotorMemory
from tests.support.declared import declared

ROOT = Path(__file__).resolve().parents[2]


def test_templates_are_versioned_and_kept(tmp_path):
    store = SensoryMotorMemory(tmp_path / "a" / "b" / "sms.sqlite")  # directories are created
    assert store.put_template("grip", "one", "f.toml") == 1
    assert store.put_template("grip", "one", "f.toml") == 1  # same text: same version
    assert store.put_template("grip", "two", "f.toml") == 2
    store.close()
    again = SensoryMotorMemory(tmp_path / "a" / "b" / "sms.sqlite")
    assert again.template("grip") == ("two", "f.toml", 2)
    assert again.db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert again.check() == "ok"
    assert SensoryMotorMemory(":memory:").templates() == {}


WRITER = textwrap.dedent(
    """
    import sys
    from services.sms.memory import SensoryMotorMemory
    store = SensoryMotorMemory(sys.argv[1])
    text = open(sys.argv[2]).read()
    i = 0
    while True:
        store.put_template(f"t{i}", text + f"# copy {i}\\n", "writer")
        print(i, flush=True)
        i += 1
    """
)


def test_the_store_survives_a_kill_in_the_middle_of_writing(tmp_path):
    path = tmp_path / "sms.sqlite"
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(path), str(NETWORKS / "grip.toml")],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        last = -1
        while last < 40:
            line = proc.stdout.readline()
            assert line, "the writer died"
            last = int(line)
        os.kill(proc.pid, signal.SIGKILL)  # mid-way: it is writing the next templates
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    store = SensoryMotorMemory(path)
    assert store.check() == "ok"
    templates = store.templates()
    text = (NETWORKS / "grip.toml").read_text()
    for i in range(last + 1):  # everything it reported committed is there, whole
        assert templates[f"t{i}"][0] == text + f"# copy {i}\n"
    # and it is still a working store
    store.put_template("after", "x", "test")
    assert store.template("after") == ("x", "test", 1)
    assert sqlite3.connect(path).execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def test_the_core_keeps_its_memory_in_the_store_directory_it_is_given(tmp_path):
    core = SmsCore(declared("sms"), seed=0, store_dir=tmp_path / "a1")
    core.stop()
    store = SensoryMotorMemory(tmp_path / "a1" / "sms.sqlite")  # params.memory, in the given directory
    text = (NETWORKS / "grip.toml").read_text()
    assert store.template("grip")[0] == text
    # a template stored in Sensory Motor Memory (learned or given later) is used after a restart
    store.put_template("grip2", text.replace('name = "grip"', 'name = "grip2"', 1), "test")
    store.close()
    again = SmsCore(declared("sms", memory="smm.sqlite"), seed=0, store_dir=tmp_path / "a1")
    assert set(again.networks) == {"grip"} and (tmp_path / "a1" / "smm.sqlite").is_file()  # another file
    again.stop()
    again = SmsCore(declared("sms"), seed=0, store_dir=tmp_path / "a1")
    assert set(again.networks) == {"grip", "grip2"}
    again.stop()


def test_without_a_store_directory_the_memory_is_in_the_process(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("LIDA_AGENT", "b7")  # the core reads no settings
    core = SmsCore(declared("sms"), seed=0)
    assert core.memory.path == ":memory:" and set(core.networks) == {"grip"}
    core.stop()
    assert list(tmp_path.iterdir()) == []
    for bad in ("", "..", "var/sms.sqlite", "/tmp/sms.sqlite"):
        with pytest.raises(ValueError, match="memory: expected a plain file name"):
            declared("sms", memory=bad)
