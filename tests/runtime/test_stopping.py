"""The stop flag a signal sets: what the recorder, the router and the Foxglove bridge wait on."""

from __future__ import annotations

import os
import signal
import threading
import time

from services.runtime.stopping import StopFlag


def test_a_signal_during_the_wait_ends_it_and_is_named():
    flag = StopFlag()
    previous = signal.signal(signal.SIGTERM, flag)
    try:
        threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGTERM)).start()
        started = time.monotonic()
        assert flag.wait(30.0) is True
        assert time.monotonic() - started < 5.0
        assert flag.signal == "SIGTERM" and flag.requested
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_without_a_signal_the_wait_is_its_timeout_and_the_first_signal_is_kept():
    flag = StopFlag()
    assert flag.wait(0.01) is False and not flag.requested
    flag(signal.SIGINT)
    flag(signal.SIGTERM)
    assert flag.signal == "SIGINT" and flag.wait(10.0) is True

