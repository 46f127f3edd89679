"""A stop asked for by SIGTERM or SIGINT, safe to set from a signal handler.

The handler only sets an attribute. One that takes a lock (``threading.Event.set`` does) deadlocks
when the signal lands while the main thread holds that same lock, as it does inside
``Event.wait``: a recorder stopped there never finished its file and was never stopped at all.
"""

from __future__ import annotations

import signal
import time
from types import FrameType

POLL_S = 0.05


class StopFlag:
    """Set by SIGTERM/SIGINT once installed; `wait` sleeps in short slices and looks."""

    def __init__(self) -> None:
        self.signal = ""  # the first signal's name, "" until one came

    @property
    def requested(self) -> bool:
        return bool(self.signal)

    def __call__(self, signum: int, frame: FrameType | None = None) -> None:
        self.signal = self.signal or signal.Signals(signum).name

    def install(self) -> StopFlag:
        signal.signal(signal.SIGTERM, self)
        signal.signal(signal.SIGINT, self)
        return self

    def wait(self, timeout: float) -> bool:
        """Sleep up to `timeout` s, or less once a stop is asked for; whether one was."""
        end = time.monotonic() + timeout
        while not self.signal and (left := end - time.monotonic()) > 0:
            time.sleep(min(left, POLL_S))
        return self.requested
