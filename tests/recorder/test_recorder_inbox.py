"""The recorder's Inbox: what the Zenoh callback queues reaches the writer, in order, or is counted."""

from __future__ import annotations

import threading
import time

from recorder.main import Inbox


class Sample:
    """Stand-in for a zenoh.Sample: a key and a payload."""

    def __init__(self, key: str, data: bytes) -> None:
        self.key_expr = key
        self.payload = self
        self._data = data

    def to_bytes(self) -> bytes:
        return self._data


class Sink:
    """Stand-in for the writer: keeps what it is given."""

    def __init__(self) -> None:
        self.got: list[tuple[str, bytes, int]] = []

    def write(self, key: str, payload: bytes, log_time_ns: int) -> bool:
        self.got.append((key, payload, log_time_ns))
        return True


def test_drain_writes_in_order_in_batches() -> None:
    inbox, sink = Inbox(), Sink()
    for i in range(12):
        inbox(Sample(f"k/{i % 3}", bytes([i])))  # type: ignore[arg-type]
    assert len(inbox) == 12
    assert inbox.drain(sink, 0.0, batch=5) == 5  # type: ignore[arg-type]
    assert inbox.drain(sink, 0.0, batch=5) == 5  # type: ignore[arg-type]
    assert inbox.drain(sink, 0.0, batch=5) == 2  # type: ignore[arg-type]
    assert inbox.drain(sink, 0.0) == 0  # type: ignore[arg-type]
    assert [p for _, p, _ in sink.got] == [bytes([i]) for i in range(12)]
    assert [k for k, _, _ in sink.got][:3] == ["k/0", "k/1", "k/2"]
    times = [t for _, _, t in sink.got]
    assert times == sorted(times) and times[0] > 0


def test_a_full_inbox_counts_drops_and_a_closed_one_ignores() -> None:
    inbox, sink = Inbox(size=3), Sink()
    for i in range(5):
        inbox(Sample("k", bytes([i])))  # type: ignore[arg-type]
    assert inbox.dropped == 2 and len(inbox) == 3
    inbox.accepting = False
    inbox(Sample("k", b"late"))  # type: ignore[arg-type]
    assert inbox.drain(sink, 0.0) == 3 and inbox.dropped == 2  # type: ignore[arg-type]
    unbounded = Inbox(size=0)
    for _ in range(10):
        unbounded(Sample("k", b""))  # type: ignore[arg-type]
    assert len(unbounded) == 10 and unbounded.dropped == 0


def test_an_empty_drain_waits_at_most_its_timeout() -> None:
    inbox = Inbox()
    start = time.monotonic()
    assert inbox.drain(Sink(), 0.05) == 0  # type: ignore[arg-type]
    assert 0.04 <= time.monotonic() - start < 2.0


def test_a_sleeping_drain_wakes_on_the_first_item() -> None:
    inbox, sink = Inbox(), Sink()
    timer = threading.Timer(0.05, inbox, args=(Sample("k", b"x"),))
    start = time.monotonic()
    timer.start()
    assert inbox.drain(sink, 10.0) == 1  # type: ignore[arg-type]
    assert time.monotonic() - start < 5.0  # woken by the put, not by the 10 s timeout
    timer.join()


def test_nothing_is_lost_between_a_producer_thread_and_the_drain() -> None:
    inbox, sink = Inbox(), Sink()
    count = 20_000

    def produce() -> None:
        for i in range(count):
            inbox(Sample("k", i.to_bytes(4, "little")))  # type: ignore[arg-type]
            if i % 1000 == 0:
                time.sleep(0.002)  # let the drain find it empty and sleep now and then

    producer = threading.Thread(target=produce)
    producer.start()
    deadline = time.monotonic() + 60.0
    while len(sink.got) < count and time.monotonic() < deadline:
        inbox.drain(sink, 0.05, batch=700)  # type: ignore[arg-type]
    producer.join()
    assert [int.from_bytes(p, "little") for _, p, _ in sink.got] == list(range(count))
    assert inbox.dropped == 0
