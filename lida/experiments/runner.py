"""Run the whole mind (honcho, real processes over Zenoh) on one condition of an experiment.

A condition is a scenario variant: a small declaration that extends a shipped scenario and
says what differs (the world, the object, the SMS's processes). It is written into the
output folder next to its recording and log, so every figure can be traced to its run.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from lida.launch import LIDA, mind_env
from lida.recordings.reader import finished
from services.runtime.paths import ROOT
from services.runtime.settings import Settings

from . import progress as progress_module
from .progress import Progress

ATTEMPTS = 2  # runs of a condition whose recording the recorder could not finish in time


@dataclass(frozen=True)
class Condition:
    """One run of the mind: its name, what it changes in the base scenario, how long, which seed."""

    name: str
    overlay: dict[str, Any] = field(default_factory=dict)
    ticks: int = 4000
    seed: int = 0
    base: str = "grip"
    pacing: str = "lockstep"
    rate: float = 1.0  # realtime pacing: simulated seconds per wall second (LIDA_RATE)


@dataclass
class Run:
    """A finished run."""

    condition: Condition
    recording: Path
    seconds: float
    returncode: int


class RunFailed(RuntimeError):
    """The mind did not finish a condition; the message names its log."""


def variant_text(condition: Condition) -> str:
    """The condition's declaration (extends its base scenario), as written next to its recording."""
    how = f"{condition.pacing} pacing" + (f" at LIDA_RATE {condition.rate:g}" if condition.pacing == "realtime" else "")
    description = f"experiment condition {condition.name}: {how}, {condition.ticks} ticks, seed {condition.seed}"
    declaration = {"agent": {"extends": condition.base, "description": description}}
    declaration.update(condition.overlay)
    return tomli_w.dumps(declaration)


def write_variant(condition: Condition, folder: Path) -> Path:
    """The condition's declaration file."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{condition.name}.toml"
    path.write_text(variant_text(condition))
    return path


def run_condition(condition: Condition, out: Path, port: int) -> Run:
    """Run the mind on one condition to its last tick; raises RunFailed with the log's path."""
    scenario = write_variant(condition, out / "scenarios")
    recording = out / "recordings" / f"{condition.name}.mcap"
    log = out / "logs" / f"{condition.name}.log"
    for folder in (recording.parent, log.parent):
        folder.mkdir(parents=True, exist_ok=True)
    settings = Settings(
        scenario=str(scenario),
        pacing=condition.pacing,
        rate=condition.rate,
        ticks=condition.ticks,
        seed=condition.seed,
        recording=str(recording),
        store=str(out / "stores" / condition.name),  # conditions never share long-term memory
        zenoh_port=port,
        agent="experiment",
        log_level="WARNING",
        zenoh_config=os.environ.get("ZENOH_CONFIG", ""),  # a user's own Zenoh config still applies
    )
    env = mind_env(settings)
    lida = LIDA
    start = time.monotonic()
    for attempt in range(1, ATTEMPTS + 1):
        with open(log, "ab" if attempt > 1 else "wb") as out_log:
            proc = _run_mind([str(lida), "run"], env, out_log)
        if proc.returncode != 0 or not recording.is_file():
            raise RunFailed(f"condition {condition.name} failed (exit {proc.returncode}); see {log}")
        if finished(recording):
            _ran_to_the_end(recording).write_text(variant_text(condition))
            return Run(condition, recording, time.monotonic() - start, proc.returncode)
        # honcho kills a process 5 s after SIGTERM: on a loaded machine the recorder may not have written
        # its backlog by then. The run is seeded (and in lockstep deterministic), so it is run again.
        if not progress_module.QUIET:
            print(f"(the recorder did not finish {recording.name}: running it again)", flush=True)
    raise RunFailed(f"condition {condition.name}: the recording was left unfinished {ATTEMPTS} times; see {log}")


