"""The recorder's cheap per-message path decides and writes exactly as the straightforward one.

RecordingWriter reads an envelope's schema, seq and tick without building a Message;
it must accept exactly the payloads ``envelope.decode`` accepts (with tick and seq >= 0)
and log the same reason for the others.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recorder.stats import KeyStats
from recorder.writer import RecordingWriter
from services.runtime.envelope import ENVELOPE_FIELDS, DecodeError, decode

KEY = "lida/a1/sim/sensors"

_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**64 - 1),
    st.floats(allow_nan=False),
    st.text(max_size=5),
    st.binary(max_size=5),
)
_values = st.recursive(
    _scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=3),
        st.dictionaries(st.text(max_size=3), inner, max_size=3),
    ),
    max_leaves=8,
)
_good = {
    "schema": st.sampled_from(["sensor_frame", "clock", ""]),
    "version": st.integers(0, 3),
    "src": st.sampled_from(["sim", "sms"]),
    "seq": st.one_of(st.integers(-2, 5), st.integers(0, 2**40)),
    "tick": st.one_of(st.integers(-2, 5), st.integers(0, 2**40)),
    "body": st.dictionaries(st.text(max_size=3), _values, max_size=3),
}


@st.composite
def envelopes(draw: Any) -> bytes:
    """Mostly near-valid envelopes: fields dropped, added, or of the wrong type; some raw junk."""
    if draw(st.integers(0, 9)) == 0:
        return draw(st.binary(max_size=30))
    fields = {}
    for name in ENVELOPE_FIELDS:
        choice = draw(st.integers(0, 12))
        if choice == 0:
            continue  # missing
        fields[name] = draw(_values) if choice == 1 else draw(_good[name])
    if draw(st.integers(0, 8)) == 0:
        fields[draw(st.sampled_from(["extra", "key", 1]))] = 0
    if "body" in fields and isinstance(fields["body"], dict) and draw(st.integers(0, 15)) == 0:
        fields["body"][7] = [1.0]  # a map key that is not a string
    payload = msgpack.packb(fields, use_bin_type=True)
    cut = draw(st.integers(0, 15))
    if cut == 0:
        payload = payload[:-1]  # truncated
    elif cut == 1:
        payload += b"\x00"  # trailing bytes
    elif cut == 2 and b"\xa3sim" in payload:
        payload = payload.replace(b"\xa3sim", b"\xa3s\xffm", 1)  # invalid UTF-8
    return payload


def reference(payload: bytes) -> tuple[str, int, int] | str:
    """What the recorder stored before: decode, then refuse negative times; the reason if refused."""
    try:
        m = decode(payload, KEY)
    except DecodeError as exc:
        return str(exc)
    if m.tick >= 0 and m.seq >= 0:
        return m.schema, m.seq, m.tick
    return f"negative tick {m.tick} or seq {m.seq}"


@settings(max_examples=400, deadline=None)
@given(envelopes())
def test_envelope_check_accepts_exactly_what_decode_accepts(payload: bytes) -> None:
    writer = RecordingWriter.__new__(RecordingWriter)  # only _envelope is exercised
    records: list[str] = []
    handler = logging.Handler()
    handler.emit = lambda record: records.append(record.getMessage())  # type: ignore[method-assign]
    log = logging.getLogger("recorder.writer")
    log.addHandler(handler)
    try:
        got = writer._envelope(KEY, payload, KeyStats())
    finally:
        log.removeHandler(handler)
    want = reference(payload)
    if isinstance(want, str):
        assert got is None
        assert records == [f"{KEY}: payload not recorded: {want}"]
    else:
        assert got == want and type(got[1]) is int and type(got[2]) is int
        assert records == []


def test_refusals_are_logged_once_per_key(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    bad = [b"\xc1", msgpack.packb({"schema": "clock"}), msgpack.packb([1])]
    with caplog.at_level(logging.WARNING, logger="recorder.writer"), RecordingWriter(tmp_path / "r.mcap") as writer:
        for data in bad:
            assert not writer.write(KEY, data, 1)
            assert not writer.write("lida/a1/sms/motor", data, 2)
    assert writer.stats[KEY].undecodable == 3
    assert [r.getMessage().split(":")[0] for r in caplog.records] == [KEY, "lida/a1/sms/motor"]


def _record(path: Path, items: list[tuple[str, bytes]], chunk_size: int) -> RecordingWriter:
    with RecordingWriter(path, {"lida.run": {"agent": "a1"}}, chunk_size=chunk_size) as writer:
        for i, (key, data) in enumerate(items):
            writer.write(key, data, 5_000_000 + (i * 7919) % 1000 * 1000)  # log times out of order too
            if i % 97 == 0:
                writer.flush()
            else:
                writer.flush_if_due(0)
    return writer


def _items() -> list[tuple[str, bytes]]:
    from tests.support.envelopes import payload

    items = []
    for i in range(600):
        items.append(("lida/a1/sim/clock", payload("clock", i, i)))
        if i % 3 == 0:
            items.append(("lida/a1/sim/health", payload("health", i // 3, i)))
        if i % 5 == 0:
            items.append((f"lida/a1/m{i % 4}/watermark", payload("watermark", i // 20, i, src=f"m{i % 4}")))
        if i == 300:
            items.append(("lida/a1/sim/clock", b"junk"))
            items.append(("lida/a1/sim/unknown", payload("clock", 0, 2**40)))  # large tick
    return items


@pytest.mark.parametrize("chunk_size", [1024, 256 * 1024])
def test_fast_mcap_path_writes_the_librarys_bytes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, chunk_size: int
) -> None:
    import recorder.writer as writer_module

    items = _items()
    fast = _record(tmp_path / "fast.mcap", items, chunk_size)
    if writer_module._MCAP_VERSION not in writer_module._FAST_MCAP_VERSIONS:
        pytest.skip(f"mcap {writer_module._MCAP_VERSION}: the library's add_message runs")
    assert fast._mcap.fast
    monkeypatch.setattr(writer_module, "_FAST_MCAP_VERSIONS", frozenset())
    plain = _record(tmp_path / "plain.mcap", items, chunk_size)
    assert not plain._mcap.fast
    assert (tmp_path / "fast.mcap").read_bytes() == (tmp_path / "plain.mcap").read_bytes()
    assert fast.counts() == plain.counts() and fast.gaps() == plain.gaps()
