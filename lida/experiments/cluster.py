"""An experiment's conditions as tasks on Dask distributed: one scheduler for every experiment.

Each condition is one task: it starts one mind (``lida run``) on the worker that takes it, waits
for its end and returns its run. By default the tasks go to a ``LocalCluster`` in this process
(``--jobs`` workers, one mind each, each on its own block of ports from ``--port``); with
``--cluster ADDRESS`` they go to a running scheduler (``dask scheduler``, ``dask worker``, or
dask-jobqueue on a batch system), and each worker finds free ports of its own.

Isolation: a mind's processes listen on loopback ports of their own block and connect only to
those (multicast scouting is off), so two minds on one worker never hear each other.

Faults: Dask runs a task again elsewhere when its worker dies; a task is run at most twice when
its mind fails (``retries=1``). Each attempt writes into a folder of its own and moves its files
into place only at its end, so a mind left running by a killed worker cannot spoil the rerun's
files, and a condition is counted once. Conditions that failed twice are named at the end; the
others are all run first.

Where recordings go: into ``--out`` (a worker on this machine writes there directly), or, with
``--store PATH`` (a path every worker and the client can read), into that path's copy of the
output folder. A remote worker without ``--store`` sends its files back with its result and the
client writes them into ``--out``.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import threading
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from services.runtime.zenoh_session import free_port_base

from . import progress as progress_module
from . import runner
from .progress import Progress
from .runner import PORTS_PER_JOB, Condition, Run, RunFailed

RETRIES = 1  # a condition's mind is run at most twice


@dataclass
class Scheduling:
    """How `lida experiment` runs its conditions (set from the command line)."""

    address: str | None = None  # --cluster: a running scheduler; None: a LocalCluster here
    store: Path | None = None  # --store: a folder every worker and the client share


#: Set by ``lida experiment --cluster/--store``.
SCHEDULING = Scheduling()


@dataclass
class Outcome:
    """What a task returns: the run, where it ran, and its files if the client must write them."""

    run: Run
    worker: str  # the worker's address (tcp://host:port): where the condition ran
    files: dict[str, bytes] | None = None  # the run's files (path in --out -> bytes) from a worker sharing none


_PORTS_LOCK = threading.Lock()
_PORTS_TAKEN: set[int] = set()


def _port_for_task(first_port: int) -> int:
    """A LocalCluster worker's own block of ports (worker k: first_port + k x PORTS_PER_JOB); elsewhere free ones."""
    from distributed import get_worker

    name = get_worker().name
    if isinstance(name, int):
        return first_port + name * PORTS_PER_JOB
    with _PORTS_LOCK:  # two threads of one worker never get the same block
        for _ in range(50):
            base = free_port_base(PORTS_PER_JOB)
            if base not in _PORTS_TAKEN:
                _PORTS_TAKEN.add(base)
                return base
    raise RunFailed("no free block of ports on this worker")


def _moved(attempt: Path, dest: Path) -> None:
    """An attempt's files into their places in `dest` (recordings/, logs/, scenarios/, stores/)."""
    for path in sorted(attempt.rglob("*")):
        if path.is_file():
            target = dest / path.relative_to(attempt)
            target.parent.mkdir(parents=True, exist_ok=True)
            path.replace(target)
    _removed(attempt)


def _removed(attempt: Path) -> None:
    """An attempt's folder gone, and `attempts/` too once it is empty: nothing of a finished attempt stays."""
    shutil.rmtree(attempt, ignore_errors=True)
    with contextlib.suppress(OSError):
        attempt.parent.rmdir()


def run_task(condition: Condition, out: str, first_port: int, shared: bool) -> Outcome:
    """On a worker: run one condition's mind in an attempt folder of its own; its files into `out` if `shared`.

    Without `shared` the worker cannot write into the client's folder: the files come back in the Outcome.
    """
    dest = Path(out)
    scratch = dest if shared else Path(_worker_scratch())
    attempt = scratch / "attempts" / f"{condition.name}-{uuid.uuid4().hex[:8]}"
    port = _port_for_task(first_port)
    try:
        run = runner.run_condition(condition, attempt, port)  # looked up now: tests replace it
    except RunFailed as exc:
        log = attempt / "logs" / f"{condition.name}.log"
        tail = _tail(log)
        if shared and log.is_file():  # the log stays where the user looks for it
            (dest / "logs").mkdir(parents=True, exist_ok=True)
            log.replace(dest / "logs" / log.name)
        _removed(attempt)
        raise RunFailed(f"{exc} (on {_worker_address()}); its log ends:\n{tail}") from None
    finally:
        with _PORTS_LOCK:  # the mind has ended: its block may serve another task
            _PORTS_TAKEN.discard(port)
    mine = Run(condition, dest / run.recording.relative_to(attempt), run.seconds, run.returncode)
    files = None
    if shared:
        _moved(attempt, dest)
    else:
        files = {str(p.relative_to(attempt)): p.read_bytes() for p in sorted(attempt.rglob("*")) if p.is_file()}
        _removed(attempt)
    return Outcome(mine, _worker_address(), files)


