"""The worked timeline of PROTOCOL.md is generated from a recording: what one module sent and received."""

from __future__ import annotations

from pathlib import Path

from lida.protocol import vectors
from recorder.writer import RecordingWriter
from services.runtime.envelope import Message, encode
from services.runtime.paths import WIRING
from services.runtime.schemas import registry


def _record(path: Path, pacing: str, messages: list[tuple[str, str, int, int, dict]]) -> None:
    meta = {
        "lida.run": {"agent": "a1", "pacing": pacing, "seed": "0", "ticks": "30"},
        "lida.files": {"mind": WIRING.read_text(), "declaration": "{}", "scenario": ""},
    }
    with RecordingWriter(path, meta) as writer:
        for i, (src, channel, seq, tick, body) in enumerate(messages):
            schema = {
                "sensors": "sensor_frame",
                "watermark": "watermark",
                "manifest": "manifest",
                "dorsal": "dorsal",
                "clock": "clock",
                "percept": "percept",
            }[channel]
            payload = encode(Message(schema, registry()[schema].version, src, seq, tick, body))
            writer.write(f"lida/a1/{src}/{channel}", payload, 1_000 + i)


FRAME = {
    "joints": {"joint1": 0.1},
    "aperture": 0.004,
    "wrist_force": [0.0, 0.0, 1.0],
    "touch": {},
    "beam": 0.004,
    "ir": {},
}


def test_the_timeline_lists_the_module_s_own_messages_and_what_it_consumes_in_the_range(tmp_path: Path):
    path = tmp_path / "run.mcap"
    _record(
        path,
        "lockstep",
        [
            ("sim", "watermark", 0, 0, {"through": -1, "seqs": {"sensors": -1, "truth": -1}, "final": False}),
            ("sim", "sensors", 0, 0, FRAME),
            ("sim", "watermark", 1, 9, {"through": 9, "seqs": {"sensors": 0, "truth": 0}, "final": False}),
            (
                "sensory_memory",
                "watermark",
                0,
                0,
                {"through": 0, "seqs": {"features": -1, "dorsal": -1}, "final": False},
            ),
            ("sensory_memory", "dorsal", 0, 1, {"values": {"joint1": 0.1}, "frame_tick": 0}),
            (
                "sensory_memory",
                "manifest",
                0,
                1,
                {"consumed": [{"port": "frame", "key": "lida/a1/sim/sensors", "seq": 0, "tick": 0}]},
            ),
            ("perception", "percept", 0, 2, {"nodes": []}),  # neither sent nor consumed by sensory memory
            ("sim", "sensors", 1, 40, FRAME),  # past the range
        ],
    )
    table = vectors.timeline(path, "sensory_memory", 0, 30).splitlines()
    assert table[0] == "| # | dir | key | tick | seq | body |"
    rows = [row.split(" | ")[1:5] for row in table[2:]]
    assert rows == [
        ["in", "`lida/a1/sim/watermark`", "0", "0"],
        ["in", "`lida/a1/sim/sensors`", "0", "0"],
        ["in", "`lida/a1/sim/watermark`", "9", "1"],
        ["out", "`lida/a1/sensory_memory/watermark`", "0", "0"],
        ["out", "`lida/a1/sensory_memory/dorsal`", "1", "0"],
        ["out", "`lida/a1/sensory_memory/manifest`", "1", "0"],
    ]
    assert table[4].endswith("| through 9, seqs {sensors: 0, truth: 0}, final false |")
    assert table[7].endswith("| consumed frame <- sim/sensors seq 0 (tick 0) |")
    assert table[6].endswith("| frame_tick 0; 1 values: joint1 0.1, ... |")


def test_in_realtime_the_clock_is_an_input_and_watermarks_are_not(tmp_path: Path):
    path = tmp_path / "run.mcap"
    _record(
        path,
        "realtime",
        [
            ("sim", "clock", 0, 0, {"rate": 1.0, "every": 50}),
            ("sim", "watermark", 0, 0, {"through": -1, "seqs": {}, "final": False}),
        ],
    )
    rows = [row.split(" | ")[1:3] for row in vectors.timeline(path, "sensory_memory", 0, 30).splitlines()[2:]]
    assert rows == [["in", "`lida/a1/sim/clock`"]]


def test_main_prints_the_timeline(tmp_path: Path, capsys):
    path = tmp_path / "run.mcap"
    _record(path, "lockstep", [("sim", "sensors", 0, 0, FRAME)])
    assert vectors.main(["--timeline", str(path), "sensory_memory", "0", "30"]) == 0
    assert "`lida/a1/sim/sensors`" in capsys.readouterr().out
