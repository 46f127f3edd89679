"""Trusting the wire: what a schema-valid message must also be before it may change anything.

A schema says what a message looks like; it cannot say whether its sender could have sent it
now. These rules (PROTOCOL.md section 2.3, rules 5-9) judge the sender's story: the key's own
module, a seq that moves forward, a tick within reach of the receiver's own time, and a clock
that advances at its own pace. They catch a confused or spoofing peer; one message alone can
move no clock, no promise and no seq. Closing the network to strangers is the job of the TLS
and access-control profile in deploy/secure/, not of these rules.

Pure: the shell gives the receiver's reference tick and the wall time it took the message.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from .envelope import Message

HORIZON = 10_000  # ticks a message may be stamped past the receiver's own time (rule 6)
SEQ_JUMP = 1_000  # seqs a key may skip at once before the jump must be confirmed (rule 7)

Verdict = tuple[str, str] | None  # (kind, reason) of an invalid message; None: trust it


@dataclass(frozen=True)
class Clock:
    """A realtime clock message heard: its tick, pace, and when (monotonic s) it arrived."""

    tick: int = -1
    rate: float = 1.0
    every: int = 1
    at: float = 0.0

    def now(self, wall: float) -> int:
        """The tick the clock's pace has reached by `wall`, never past its next message."""
        if self.tick < 0:
            return -1
        ahead = min((wall - self.at) * 1000.0 * self.rate, self.every)  # min first: a huge rate is no overflow
        return self.tick + max(0, int(ahead))

    def wall_of(self, tick: int) -> float:
        """When (monotonic s) the clock's pace reaches `tick`."""
        return self.at + (tick - self.tick) / (1000.0 * self.rate)

    def reaches(self, tick: int, wall: float) -> bool:
        """Rule 8: could a clock that said this at `at` say `tick` by `wall`? (twice its pace, two messages' slack)"""
        elapsed = max(0.0, wall - self.at)
        reach = 2 * self.every + math.ceil(min(2.0 * elapsed * 1000.0 * self.rate, 2.0**62))
        return self.tick < tick <= self.tick + reach


def clock_of(message: Message, wall: float) -> Clock:
    """The Clock a (schema-valid) clock message states."""
    return Clock(message.tick, float(message.body["rate"]), int(message.body.get("every", 1)), wall)


class ClockWatch:
    """Rule 8: which realtime clock a module follows, and the pending one a newcomer waits to confirm."""

    def __init__(self) -> None:
        self.trusted = Clock()
        self.pending: Clock | None = None

    def hear(self, message: Message, wall: float) -> tuple[str, str]:
        """("trusted" | "pending", "") when taken, ("clock", reason) when invalid."""
        heard = clock_of(message, wall)
        if self.trusted.tick >= 0:
            if self.trusted.reaches(heard.tick, wall):
                self.trusted = heard
                return "trusted", ""
            return "clock", f"tick {heard.tick} is out of reach of the clock at {self.trusted.tick}"
        if self.pending is None:
            if heard.tick <= HORIZON:  # a run that is starting
                self.trusted = heard
                return "trusted", ""
            self.pending = heard
            return "pending", ""
        if self.pending.reaches(heard.tick, wall):
            self.trusted, self.pending = heard, None
            return "trusted", ""
        dropped, self.pending = self.pending, heard
        return "clock", f"tick {dropped.tick} was not confirmed by the next clock (tick {heard.tick})"

    def reference(self, wall: float) -> int:
        """The receiver's time by the clock: the trusted one's pace, else the pending one's tick, else -1."""
        if self.trusted.tick >= 0:
            return self.trusted.now(wall)
        return self.pending.tick if self.pending is not None else -1

    def forget(self) -> None:
        """The clock module's process went away (rule 9): its next incarnation is heard afresh."""
        self.trusted, self.pending = Clock(), None


class Trust:
    """Rules 5-7 and 9 for one receiver: per key, the last seq it took, and who owns the key."""

    def __init__(self, owners: Mapping[str, str]) -> None:
        self._owners = dict(owners)  # key -> the module that publishes on it
        self._last: dict[str, int] = {}
        self._jumped: dict[str, int] = {}  # key -> the seq of an unconfirmed jump

    def check(self, key: str, message: Message, reference: int | None) -> Verdict:
        """Why `message` on `key` cannot be trusted, or None: rule 5 (src), rule 6 (tick; `reference` None
        skips it: clocks, and a module with no time yet), rule 7 (seq)."""
        owner = self._owners.get(key)
        if owner is not None and message.src != owner:
            return "src", f"src {message.src!r} on a key of {owner}"
        if reference is not None and message.tick > reference + HORIZON:
            return "tick", f"tick {message.tick} is more than {HORIZON} ticks past this module's time ({reference})"
        return self._check_seq(key, message.seq)

    def _check_seq(self, key: str, seq: int) -> Verdict:
        last = self._last.get(key)
        if last is not None and seq <= last:
            return "seq", f"seq {seq} does not follow {last}"
        jumped = self._jumped.pop(key, None)
        confirms = jumped is not None and jumped < seq <= jumped + SEQ_JUMP
        if last is not None and seq > last + SEQ_JUMP and not confirms:
            self._jumped[key] = seq
            return "seq", f"seq {seq} jumps more than {SEQ_JUMP} past {last} (taken if the next one follows it)"
        return None

    def accept(self, key: str, message: Message) -> None:
        """Remember a message that was taken (clocks only once trusted)."""
        self._last[key] = message.seq

    def forget(self, module: str) -> None:
        """Rule 9: `module`'s process went away; its next incarnation starts its seqs afresh."""
        for key, owner in self._owners.items():
            if owner == module:
                self._last.pop(key, None)
                self._jumped.pop(key, None)
