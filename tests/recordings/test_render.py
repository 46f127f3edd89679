"""`lida render`: a short real recording drawn to GIF and MP4, with either renderer."""

from __future__ import annotations

import sys
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from lida.recordings.render import main, render, timeline
from tests.support.procs import ROOT, free_port_base, mind_env

TICKS = 1300  # the grip lifts the object around tick 1000-1100
FPS = 10.0  # a frame every 100 ticks


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A lockstep run of the grip mind, as `lida run` makes it."""
    import subprocess

    folder = tmp_path_factory.mktemp("render")
    path = folder / "run.mcap"
    env = mind_env(free_port_base(9), LIDA_PACING="lockstep", LIDA_TICKS=str(TICKS), LIDA_RECORDING=str(path),
                   LIDA_STORE=str(folder / "store"))
    lida = Path(sys.executable).with_name("lida")
    proc = subprocess.run([str(lida), "run"], env=env, cwd=ROOT, capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0 and path.is_file(), proc.stdout[-2000:] + proc.stderr[-2000:]
    return path


def _expected_frames(path: Path, start: int | None = None, stop: int | None = None) -> int:
    truths = timeline(path).truths
    lo = truths[0][0] if start is None else max(start, truths[0][0])
    hi = truths[-1][0] if stop is None else min(stop, truths[-1][0])
    return (hi - lo) // 100 + 1


def _gif_frames(path: Path) -> list[np.ndarray]:
    gif = Image.open(path)
    out = []
    for i in range(gif.n_frames):
        gif.seek(i)
        out.append(np.asarray(gif.convert("RGB")).astype(int))
    return out


def _arm_moves(frames: list[np.ndarray]) -> None:
    """The picture below the caption band changes between the first frame and the lift."""
    band = frames[0].shape[0] // 3
    first, later = frames[0][band:], frames[len(frames) * 3 // 4][band:]
    assert np.abs(first - later).sum(axis=2).astype(bool).mean() > 0.005


def test_plain_gif_has_every_frame_at_its_size_and_the_arm_moves(recording: Path, tmp_path: Path) -> None:
    done = render(recording, tmp_path / "run.gif", fps=FPS, size=(160, 120), renderer="plain")
    assert done.renderer == "plain (matplotlib)"
    frames = _gif_frames(done.out)
    assert len(frames) == done.frames == _expected_frames(recording)
    assert Image.open(done.out).size == (160, 120)
    _arm_moves(frames)


def test_auto_gif_uses_whatever_renderer_the_machine_gives(recording: Path, tmp_path: Path) -> None:
    done = render(recording, tmp_path / "auto.gif", fps=FPS, size=(200, 150), start=300, stop=1200)
    assert done.renderer in {"mujoco (egl)", "mujoco (osmesa)", "plain (matplotlib)"}
    frames = _gif_frames(done.out)
    assert len(frames) == _expected_frames(recording, 300, 1200) == 10
    assert frames[0].shape == (150, 200, 3)
    _arm_moves(frames)


def test_mp4_is_written_and_reads_back(recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run.mp4"
    assert main([str(recording), "--out", str(out), "--fps", str(FPS), "--size", "161x121"]) == 0
    assert out.stat().st_size > 0
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert tuple(meta["size"]) == (162, 122)  # even sides for yuv420p
    assert sum(1 for _ in reader) == _expected_frames(recording)
    assert f"{_expected_frames(recording)} frames" in capsys.readouterr().out


def test_bad_inputs_exit_2_with_a_clear_message(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main([str(tmp_path / "missing.mcap"), "--out", str(tmp_path / "x.gif")]) == 2
    assert "no such file" in capsys.readouterr().err
    junk = tmp_path / "junk.mcap"
    junk.write_text("not a recording")
    assert main([str(junk), "--out", str(tmp_path / "x.gif")]) == 2
    assert "lida render: " in capsys.readouterr().err
    assert main([str(junk), "--out", str(tmp_path / "x.avi")]) == 2
    assert ".mp4 or .gif" in capsys.readouterr().err


def test_a_span_without_truth_is_refused(recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main([str(recording), "--out", str(tmp_path / "x.gif"), "--from", "50000"]) == 2
    assert "no ground truth" in capsys.readouterr().err
