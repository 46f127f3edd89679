"""Per-key counting shared by the writer (live) and inspect (after the fact).

One publisher owns one key and numbers its messages from 0, so a key's ``seq`` run
tells exactly what the recording is missing; both sides use this one rule so the
counts written into a file and the counts recomputed from it agree.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class KeyStats:
    """What arrived on one key: messages, missing seqs, reorderings, tick range."""

    schema: str = ""
    messages: int = 0
    missing: int = 0
    reordered: int = 0
    restarts: int = 0
    undecodable: int = 0
    mismatched: int = 0
    first_tick: int | None = None
    last_tick: int | None = None
    next_seq: int = 0

    def observe(self, seq: int, tick: int) -> None:
        """Count one message; a jump past the expected seq is missing messages.

        The expected seq starts at 0 (the recorder is up before any module publishes,
        so a first seq above 0 means messages were lost) and only moves forward: a
        repeat or go-back is counted as a reordering and never cancels a gap, except a seq of 0
        after others: the publisher's next incarnation (PROTOCOL.md rule 9), counted in `restarts`.
        """
        if seq == 0 and self.next_seq > 0:  # the publisher's process was started again: its seqs begin anew
            self.restarts += 1
            self.next_seq = 0
        if seq > self.next_seq:
            self.missing += seq - self.next_seq
        elif seq < self.next_seq:
            self.reordered += 1
        self.next_seq = max(self.next_seq, seq + 1)
        self.messages += 1
        if self.first_tick is None:
            self.first_tick = tick
        self.last_tick = tick


def tick_text(tick: int | None) -> str:
    """A tick for a string-valued metadata map ('' when nothing arrived)."""
    return "" if tick is None else str(tick)
