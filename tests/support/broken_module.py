"""A module of the mind with one deliberate fault: what `lida conformance` must catch and explain.

    python -m tests.support.broken_module MODULE FAULT

runs MODULE's Python core in the standard shell, altered by FAULT (see FAULTS).
"""

from __future__ import annotations

import sys
import time
from typing import Any

from services.runtime import service
from services.runtime.boundary import Boundary
from services.runtime.envelope import Message
from services.runtime.shell import Shell
from services.runtime.step import STEP
from services.runtime.trust import clock_of
from services.runtime.wiring import wiring

FAULTS = {
    "missing-watermark": "the third promise is never published",
    "wrong-seq": "the fifth data message skips a seq",
    "late-output": "data outputs are stamped one tick late",
    "crash-on-bad-input": "the first invalid message kills the process",
    "no-barrier": "publishes health on its period before the start-up barrier",
    "trusting": "trusts every schema-valid message (no rules 5-8: any src, seq and tick; any later clock)",
    "bare-health": "its health messages lack tick_lag (required)",
    "health-without-skipped": "its health messages lack skipped (optional: not a fault)",
    "bad-manifest": "a consumed entry of its step messages lacks its seq",
    "bad-watermark": "its third promise (the watermark, lockstep) lacks through",
}


class BrokenBoundary(Boundary):
    """The standard boundary with one fault of judging input switched on."""

    fault = ""

    def _invalid(self, key: str, kind: str, reason: str) -> None:
        if self.fault == "crash-on-bad-input":
            raise RuntimeError(f"cannot handle {kind} on {key}: {reason}")
        super()._invalid(key, kind, reason)

    def _judge(self, key: str, message: Message) -> tuple[str, str] | None:
        return None if self.fault == "trusting" else super()._judge(key, message)

    def _hear_clock(self, key: str, message: Message) -> None:
        if self.fault != "trusting":
            super()._hear_clock(key, message)
        elif message.tick > self.clocks.trusted.tick:  # follows any clock that is further on
            self.clocks.trusted = clock_of(message, time.monotonic())
            self.newest = max(self.newest, message.tick)


class BrokenShell(Shell):
    """The standard shell with one fault switched on."""

    fault = ""
    boundary_class = BrokenBoundary

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._promises_published = 0
        self._data_published = 0

    def publish(self, channel: str, tick: int, body: dict[str, Any]) -> None:
        if channel == STEP:
            if "promise" in body:
                self._promises_published += 1
                if self.fault == "missing-watermark" and self._promises_published == 3:
                    del body["promise"]
                    if not body["out"]:
                        return
                if self.fault == "bad-watermark" and self._promises_published == 3:
                    body["promise"] = {k: v for k, v in body["promise"].items() if k != "through"}
            self._skip_a_seq(body["out"])
            if self.fault == "late-output" and body["out"]:
                tick += 1
            if self.fault == "bad-manifest":
                for entry in body["consumed"]:
                    for item in entry["inputs"]:
                        item.pop("seq", None)
        if channel == "health" and self.fault in ("bare-health", "health-without-skipped"):
            body = {k: v for k, v in body.items() if k != ("tick_lag" if self.fault == "bare-health" else "skipped")}
        super().publish(channel, tick, body)

    def _skip_a_seq(self, outputs: list[dict[str, Any]]) -> None:
        """wrong-seq: the fifth data output, and every later one of its channel, one seq further on."""
        skipped = None
        for out in outputs:
            self._data_published += 1
            if self.fault == "wrong-seq" and self._data_published == 5:
                skipped = out["channel"]
                self.outbox.seqs[skipped] += 1
            if out["channel"] == skipped:
                out["seq"] += 1

    def wait_for_mind(self) -> None:
        if self.fault == "no-barrier":
            # Health on its period from the start, as a module that never waits would: a single message
            # sent the moment the session opens may reach no one, since routes are still being made.
            self.boundary.started = True
        super().wait_for_mind()


def main() -> None:
    module, fault = sys.argv[1], sys.argv[2]
    if fault not in FAULTS:
        raise SystemExit(f"fault: expected one of {', '.join(FAULTS)}, got {fault!r}")
    BrokenShell.fault = BrokenBoundary.fault = fault
    service.Shell = BrokenShell  # type: ignore[misc] - the one shell, swapped for this test program only
    service.run(module, wiring()[module].core_class())


if __name__ == "__main__":
    main()
