"""The recorder process: everything under lida/<agent>/** into one MCAP file.

It is the one process the others wait for: it subscribes first and only then
declares its liveliness token, so by the time any module publishes, the recording
misses nothing. The Zenoh callback only queues (never blocks the network threads,
counts what a full queue drops); the main thread does all decoding and writing.
On SIGTERM/SIGINT it keeps listening 0.3 s for messages still in flight, drains,
writes the summary and exits 0, well inside honcho's 5 s before SIGKILL.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Iterable
from pathlib import Path
from types import FrameType

import zenoh

from services.runtime import declarations
from services.runtime.paths import ROOT
from services.runtime.settings import Settings, SettingsError, from_env
from services.runtime.wiring import wiring
from services.runtime.zenoh_session import open_session

from .writer import RecordingWriter

log = logging.getLogger("recorder")

QUEUE_SIZE = 200_000
GRACE_S = 0.3
DRAIN_LIMIT_S = 3.0
POLL_S = 0.05
Item = tuple[str, bytes, int]


class Inbox:
    """What the Zenoh callback hands the main thread: (key, payload, receive time ns).

    A deque (appends and pops are atomic) with a condition the main thread sleeps
    on only while the deque is empty: the callback takes the lock just to wake a
    sleeping main thread, and the main thread takes whole batches without a lock
    per item.
    """

    def __init__(self, size: int = QUEUE_SIZE) -> None:
        self.items: deque[Item] = deque()
        self.size = size
        self.dropped = 0
        self.accepting = True
        self._ready = threading.Condition(threading.Lock())
        self._sleeping = False

    def __len__(self) -> int:
        return len(self.items)

    def __call__(self, sample: zenoh.Sample) -> None:
        """Runs on a Zenoh thread: stamp, queue or count the drop; never block (but to wake the main thread)."""
        if not self.accepting:
            return
        if 0 < self.size <= len(self.items):  # size <= 0: unbounded, as queue.Queue's maxsize
            self.dropped += 1
            return
        self.items.append((str(sample.key_expr), sample.payload.to_bytes(), time.time_ns()))
        if self._sleeping:
            with self._ready:
                self._ready.notify()

    def drain(self, writer: RecordingWriter, timeout: float, batch: int = 5000) -> int:
        """Write what is queued (waiting up to `timeout` for the first item); the count written."""
        items = self.items
        if not items and timeout > 0.0:
            with self._ready:
                self._sleeping = True  # set before looking again: a put from now on wakes us
                if not items:
                    self._ready.wait(timeout)
                self._sleeping = False
        write = writer.write
        pop = items.popleft
        count = 0
        while count < batch:
            try:
                item = pop()
            except IndexError:
                break
            write(*item)
            count += 1
        return count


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


class Stop:
    """Set by SIGTERM/SIGINT; the handler only flips a flag, the main loop does the work."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signal = ""

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        self.signal = self.signal or signal.Signals(signum).name
        self.event.set()

    def install(self) -> None:
        signal.signal(signal.SIGTERM, self)
        signal.signal(signal.SIGINT, self)


def record(settings: Settings, stop: Stop) -> RecordingWriter:
    """Record until stopped; returns the closed writer (for its counts)."""
    path = settings.recording_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    inbox = Inbox()
    names = wiring(settings.mind_path()).names + ["recorder"]
    session = open_session(settings, "recorder", names)
    try:
        with RecordingWriter(path, run_metadata(settings)) as writer:
            log.info("recording %s/** to %s", settings.prefix, path)
            subscriber = session.declare_subscriber(f"{settings.prefix}/**", inbox)
            token = session.liveliness().declare_token(f"{settings.prefix}/alive/recorder")
            while not stop.event.is_set():
                inbox.drain(writer, POLL_S)
                writer.flush_if_due()
            log.info("%s: finishing the recording", stop.signal)
            _finish(inbox, writer)
            subscriber.undeclare()
            token.undeclare()
            writer.add_dropped(inbox.dropped)
    finally:
        session.close()
    return writer


def _finish(inbox: Inbox, writer: RecordingWriter) -> None:
    """Keep receiving for the grace period, then stop accepting and drain (bounded)."""
    grace_end = time.monotonic() + GRACE_S
    while time.monotonic() < grace_end:
        inbox.drain(writer, min(POLL_S, max(0.0, grace_end - time.monotonic())))
    inbox.accepting = False
    drain_end = time.monotonic() + DRAIN_LIMIT_S
    while time.monotonic() < drain_end and inbox.drain(writer, 0.0):
        pass
    left = len(inbox)
    if left:
        log.warning("gave up draining: %d queued messages not recorded", left)
        inbox.dropped += left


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
    stop = Stop()
    stop.install()
    pin_cpus(settings.cpus)
    writer = record(settings, stop)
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
