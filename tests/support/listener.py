"""A test session that stands in for the recorder: subscribes lida/<agent>/** first, then says it is alive.

It takes each message in Zenoh's callback, so it is never behind: as the recorder it also holds
lida/<agent>/done/recorder from the start, and a lockstep mind's clock module ends at once
when the modules are done (the real recorder declares it only once it has written the run).
"""

from __future__ import annotations

import contextlib
import threading
import time

from services.runtime import Settings, decode
from services.runtime.envelope import Message
from services.runtime.step import Expander
from services.runtime.wiring import RECORDER
from services.runtime.zenoh_session import open_session


class Listener:
    """Collects every message of a mind; the mind waits for its 'recorder' token before starting."""

    def __init__(self, settings: Settings, processes: list[str], name: str = "recorder") -> None:
        self.settings = settings
        self.messages: list[Message] = []
        self.arrived: list[float] = []  # monotonic s at which each of `messages` arrived
        self.raw: list[tuple[str, bytes]] = []
        self._lock = threading.Lock()
        self._expander = Expander(settings.prefix)
        self.session = open_session(settings, name, processes)
        self._sub = self.session.declare_subscriber(f"{settings.prefix}/**", self._on)
        self._token = self.session.liveliness().declare_token(f"{settings.prefix}/alive/{name}")
        done = name == RECORDER and settings.pacing == "lockstep"
        self._done = self.session.liveliness().declare_token(f"{settings.prefix}/done/{name}") if done else None

    def _on(self, sample) -> None:  # noqa: ANN001 - zenoh.Sample
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        with self._lock:
            self.raw.append((key, payload))
            with contextlib.suppress(Exception):
                message = decode(payload, key)
                viewed = self._expander.view(message)  # a step message, then the channels' messages it carries
                if viewed != [message]:
                    viewed.insert(0, message)
                self.messages += viewed
                self.arrived += [time.monotonic()] * len(viewed)

    def on(self, key_suffix: str) -> list[Message]:
        """Messages whose key ends with `key_suffix`, in arrival order."""
        with self._lock:
            return [m for m in self.messages if m.key.endswith(key_suffix)]

    def since(self, wall: float) -> list[tuple[float, Message]]:
        """(arrival, message) of what arrived at or after monotonic `wall`."""
        with self._lock:
            return [(at, m) for at, m in zip(self.arrived, self.messages, strict=True) if at >= wall]

    def wait_for(self, predicate, timeout: float) -> bool:  # noqa: ANN001
        """Poll until predicate() or timeout."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            time.sleep(0.05)
        return predicate()

    def close(self) -> None:
        if self._done is not None:
            self._done.undeclare()
        self._token.undeclare()
        self._sub.undeclare()
        self.session.close()