def _tail(log: Path, lines: int = 8) -> str:
    """The last lines of a failed mind's log, for a client that cannot read the worker's files."""
    try:
        return "\n".join("    " + line for line in log.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return "    (no log)"


def _worker_address() -> str:
    from distributed import get_worker

    return str(get_worker().address)


def _worker_scratch() -> str:
    from distributed import get_worker

    return get_worker().local_directory


@contextlib.contextmanager
def client(workers: int, address: str | None = None) -> Iterator[object]:
    """A Dask client: of the scheduler at `address`, or of a LocalCluster of `workers` here (one thread each).

    The LocalCluster's workers are threads of this process, so its minds are this process's children and
    stop with it (``runner.stop_minds``); its dashboard is on a free port.
    """
    from distributed import Client, LocalCluster

    if address is not None:
        with Client(address) as c:
            yield c
        return
    with (
        LocalCluster(n_workers=workers, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster,
        Client(cluster) as c,
    ):
        yield c


def runs_folder(out: Path) -> Path:
    """Where an experiment's runs (recordings, logs, scenarios, stores) are: `out`, or its copy in --store.

    The copy is at `out`'s absolute path under the store, so two experiments (or the priming experiment's
    pacings) never share one.
    """
    return SCHEDULING.store / out.resolve().relative_to("/") if SCHEDULING.store is not None else out


def run_conditions(conditions: list[Condition], out: Path, port: int, workers: int, progress: Progress) -> list[Run]:
    """Every condition as a task; the runs in the conditions' order. Failures are named once all have run."""
    from distributed import as_completed

    scheduling = SCHEDULING
    dest = runs_folder(out)
    shared = scheduling.address is None or scheduling.store is not None
    with client(workers, scheduling.address) as c:
        if not progress_module.QUIET:
            progress.say(f"Dask dashboard: {c.dashboard_link}")  # type: ignore[attr-defined]
        futures = {
            c.submit(
                run_task,
                cond,
                str(dest),
                port,
                shared,
                key=f"{cond.name}-{uuid.uuid4().hex[:8]}",  # type: ignore[attr-defined]
                retries=RETRIES,
                pure=False,
            ): cond
            for cond in conditions
        }
        ran: dict[str, Run] = {}
        failed: dict[str, str] = {}
        where: dict[str, str] = {}
        for future in as_completed(futures):
            cond = futures[future]
            if future.status == "error":
                failed[cond.name] = str(future.exception())
                progress.say(f"condition {cond.name} failed twice: {failed[cond.name]}")
                future.release()
                continue
            outcome: Outcome = future.result()
            ran[cond.name] = _received(outcome, out)
            where[cond.name] = outcome.worker
            progress.finished(cond.name, cond.ticks, outcome.run.seconds)
    _write_workers(out, where)
    if failed:
        names = ", ".join(sorted(failed))
        reasons = "\n".join(f"  {name}: {reason}" for name, reason in sorted(failed.items()))
        raise RunFailed(
            f"{len(failed)} of {len(conditions)} conditions failed twice: {names} "
            f"(the others are in {out}; the same command again runs only these)\n{reasons}"
        )
    return [ran[c.name] for c in conditions]


def _write_workers(out: Path, where: dict[str, str]) -> None:
    """out/workers.json: the worker each condition of this call ran on (earlier calls' entries kept)."""
    path = out / "workers.json"
    known = json.loads(path.read_text()) if path.is_file() else {}
    known.update(where)
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(dict(sorted(known.items())), indent=1) + "\n")


def _received(outcome: Outcome, out: Path) -> Run:
    """A run's files written into `out` if the worker sent them; the run as the client sees it."""
    if outcome.files is not None:
        for name, data in outcome.files.items():
            target = out / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
    return outcome.run
