"""Per-key counting shared by the writer (live) and inspect (after the fact).

One publisher owns one key and numbers its messages from 0, so a key's ``seq`` run
tells exactly what the recording is missing; both sides use this one rule so the
counts written into a file and the counts recomputed from it agree.
"""

from __future__ import annotations

from dataclasses import dataclass

from services.runtime.trust import SEQ_JUMP  # a bigger jump counts only once the next message confirms it


@dataclass
class KeyStats:
    """What arrived on one key: messages, missing seqs, reorderings, restarts, tick range."""

    schema: str = ""
    messages: int = 0
    missing: int = 0
    reordered: int = 0
    restarts: int = 0
    unconfirmed: int = 0
    undecodable: int = 0
    mismatched: int = 0
    first_tick: int | None = None
    last_tick: int | None = None
    next_seq: int = 0
    _held: int | None = None  # the next_seq before a seq 0 or a big jump that the next message must confirm
    _restart: bool = False  # what is held: a seq 0 (True) or a jump

    def observe(self, seq: int, tick: int) -> None:
        """Count one message; a jump past the expected seq is missing messages.

        The expected seq starts at 0 (the recorder is up before any module publishes, so a
        first seq above 0 means messages were lost) and only moves forward: a repeat or
        go-back is counted as a reordering and never cancels a gap. Two cases wait for the
        next message on the key (PROTOCOL.md rules 7 and 9), so that one stray or forged
        message cannot make a complete recording look incomplete: a seq of 0 after others is
        the publisher's next incarnation (`restarts`) if the next seq is 1, and a
        jump of more than SEQ_JUMP is a loss if the next seq follows it; otherwise the message
        was a stray, counted in `unconfirmed`, and the old count goes on.
        """
        self.messages += 1
        if self.first_tick is None:
            self.first_tick = tick
        self.last_tick = tick
        if self._held is not None:
            self._settle(seq)
        if seq == 0 and self.next_seq > 0:
            self._held, self._restart, self.next_seq = self.next_seq, True, 1
            return
        if seq > self.next_seq + SEQ_JUMP and self.next_seq > 0:
            self._held, self._restart, self.next_seq = self.next_seq, False, seq + 1
            return
        if seq > self.next_seq:
            self.missing += seq - self.next_seq
        elif seq < self.next_seq:
            self.reordered += 1
        self.next_seq = max(self.next_seq, seq + 1)

    def _settle(self, seq: int) -> None:
        """The message after a held one says whether it was real (a restart, a loss) or a stray."""
        old, self._held = self._held, None
        assert old is not None
        if self._restart and seq == 1 < old:  # a process started again publishes 0, then 1
            self.restarts += 1
        elif not self._restart and self.next_seq <= seq <= self.next_seq + SEQ_JUMP:
            self.missing += self.next_seq - 1 - old
        else:
            self.unconfirmed += 1
            self.next_seq = old


def tick_text(tick: int | None) -> str:
    """A tick for a string-valued metadata map ('' when nothing arrived)."""
    return "" if tick is None else str(tick)
