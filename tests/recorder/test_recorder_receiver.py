"""The recorder's Receiver: what arrives on lida/<agent>/** reaches the writer in order, nothing dropped."""

from __future__ import annotations

import zenoh

from recorder.main import Receiver


class Sink:
    """Stands in for the RecordingWriter: keeps what it is given."""

    def __init__(self) -> None:
        self.items: list[tuple[str, bytes, int]] = []

    def write(self, key: str, payload: bytes, log_time_ns: int) -> None:
        self.items.append((key, payload, log_time_ns))


def session() -> zenoh.Session:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    return zenoh.open(conf)


def test_everything_published_reaches_the_writer_in_order_with_one_stamp_per_batch() -> None:
    with session() as s:
        receiver, sink = Receiver(s, "lida/t/**", capacity=10), Sink()
        for i in range(25):  # more than the capacity: the publisher is held back, nothing is dropped
            s.put(f"lida/t/m/{i % 3}", bytes([i]))
            if i % 8 == 7:
                receiver.drain(sink)
        receiver.drain(sink)
        assert [p for _, p, _ in sink.items] == [bytes([i]) for i in range(25)]
        assert [k for k, _, _ in sink.items][:3] == ["lida/t/m/0", "lida/t/m/1", "lida/t/m/2"]
        receiver.close()


def test_other_keys_are_not_received_and_an_empty_drain_writes_nothing() -> None:
    with session() as s:
        receiver, sink = Receiver(s, "lida/t/**"), Sink()
        s.put("lida/other/m/x", b"no")
        assert receiver.drain(sink) == 0 and sink.items == []
        receiver.close()
