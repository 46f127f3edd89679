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


#: Writes the SMS's two kinds of trial as the lift (a memory of errors) and the push (a reward update and
#: its error, atomically) do, numbering each after its commit; round r's errors come from Random(r).
TRIALS = textwrap.dedent(
    """
    import random, sys
    from services.sms.memory import SensoryMotorMemory
    store = SensoryMotorMemory(sys.argv[1])
    kind, rng = sys.argv[2], random.Random(int(sys.argv[3]))
    i = len(store.rewards("push", "pusher"))
    while True:
        error = rng.uniform(-1.0, 1.0)
        if kind == "lift":
            store.remember_error("lift", error)
        else:
            store.learn("push", "pusher", f"s{i}", "forward", float(i), error)
        print(i, flush=True)
        i += 1
    """
)


@pytest.mark.parametrize("kind", ["lift", "push"])
def test_every_committed_trial_survives_twenty_kills_at_random_points(tmp_path, kind):
    """SIGKILLed 20 times at random points while it writes, the one store opens each time whole: every
    trial it reported committed is there, and at most the one in flight besides."""
    import random

    from services.sms.memory import ErrorMemory, errors_name

    path, rng = tmp_path / "sms.sqlite", random.Random(7)
    expected, rows = ErrorMemory(), 0  # what the store must hold: the errors' memory, the rewards' rows
    name = "lift" if kind == "lift" else errors_name("push", "pusher")
    for round_ in range(20):
        proc = subprocess.Popen([sys.executable, "-c", TRIALS, str(path), kind, str(round_)], cwd=ROOT,
                                stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
        # The writer runs on while this reads: the kill lands at an unknown point of its writes, and what it had
        # said before dying is read after.
        reported, target = -1, rng.randint(1, 40)
        try:
            while reported - rows + 1 < target:
                line = proc.stdout.readline()
                assert line, "the writer died"
                reported = int(line)
            os.kill(proc.pid, signal.SIGKILL)  # at once, or a moment later: mid-transaction or between two
            proc.wait(10)
            reported = max([reported, *(int(line) for line in proc.stdout if line.strip())])  # all it said
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
        store = SensoryMotorMemory(path)
        assert store.check() == "ok"
        errors = random.Random(round_)
        done = reported - rows + 1  # trials reported committed this round
        candidates = []
        memory = expected
        for n in range(done + 1):  # the memory after `done` trials, or after one more in flight
            memory = memory.after(errors.uniform(-1.0, 1.0))
            if n >= done - 1:
                candidates.append(memory)
        assert store.errors(name) in candidates, (round_, store.errors(name), candidates)
        expected = store.errors(name)
        if kind == "push":
            rewards = store.rewards("push", "pusher")
            assert all(rewards[(f"s{i}", "forward")] == float(i) for i in range(reported + 1))
            assert len(rewards) in (reported + 1, reported + 2)
            rows = len(rewards)  # the next round numbers its trials on from here
        store.close()


#: The SMS in its scenario (the whole mind in one process, its memory in a store on disk), saying after
#: every 20 ticks what the store holds committed: errors remembered (their n summed) and rewards learned.
SCENARIO = textwrap.dedent(
    """
    import sqlite3, sys
    from pathlib import Path
    from services.runtime.core import module_seed
    from services.runtime.declarations import build, read
    from services.runtime.inprocess import InProcessMind
    from services.runtime.settings import from_env
    from services.runtime.wiring import wiring
    from services.sms.core import SmsCore
    settings = from_env({"LIDA_SCENARIO": sys.argv[1]})
    declaration, store = read(settings.scenario_file()), Path(sys.argv[2])
    mind = InProcessMind.build(wiring(), declaration, seed=int(sys.argv[3]))
    mind.cores["sms"] = SmsCore(build(SmsCore.Params, declaration.get("sms", {}), Path(sys.argv[1]), "sms"),
                                module_seed(int(sys.argv[3]), "sms"), store_dir=store)
    mind.__post_init__()
    watch = sqlite3.connect(store / mind.cores["sms"].params.memory)
    def committed(tick):
        if tick % 20 == 0:
            errors = watch.execute("SELECT COALESCE(SUM(n), 0) FROM errors").fetchone()[0]
            rewards = watch.execute("SELECT COUNT(*) FROM rewards").fetchone()[0]
            print(tick, errors, rewards, flush=True)
    mind.run(10**7, on_tick=committed)
    """
)


@pytest.mark.parametrize("scenario", ["lift", "push"])
def test_the_sms_killed_twenty_times_in_its_scenario_keeps_every_committed_trial(tmp_path, scenario):
    """The SMS of the lift (its memory of errors) and of the push (its rewards), SIGKILLed at 20 random
    points of its scenario, each time again on the same store: the store opens whole every time, holding
    at least what it had committed when last it said, and the next run goes on from there."""
    import random

    from services.sms.memory import SensoryMotorMemory

    rng = random.Random(11)
    store = tmp_path / "store"
    floor = (0, 0)  # what the store must hold at least: errors remembered, rewards learned
    grew = False
    for round_ in range(20):
        proc = subprocess.Popen([sys.executable, "-c", SCENARIO, scenario, str(store), str(round_)], cwd=ROOT,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env={**os.environ, "PYTHONPATH": str(ROOT)})
        said, target = floor, rng.randint(5, 60)  # reports (every 20 ticks) before the kill
        try:
            for _ in range(target):
                line = proc.stdout.readline()
                assert line, f"the mind died: {proc.stderr.read()[-2000:]}"
                said = tuple(int(v) for v in line.split()[1:])
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(10)
            for line in proc.stdout:  # what it said before the kill landed (a line cut short by it aside)
                if len(line.split()) == 3 and line.endswith("\n"):
                    said = tuple(int(v) for v in line.split()[1:])
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
        assert said[0] >= floor[0] and said[1] >= floor[1], (round_, said, floor)  # it went on from the store
        memory = next(store.glob("*.sqlite"))
        kept = SensoryMotorMemory(memory)
        assert kept.check() == "ok"
        errors = kept.db.execute("SELECT COALESCE(SUM(n), 0) FROM errors").fetchone()[0]
        rewards = kept.db.execute("SELECT COUNT(*) FROM rewards").fetchone()[0]
        kept.close()
        assert errors >= said[0] and rewards >= said[1], (round_, (errors, rewards), said)
        grew = grew or (errors, rewards) > floor
        floor = (errors, rewards)
    assert grew, f"the {scenario} SMS never wrote its memory: nothing was tested"