def run_all(
    conditions: Iterable[Condition], out: Path, port: int = 7600, jobs: int = 1, resume: bool = False
) -> list[Run]:
    """Run conditions as tasks on Dask (`lida.experiments.cluster`: a LocalCluster of `jobs` workers here, or
    the scheduler of ``--cluster``), printing progress; the runs in the conditions' order.

    `resume`: a condition whose recording an earlier call finished is not run again (an interrupted
    experiment goes on where it stopped).
    """
    from .cluster import run_conditions, runs_folder

    conditions = list(conditions)
    folder = runs_folder(out)
    finished_before = _finished_runs(conditions, folder) if resume else [None] * len(conditions)
    done = {c.name: r for c, r in zip(conditions, finished_before, strict=True) if r}
    if done and not progress_module.QUIET:
        print(f"{len(done)} of {len(conditions)} conditions already run in {folder}: not run again", flush=True)
    todo = [c for c in conditions if c.name not in done]
    if todo:
        ran = {r.condition.name: r for r in run_conditions(todo, out, port, jobs, Progress(len(todo)))}
        done.update(ran)
    return [done[c.name] for c in conditions]


#: The minds running now, each in a process group of its own (so that one stopped stops whole).
_MINDS: set[subprocess.Popen] = set()
_MINDS_LOCK = threading.Lock()
_STOPPING = threading.Event()  # set by stop_minds: no new mind starts


def _run_mind(args: list[str], env: dict[str, str], log: Any) -> subprocess.CompletedProcess:
    """`lida run` to its end, in its own process group: `stop_minds` can stop it and everything it started."""
    with _MINDS_LOCK:
        if _STOPPING.is_set():
            raise RunFailed("the experiment is stopping: no new mind starts")
        proc = subprocess.Popen(args, env=env, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        _MINDS.add(proc)
    try:
        return subprocess.CompletedProcess(args, proc.wait())
    finally:
        with _MINDS_LOCK:
            _MINDS.discard(proc)


def stop_minds(grace: float = 15.0) -> None:
    """Stop every running mind: SIGTERM to its process group, SIGKILL after `grace` seconds.

    An experiment stopped by a signal calls it, so that no honcho or module outlives it (they would go on
    running with no one to read their results).
    """
    with _MINDS_LOCK:
        _STOPPING.set()
        minds = list(_MINDS)
    for proc in minds:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
    deadline = time.monotonic() + grace
    for proc in minds:
        try:
            proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)


def _ran_to_the_end(recording: Path) -> Path:
    """The file that says a run went to its last tick: written only then, with the declaration it ran."""
    return recording.with_suffix(".done")


def _finished_runs(conditions: list[Condition], out: Path) -> list[Run | None]:
    """For each condition, its run if it went to its last tick, of the same declaration (else None).

    A condition declared differently now (another number of trials, say) is run again; so is one whose
    run was stopped short, even though its recorder closed the recording cleanly on the way out.
    """
    runs: list[Run | None] = []
    for condition in conditions:
        recording = out / "recordings" / f"{condition.name}.mcap"
        done = _ran_to_the_end(recording)
        same = done.is_file() and done.read_text() == variant_text(condition)
        runs.append(Run(condition, recording, 0.0, 0) if same and recording.is_file() and finished(recording) else None)
    return runs


PORTS_PER_JOB = 20  # a mind's processes take a few ports from its base (LIDA_ZENOH_PORT)


def recorded(conditions: list[Condition], out: Path) -> list[Run]:
    """The runs of an earlier call, from their recordings (to draw the figures again)."""
    from .cluster import runs_folder

    runs = []
    for condition in conditions:
        recording = runs_folder(out) / "recordings" / f"{condition.name}.mcap"
        if not recording.is_file():
            raise FileNotFoundError(f"{recording}: no recording of condition {condition.name}; run without --replot")
        runs.append(Run(condition, recording, 0.0, 0))
    return runs


def runs_for(
    conditions: list[Condition], out: Path, port: int, replot: bool, jobs: int = 1, resume: bool = True
) -> list[Run]:
    """The experiment's runs: run now (into `out`), or with replot those an earlier call recorded there.

    An interrupted experiment resumes by default: a condition whose run went to its last tick, declared
    the same, is not run again (``lida experiment --fresh`` runs every one).
    """
    out.mkdir(parents=True, exist_ok=True)
    return recorded(conditions, out) if replot else run_all(conditions, out, port, jobs, resume)
