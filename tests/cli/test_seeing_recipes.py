"""The commands of README.md's "Seeing what the mind did" (docs/seeing.md), run as written on one recording.

But for the paths: the recording is a real run's in a temporary folder."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from lida.recordings.foxglove import is_runtime
from lida.recordings.reader import read
from tests.e2e.conftest import run_mind
from tests.support.procs import ROOT

pytestmark = pytest.mark.e2e

LIDA = str(Path(sys.executable).with_name("lida"))


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    run = run_mind(tmp_path_factory.mktemp("seeing"), ticks=1300)
    assert run.returncode == 0, run.output[-3000:]
    return run.recording


def _lida(*args: str) -> subprocess.CompletedProcess:
    done = subprocess.run([LIDA, *args], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return done


def test_lida_summary_says_the_outcome_first(recording):
    first = _lida("summary", str(recording)).stdout.splitlines()[0]
    lifted = any(r.message.body.get("object_lifted") for r in read(recording) if r.topic.endswith("/sim/truth"))
    assert first.startswith("GRIP SUCCEEDED" if lifted else ("GRIP FAILED", "NOT LIFTED")), first


def test_lida_export_foxglove_writes_the_scene_and_every_channel(recording, tmp_path):
    out = tmp_path / "OUT.mcap"
    _lida("export", str(recording), "--foxglove", str(out))
    from mcap.reader import make_reader

    with open(out, "rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    assert {"/scene", "/tf", "/plots/arm"} <= topics
    assert {r.topic for r in read(recording) if not is_runtime(r.topic)} <= topics
    assert not any(is_runtime(t) for t in topics)  # the runtime's channels only with --all


def test_lida_render_draws_a_gif(recording, tmp_path):
    out = tmp_path / "run.gif"
    _lida("render", str(recording), "--out", str(out), "--fps", "5", "--size", "160x120", "--renderer", "plain")
    with Image.open(out) as gif:
        assert gif.size == (160, 120) and gif.n_frames >= 6
