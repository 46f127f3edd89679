"""The recorder process: everything under lida/<agent>/** into one MCAP file.

It is the one process the others wait for: it subscribes first and only then
declares its liveliness token, so by the time any module publishes, the recording
misses nothing. Zenoh queues what arrives in its own FIFO (no Python on its network
threads); the main thread takes it in batches and does all decoding and writing.
On SIGTERM/SIGINT it keeps listening 0.3 s for messages still in flight, drains,
writes the summary and exits 0, well inside honcho's 5 s before SIGKILL.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import threading
import time
from collections.abc import Iterable
from pathlib import Path

import zenoh

from services.runtime import declarations
from services.runtime.paths import ROOT
from services.runtime.settings import Settings, SettingsError, from_env
from services.runtime.step import PROTOCOL
from services.runtime.stopping import StopFlag
from services.runtime.wiring import RECORDER, wiring
from services.runtime.zenoh_session import Interrupted, SessionError, open_session

from .writer import RecordingWriter

log = logging.getLogger("recorder")

QUEUE_SIZE = 200_000
GRACE_S = 0.3
DRAIN_S = 0.005


class Receiver:
    """The recorder's one subscription, on lida/<agent>/**.

    Zenoh keeps the samples in its own FIFO (no Python runs on its network threads, so they
    never wait for the interpreter), and the main thread takes everything queued every
    `DRAIN_S`, stamping the batch with the time it took it (the log time is at most that much
    after the arrival). A full FIFO holds the network thread back rather than losing a
    message: publishers block (lockstep needs everything) and nothing is dropped here.
    """

    def __init__(self, session: zenoh.Session, key: str, capacity: int = QUEUE_SIZE) -> None:
        self._subscriber = session.declare_subscriber(key, zenoh.handlers.FifoChannel(capacity))

    def drain(self, writer: RecordingWriter) -> int:
        """Write everything queued now; the count written."""
        now = time.time_ns()
        take, write = self._subscriber.try_recv, writer.write
        count = 0
        while (sample := take()) is not None:
            write(str(sample.key_expr), sample.payload.to_bytes(), now)
            count += 1
        return count

    def close(self) -> None:
        """Stop receiving (drain first: what is still queued is gone after this)."""
        self._subscriber.undeclare()


class EndWatch:
    """When a lockstep run is over for the recorder: every module but the clock holds its done token.

    Each module declares lida/<agent>/done/<module> after its last step message, so once all
    of them are held, what is left of the run is already in the recorder's FIFO or in flight.
    The recorder then drains, keeps listening `GRACE_S`, writes the chunk in progress and
    declares lida/<agent>/done/recorder; the clock module exits only after that (PROTOCOL 3.2),
    so the supervisor's stop never finds the run still unwritten.
    """

    def __init__(self, session: zenoh.Session, prefix: str, modules: Iterable[str]) -> None:
        self._session, self._prefix = session, prefix
        self._pending = set(modules)
        self._lock = threading.Lock()
        self.ended_at: float | None = None
        self.token: zenoh.LivelinessToken | None = None
        self._subscriber = session.liveliness().declare_subscriber(f"{prefix}/done/*", self._on_done, history=True)

    def _on_done(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            with self._lock:
                self._pending.discard(str(sample.key_expr).rsplit("/", 1)[-1])

    def due(self, now: float) -> bool:
        """True once, when the modules are done and the grace after it has passed."""
        if self.token is not None:
            return False
        with self._lock:
            if self._pending:
                return False
        if self.ended_at is None:
            self.ended_at = now
        return now - self.ended_at >= GRACE_S

    def declare(self) -> None:
        """The run is written: the clock module may end it.

        The watch on done/* goes first: declared after the token, it would be handed the recorder's own
        token while it is being undeclared, a callback racing its undeclare (a recorder once hung there,
        past its stop, and lost the file's end). Every module is done by now: nothing else is coming.
        """
        self._subscriber.undeclare()
        self.token = self._session.liveliness().declare_token(f"{self._prefix}/done/{RECORDER}")

    def close(self) -> None:
        if self.token is not None:
            self.token.undeclare()


def pin_cpus(cpus: Iterable[int]) -> None:
    """Keep the recorder off the cores the simulator and modules run on."""
    if not hasattr(os, "sched_setaffinity"):
        log.warning("CPU pinning is not supported on this platform; LIDA_CPUS ignored")
        return
    available = os.sched_getaffinity(0)
    wanted = list(dict.fromkeys(cpus))
    usable = [cpu for cpu in wanted if cpu in available]
    skipped = [cpu for cpu in wanted if cpu not in available]
    if skipped:
        log.warning("LIDA_CPUS: CPUs %s do not exist here (have %s); skipped", skipped, sorted(available))
    if not usable:
        log.warning("LIDA_CPUS: no usable CPU left; not pinned")
        return
    os.sched_setaffinity(0, usable)


def _relative(path: Path) -> str:
    """A path as the checkout names it (so recordings from two clones compare equal)."""
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return str(path)


def run_metadata(settings: Settings) -> dict[str, dict[str, str]]:
    """The run's settings and the text of its declarations, so a recording explains itself.

    lida.files holds the texts under fixed names, "scenario", "declaration" (resolved, JSON)
    and "mind" (what replay rebuilds the cores from); lida.run says which files they were read from.
    """
    run = {
        "agent": settings.agent,
        "protocol": str(PROTOCOL),
        "scenario": settings.scenario,
        "pacing": settings.pacing,
        "seed": str(settings.seed),
        "ticks": str(settings.ticks),
        "rate": repr(settings.rate),
        "scenario_file": _relative(settings.scenario_file()),
        "mind_file": _relative(settings.mind_path()),
        "started_unix_ns": str(time.time_ns()),
    }
    files = {
        "scenario": settings.scenario_file().read_text(),
        # The declaration as the modules read it (a scenario that extends another, resolved): replay uses it.
        "declaration": json.dumps(declarations.read(settings.scenario_file()), sort_keys=True),
        "mind": settings.mind_path().read_text(),
    }
    return {"lida.run": run, "lida.files": files}


def record(settings: Settings, stop: StopFlag) -> RecordingWriter:
    """Record until stopped; returns the closed writer (for its counts)."""
    path = settings.recording_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    mind = wiring(settings.mind_path())
    session = open_session(settings, RECORDER, [*mind.names, RECORDER], lambda: stop.requested)
    token = end = None
    try:
        with RecordingWriter(path, run_metadata(settings)) as writer:
            log.info("recording %s/** to %s", settings.prefix, path)
            receiver = Receiver(session, f"{settings.prefix}/**")
            if settings.pacing == "lockstep":
                end = EndWatch(session, settings.prefix, [m for m in mind.names if m != mind.clock])
            token = session.liveliness().declare_token(f"{settings.prefix}/alive/{RECORDER}")
            while not stop.wait(DRAIN_S):
                receiver.drain(writer)
                writer.flush_if_due()
                if end is not None and end.due(time.monotonic()):
                    receiver.drain(writer)
                    writer.flush()
                    log.info("the run is written (%d messages); the clock module may end it", writer.messages)
                    end.declare()
            log.info("%s: finishing the recording", stop.signal)
            _finish(receiver, writer)
        # The file is finished before anything of the session is let go: a supervisor that kills
        # a slow process (honcho, after 5 s) then loses nothing of the recording.
        token.undeclare()
        if end is not None:
            end.close()
    finally:
        session.close()
    return writer


def _finish(receiver: Receiver, writer: RecordingWriter) -> None:
    """Keep receiving for the grace period (messages still in flight), then stop and write the rest."""
    grace_end = time.monotonic() + GRACE_S
    while time.monotonic() < grace_end:
        time.sleep(DRAIN_S)
        receiver.drain(writer)
    receiver.drain(writer)
    receiver.close()


def main() -> int:
    """Run the recorder; 0 on a clean stop, 2 on bad settings."""
    try:
        settings = from_env()
    except SettingsError as exc:
        logging.basicConfig(level=logging.INFO, stream=sys.stderr)
        log.error("%s", exc)
        return 2
    logging.basicConfig(level=settings.log_level, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s")
    zenoh.try_init_log_from_env()
    stop = StopFlag().install()
    pin_cpus(settings.cpus)
    try:
        writer = record(settings, stop)
    except SessionError as exc:
        log.error("%s", exc)
        return 2
    except Interrupted:
        log.info("%s before the session opened: nothing recorded", stop.signal)
        return 0
    undecodable = sum(s.undecodable for s in writer.stats.values())
    log.info(
        "recorded %d messages on %d channels to %s: %d missing, %d dropped, %d undecodable (%s)",
        writer.messages,
        sum(1 for s in writer.stats.values() if s.messages),
        writer.path,
        writer.missing,
        writer.dropped,
        undecodable,
        "complete" if writer.complete else "incomplete",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
