"""An experiment's conditions as tasks on Dask (lida/experiments/cluster.py), with real minds.

Four short grips on a LocalCluster of two workers: each recording holds one mind only. A condition
that cannot run is named at the end, after the others ran, and is the only one run again. Then
docs/cluster.md's recipe of a scheduler and two workers, one of them killed under a running mind:
the quick grip experiment gives the table a LocalCluster gives here.

Recipes run:
    .venv/bin/dask scheduler --port 8786
    .venv/bin/dask worker tcp://SCHEDULER:8786 --nthreads 1
    .venv/bin/lida experiment grip --quick --cluster tcp://SCHEDULER:8786
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest

from lida.experiments import cluster, progress, runner
from lida.experiments.runner import Condition, RunFailed
from lida.recordings.reader import finished, read
from tests.support.procs import ROOT, free_port_base

pytestmark = pytest.mark.e2e

TICKS = 1200
DASK = str(Path(sys.executable).with_name("dask"))


def _one_mind(recording: Path) -> None:
    """Every key's seqs 0, 1, 2... once each, from the key's own module: no second mind was heard."""
    seqs: dict[str, list[int]] = defaultdict(list)
    for rec in read(recording):
        module = rec.topic.split("/")[2]
        assert rec.message.src == module, (recording.name, rec.topic, rec.message.src)
        seqs[rec.topic].append(rec.message.seq)
    assert seqs, recording
    for topic, got in seqs.items():
        assert sorted(got) == list(range(len(got))), (recording.name, topic)


@pytest.fixture
def quiet(monkeypatch):
    monkeypatch.setattr(progress, "QUIET", True)
    monkeypatch.setattr(cluster, "SCHEDULING", cluster.Scheduling())


def test_four_minds_on_two_workers_never_hear_each_other(tmp_path, quiet):
    conditions = [Condition(f"grip{k}", ticks=TICKS, seed=k) for k in range(4)]
    runs = runner.run_all(conditions, tmp_path, port=free_port_base(2 * runner.PORTS_PER_JOB), jobs=2)
    assert [r.condition.name for r in runs] == [c.name for c in conditions]
    for run in runs:
        assert finished(run.recording)
        _one_mind(run.recording)
    assert not (tmp_path / "attempts").exists()


def test_a_condition_that_fails_twice_is_named_and_the_others_are_run(tmp_path, quiet):
    broken = Condition("broken", overlay={"sms": {"no_such_parameter": 1}}, ticks=TICKS)
    conditions = [Condition("grip0", ticks=TICKS), broken]
    with pytest.raises(RunFailed, match=r"1 of 2 conditions failed twice: broken") as failure:
        runner.run_all(conditions, tmp_path, port=free_port_base(2 * runner.PORTS_PER_JOB), jobs=2)
    assert "no_such_parameter" in str(failure.value)  # the end of its log, in the message
    assert "no_such_parameter" in (tmp_path / "logs" / "broken.log").read_text()
    assert finished(tmp_path / "recordings" / "grip0.mcap")
    assert not (tmp_path / "recordings" / "broken.mcap").exists()
    assert not (tmp_path / "attempts").exists()  # failed attempts leave only their log
    # What finished is kept: run again, only the broken condition is tried (and named again).
    done = (tmp_path / "recordings" / "grip0.mcap").stat().st_mtime_ns
    with pytest.raises(RunFailed, match=r"1 of 1 conditions failed twice: broken"):
        runner.run_all(conditions, tmp_path, port=free_port_base(2 * runner.PORTS_PER_JOB), jobs=2, resume=True)
    assert (tmp_path / "recordings" / "grip0.mcap").stat().st_mtime_ns == done


def test_with_a_store_the_runs_stay_there_and_are_found_again(tmp_path, monkeypatch, quiet):
    monkeypatch.setattr(cluster, "SCHEDULING", cluster.Scheduling(store=tmp_path / "store"))
    out = tmp_path / "out"
    [run] = runner.run_all([Condition("grip0", ticks=TICKS)], out, port=free_port_base(runner.PORTS_PER_JOB))
    assert run.recording == tmp_path / "store" / out.resolve().relative_to("/") / "recordings" / "grip0.mcap"
    assert finished(run.recording) and not (out / "recordings").exists()
    assert runner.recorded([run.condition], out)[0].recording == run.recording  # --replot reads them there
    assert runner.run_all([run.condition], out, resume=True)[0].recording == run.recording  # and resuming


def _start(args: list[str], log: Path, **env: str) -> subprocess.Popen:
    return subprocess.Popen(
        args,
        cwd=ROOT,
        stdout=log.open("wb"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
        env={**os.environ, **env},
    )


def _wait_for_workers(address: str, count: int) -> None:
    from distributed import Client

    with Client(address, timeout=60) as c:
        c.wait_for_workers(count, timeout=60)


def _experiment(out: Path, *extra: str) -> dict:
    lida = str(Path(sys.executable).with_name("lida"))
    proc = subprocess.run(
        [lida, "experiment", "grip", "--quick", "--out", str(out), "--quiet", *extra],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads((out / "summary.json").read_text())


def test_the_recipe_on_a_scheduler_gives_the_local_table_though_a_worker_dies(tmp_path):
    """docs/cluster.md's recipe as written but for the port: a scheduler, two workers, the quick grip experiment.

    One worker is killed (with its nanny) under a running mind: its condition runs again on the other,
    once; the table is the one a LocalCluster here gives. The workers share no folder with the client
    (no --store): they send their files back.
    """
    port = free_port_base(1)
    address = f"tcp://127.0.0.1:{port}"
    scheduler = _start([DASK, "scheduler", "--port", str(port)], tmp_path / "scheduler.log")
    scratch = [tmp_path / f"worker{k}" for k in range(2)]
    workers = [
        _start(
            [DASK, "worker", address, "--nthreads", "1"],
            tmp_path / f"worker{k}.log",
            DASK_TEMPORARY_DIRECTORY=str(scratch[k]),
        )
        for k in range(2)
    ]
    try:
        _wait_for_workers(address, 2)
        killer = _kill_one_worker_under_a_mind(workers, scratch)
        remote = _experiment(tmp_path / "remote", "--cluster", address)
        assert killer() is not None, "no worker was killed under a running mind"
    finally:
        for proc in [*workers, scheduler]:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
    recordings = sorted((tmp_path / "remote" / "recordings").glob("*.mcap"))
    assert len(recordings) == 14 and all(finished(p) for p in recordings)
    for path in recordings:
        _one_mind(path)
    here = _experiment(tmp_path / "here", "--port", str(free_port_base(runner.PORTS_PER_JOB)))
    assert remote == here


def _kill_one_worker_under_a_mind(workers: list[subprocess.Popen], scratch: list[Path]):
    """A thread that SIGKILLs the first worker whose scratch folder holds a running mind; returns a getter."""
    import threading

    killed: list[int] = []

    def watch() -> None:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and not killed:
            for k, worker in enumerate(workers):
                if list(scratch[k].rglob("attempts/*/recordings/*.mcap")) and worker.poll() is None:
                    time.sleep(1.0)  # the mind under way
                    os.killpg(worker.pid, signal.SIGKILL)
                    killed.append(k)
                    return
            time.sleep(0.2)

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    return lambda: (thread.join(timeout=1), killed[0] if killed else None)[1]
