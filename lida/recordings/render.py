"""`lida render FILE.mcap --out run.mp4`: a picture of a recorded run, frame by frame on simulated time.

Each frame poses the recording's world (``lida.recordings.scene.Scene``) at the ground truth of its tick
and draws it, with the tick and simulated time, the current conscious content (the winning
coalition of the last ``global_workspace/broadcast``), the last behavior ``procedural`` selected
and, in the arm's worlds, the aperture and whether the object is held or lifted.

Two renderers: MuJoCo's own offscreen renderer (``mujoco``), given an OpenGL context by EGL or,
failing that, OSMesa (headless, no display needed), seen from the world's camera; and a plain
drawing with matplotlib's Agg backend (``plain``), the geoms' silhouettes projected on a side
view (x-z) for the arm or a top view (x-y) for the push and finger worlds, which needs no GL at
all. ``auto`` tries MuJoCo's and falls back to the plain drawing when no GL context can be had.

MP4 goes through imageio-ffmpeg (its own ffmpeg binary), GIF through Pillow.
"""

from __future__ import annotations

import argparse
import bisect
import importlib
import os
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lida.recordings.reader import read
from lida.recordings.scene import Geom, Scene, SceneError

RENDERERS = ("auto", "mujoco", "plain")
FORMATS = (".mp4", ".gif")
#: GL platforms MuJoCo can render offscreen with on a headless Linux machine, in the order tried.
GL_BACKENDS = ("egl", "osmesa")


class RenderError(Exception):
    """A recording that cannot be drawn, or an output that cannot be written (exit 2)."""


# ---------------------------------------------------------------------- the recording
@dataclass
class Timeline:
    """What the frames show, by tick: ground truth, conscious contents and behaviors."""

    truths: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    broadcasts: list[tuple[int, str]] = field(default_factory=list)
    behaviors: list[tuple[int, str]] = field(default_factory=list)

    def at(self, series: list[tuple[int, Any]], tick: int) -> Any:
        """The latest entry of ``series`` at or before ``tick`` (None before the first)."""
        i = bisect.bisect_right(series, tick, key=lambda e: e[0]) - 1
        return series[i][1] if i >= 0 else None


def conscious_text(body: dict[str, Any]) -> str:
    """A broadcast's winning content: the attention codelet and the nodes of its coalition."""
    coalition = body.get("coalition") or {}
    nodes = [str(n.get("id", "?")) for n in coalition.get("nodes") or [] if isinstance(n, dict)]
    codelet = coalition.get("codelet")
    text = ", ".join(nodes) or "(nothing)"
    return f"{text}  [{codelet}]" if codelet else text


def behavior_text(body: dict[str, Any]) -> str:
    """A selected behavior: its action (and scheme when it differs)."""
    action = body.get("action") or body.get("id") or "?"
    scheme = body.get("scheme")
    return f"{action} ({scheme})" if scheme and scheme != action else str(action)


def timeline(path: str | os.PathLike[str]) -> Timeline:
    """Read the recording's truth, broadcasts and behaviors, sorted by tick (a cut-short file too)."""
    out = Timeline()
    for rec in read(path, tolerate_truncation=True):
        topic, msg = rec.topic, rec.message
        if topic.endswith("/sim/truth"):
            out.truths.append((msg.tick, msg.body))
        elif topic.endswith("/global_workspace/broadcast"):
            out.broadcasts.append((msg.tick, conscious_text(msg.body)))
        elif topic.endswith("/procedural/behavior"):
            out.behaviors.append((msg.tick, behavior_text(msg.body)))
    for series in (out.truths, out.broadcasts, out.behaviors):
        series.sort(key=lambda e: e[0])
    return out


def frame_ticks(line: Timeline, fps: float, tick_s: float, start: int | None, stop: int | None) -> list[int]:
    """The ticks the frames show: every 1/fps simulated seconds from start to stop (truth's span by default)."""
    if not line.truths:
        raise RenderError("the recording holds no sim/truth messages: nothing to draw")
    first, last = line.truths[0][0], line.truths[-1][0]
    lo = first if start is None else max(start, first)
    hi = last if stop is None else min(stop, last)
    if hi < lo:
        raise RenderError(f"no ground truth between ticks {start} and {stop} (the recording has {first}-{last})")
    step = max(1.0 / (fps * tick_s), 1e-9)
    n = int((hi - lo) / step) + 1
    return [lo + round(k * step) for k in range(n)]


def caption(scene: Scene, line: Timeline, tick: int, tick_s: float) -> list[str]:
    """The lines written on a frame."""
    truth = line.at(line.truths, tick) or {}
    lines = [f"tick {tick}   t = {tick * tick_s:.3f} s"]
    lines.append("conscious: " + (line.at(line.broadcasts, tick) or "-"))
    lines.append("behavior: " + (line.at(line.behaviors, tick) or "-"))
    if scene.robot == "arm":
        state = []
        if truth.get("aperture") is not None:
            state.append(f"aperture {1000 * float(truth['aperture']):.1f} mm")
        if truth.get("object") is None:
            state.append("no object")
        else:
            held = "held" if truth.get("object_held") else "on support"
            state.append("lifted" if truth.get("object_lifted") else held)
        if "trial" in truth:
            state.append(f"trial {truth['trial']}")
        lines.append("   ".join(state))
    elif scene.robot == "finger" and "phase" in truth:
        lines.append(f"trial {truth.get('trial')}   {truth.get('phase')}   target {truth.get('target')}")
    elif "trial" in truth:
        lines.append(f"trial {truth['trial']}")
    return lines


# ---------------------------------------------------------------------- the renderers
class MujocoRenderer:
    """MuJoCo's offscreen renderer (mjr_render into an offscreen buffer) in an EGL or OSMesa context.

    The context comes from ``mujoco.egl`` / ``mujoco.osmesa`` directly rather than through
    ``mujoco.Renderer``: that one takes its platform from MUJOCO_GL as it was when mujoco was
    first imported, and this process may have imported mujoco long before rendering.
    """

    name = "mujoco"

    def __init__(self, scene: Scene, width: int, height: int) -> None:
        import mujoco

        self.scene, self.width, self.height = scene, width, height
        m = scene.model
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
        self.backend, self._gl = _gl_context(width, height)
        try:
            self._con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_100)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
            self._scn = mujoco.MjvScene(m, maxgeom=max(1000, 2 * m.ngeom))
            self._opt = mujoco.MjvOption()
            self._cam = _camera(scene)
            self._viewport = mujoco.MjrRect(0, 0, width, height)
            self._rgb = np.zeros((height, width, 3), dtype=np.uint8)
            self.draw()  # fail here, not halfway through the frames
        except Exception:
            self.close()
            raise

    def draw(self) -> np.ndarray:
        import mujoco

        self._gl.make_current()
        mujoco.mjv_updateScene(self.scene.model, self.scene.data, self._opt, None, self._cam,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scn)
        mujoco.mjr_render(self._viewport, self._scn, self._con)
        mujoco.mjr_readPixels(self._rgb, None, self._viewport, self._con)
        return np.flipud(self._rgb).copy()

    def close(self) -> None:
        con = getattr(self, "_con", None)
        if con is not None:
            con.free()
            self._con = None
        gl = getattr(self, "_gl", None)
        if gl is not None:
            gl.free()
            self._gl = None


def _gl_context(width: int, height: int) -> tuple[str, Any]:
    """An offscreen GL context, current: MUJOCO_GL's platform if it names egl or osmesa, else egl then osmesa.

    PyOpenGL binds one platform per process, so once one is imported the other cannot be tried here.
    """
    wanted = os.environ.get("MUJOCO_GL", "").lower()
    order = [wanted] if wanted in GL_BACKENDS else list(GL_BACKENDS)
    bound = os.environ.get("PYOPENGL_PLATFORM", "").lower()
    if bound in GL_BACKENDS and "OpenGL" in sys.modules:
        order = [bound]
    failures = []
    for backend in order:
        try:
            module = importlib.import_module(f"mujoco.{backend}")
            ctx = module.GLContext(width, height)
            ctx.make_current()
            return backend, ctx
        except Exception as exc:  # ImportError, OSError, a GL error: no context from this platform
            failures.append(f"{backend}: {type(exc).__name__}: {exc}")
    raise RenderError("no OpenGL context for MuJoCo's renderer (" + "; ".join(failures) + ")")


def _camera(scene: Scene) -> Any:
    """The world's camera (the arm's "side", the push arena's "top"), else a free one over the finger's screen."""
    import mujoco

    cam = mujoco.MjvCamera()
    for name in ("side", "top"):
        cid = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_CAMERA, name)
        if cid >= 0:
            cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            cam.fixedcamid = cid
            return cam
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (0.0, 0.0, 0.0)
    cam.distance, cam.azimuth, cam.elevation = 0.45, 90.0, -90.0
    return cam


#: Plain views: which world axes go across and up the picture, the centre and the width shown (m).
_VIEWS: dict[str, tuple[int, int, tuple[float, float], float]] = {
    "arm": (0, 2, (0.08, 0.2), 0.8),
    "wheeled": (0, 1, (0.0, 0.0), 1.8),
    "finger": (0, 1, (0.0, 0.0), 0.3),
}


class PlainRenderer:
    """The geoms' silhouettes with matplotlib (Agg): each geom's surface points projected, their hull filled.

    Side view x-z for the arm (looking along +y, far geoms first), top view x-y for the push and
    finger worlds (lowest first). A plane is drawn as the ground (side) or its rectangle (top).
    """

    name = "plain"
    backend = "matplotlib"

    def __init__(self, scene: Scene, width: int, height: int) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.scene, self.width, self.height = scene, width, height
        self.u, self.v, centre, span = _VIEWS.get(scene.robot, _VIEWS["arm"])
        self.depth = 3 - self.u - self.v
        self.fig = Figure(figsize=(width / 100, height / 100), dpi=100)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.fig.add_axes((0, 0, 1, 1))
        ax.set_axis_off()
        ax.set_xlim(centre[0] - span / 2, centre[0] + span / 2)
        half_v = span / 2 * height / width
        ax.set_ylim(centre[1] - half_v, centre[1] + half_v)
        ax.set_facecolor((0.92, 0.95, 1.0))
        self.fig.patch.set_facecolor((0.92, 0.95, 1.0) if self.v == 2 else (0.3, 0.3, 0.3))
        self.ax = ax
        self._patches: dict[str, Any] = {}
        self._limits = (ax.get_xlim(), ax.get_ylim())

    def draw(self) -> np.ndarray:
        from matplotlib.patches import Polygon

        geoms = self.scene.geoms()
        shown = set()
        side = self.v == 2
        key = (lambda g: -g.pos[1]) if side else (lambda g: g.pos[2])
        for order, g in enumerate(sorted(geoms, key=key)):
            xy = self._outline(g)
            if xy is None:
                continue
            patch = self._patches.get(g.name)
            if patch is None:
                patch = Polygon(xy, closed=True, linewidth=0.5)
                patch.set_facecolor(g.rgba[:3])
                patch.set_edgecolor(tuple(0.6 * c for c in g.rgba[:3]))
                patch.set_alpha(g.rgba[3])
                self.ax.add_patch(patch)
                self._patches[g.name] = patch
            else:
                patch.set_xy(xy)
            patch.set_zorder(order)
            patch.set_visible(True)
            shown.add(g.name)
        for name, patch in self._patches.items():
            if name not in shown:
                patch.set_visible(False)
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def _outline(self, g: Geom) -> np.ndarray | None:
        """The geom's silhouette in the view (a polygon, n x 2)."""
        (x0, x1), (y0, y1) = self._limits
        if g.kind == "plane":
            if self.v == 2:  # the ground, below the plane's height
                z = g.pos[2]
                return np.array([[x0 - 1, z], [x1 + 1, z], [x1 + 1, y0 - 1], [x0 - 1, y0 - 1]])
            sx = g.size[0] or (x1 - x0)
            sy = g.size[1] or (y1 - y0)
            local = np.array([[-sx, -sy, 0], [sx, -sy, 0], [sx, sy, 0], [-sx, sy, 0]])
        else:
            local = _surface_points(g)
        world = local @ _rotation(g.quat).T + np.array(g.pos)
        points = world[:, [self.u, self.v]]
        return _hull(points)

    def close(self) -> None:
        self.fig.clear()


_RING = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)


def _surface_points(g: Geom) -> np.ndarray:
    """Points on the geom's surface in its own frame (enough for the hull of its projection)."""
    s = g.size
    if g.kind == "box":
        return np.array([[a * s[0], b * s[1], c * s[2]] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)])
    sphere = _sphere_points()
    if g.kind == "sphere":
        return sphere * s[0]
    if g.kind == "ellipsoid":
        return sphere * np.array(s[:3])
    if g.kind == "capsule":
        ends = [sphere * s[0] + (0, 0, h) for h in (-s[1], s[1])]
        return np.vstack(ends)
    if g.kind == "cylinder":
        ring = np.stack([np.cos(_RING) * s[0], np.sin(_RING) * s[0], np.zeros_like(_RING)], axis=1)
        return np.vstack([ring + (0, 0, -s[1]), ring + (0, 0, s[1])])
    # meshes and the rest: their bounding box (MuJoCo's geom_size of a mesh is that box's half-extents)
    return np.array([[a * s[0], b * s[1], c * s[2]] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)])


def _sphere_points() -> np.ndarray:
    lat = np.linspace(-np.pi / 2, np.pi / 2, 9)
    pts = [[np.cos(a) * np.cos(b), np.cos(a) * np.sin(b), np.sin(a)] for a in lat for b in _RING]
    return np.array(pts)


def _rotation(quat: Sequence[float]) -> np.ndarray:
    w, x, y, z = quat
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (Andrew's monotone chain) of 2-D points, counter-clockwise."""
    pts = sorted({(round(float(p[0]), 9), round(float(p[1]), 9)) for p in points})
    if len(pts) < 3:
        return np.array(pts + pts[:1] * (3 - len(pts)))

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def make_renderer(scene: Scene, width: int, height: int, which: str = "auto") -> MujocoRenderer | PlainRenderer:
    """The renderer asked for; ``auto``: MuJoCo's when a GL context can be had, else the plain drawing."""
    if which not in RENDERERS:
        raise RenderError(f"--renderer: expected one of {', '.join(RENDERERS)}, got {which!r}")
    if which == "plain":
        return PlainRenderer(scene, width, height)
    try:
        return MujocoRenderer(scene, width, height)
    except Exception as exc:
        if which == "mujoco":
            raise RenderError(f"MuJoCo's renderer: {exc}") from None
        print(f"lida render: MuJoCo's renderer is not available here ({exc}); drawing plainly", file=sys.stderr)
        return PlainRenderer(scene, width, height)


# ---------------------------------------------------------------------- captions and output
def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType's scalable default font
        return ImageFont.load_default()


def overlay(frame: np.ndarray, lines: list[str]) -> Any:
    """The frame as a PIL image with ``lines`` written on a dimmed band at its top."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(frame).convert("RGBA")
    size = max(9, image.height // 26)
    font = _font(size)
    band = Image.new("RGBA", image.size, (0, 0, 0, 0))
    draw = ImageDraw.Draw(band)
    pad = max(2, size // 4)
    draw.rectangle((0, 0, image.width, pad + len(lines) * (size + pad)), fill=(0, 0, 0, 140))
    for i, text in enumerate(lines):
        draw.text((pad, pad + i * (size + pad)), text, fill=(255, 255, 255, 255), font=font)
    return Image.alpha_composite(image, band).convert("RGB")


@dataclass(frozen=True)
class Rendered:
    """What ``render`` wrote."""

    out: Path
    frames: int
    size: tuple[int, int]
    renderer: str  # "mujoco (egl)", "mujoco (osmesa)" or "plain (matplotlib)"
    seconds: float  # simulated time covered


def frames(
    path: str | os.PathLike[str], *, fps: float = 25.0, start: int | None = None, stop: int | None = None,
    size: tuple[int, int] = (640, 480), renderer: str = "auto", progress: bool = False,
) -> tuple[Iterator[Any], int, str, float]:
    """The captioned frames (PIL images) of a recording, their count, the renderer's name, the time covered."""
    if not Path(path).is_file():
        raise RenderError(f"{path}: no such file")
    try:
        scene = Scene.from_recording(path)
        line = timeline(path)
    except (SceneError, RenderError) as exc:
        raise RenderError(str(exc)) from None
    except Exception as exc:  # not an MCAP file, a damaged one...
        raise RenderError(f"{path}: cannot read the recording: {exc}") from None
    if fps <= 0:
        raise RenderError(f"--fps: expected a number > 0, got {fps}")
    tick_s = float(scene.model.opt.timestep)
    ticks = frame_ticks(line, fps, tick_s, start, stop)
    width, height = size
    drawer = make_renderer(scene, width, height, renderer)
    name = f"{drawer.name} ({drawer.backend})"

    def generate() -> Iterator[Any]:
        started = time.monotonic()
        every = max(1, len(ticks) // 10)
        try:
            for k, tick in enumerate(ticks):
                scene.pose(line.at(line.truths, tick))
                yield overlay(drawer.draw(), caption(scene, line, tick, tick_s))
                if progress and len(ticks) >= 50 and (k + 1) % every == 0:
                    print(f"  {k + 1}/{len(ticks)} frames ({time.monotonic() - started:.1f} s)", file=sys.stderr,
                          flush=True)
        finally:
            drawer.close()

    return generate(), len(ticks), name, (ticks[-1] - ticks[0]) * tick_s


def render(
    path: str | os.PathLike[str], out: str | os.PathLike[str], *, fps: float = 25.0, start: int | None = None,
    stop: int | None = None, size: tuple[int, int] = (640, 480), renderer: str = "auto", progress: bool = False,
    colors: int = 256,
) -> Rendered:
    """Draw the recording at ``path`` into ``out`` (.mp4 or .gif); ``colors``: a GIF's palette size."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise RenderError(f"--out: expected a file ending in {' or '.join(FORMATS)}, got {out.name!r}")
    width, height = size
    if width < 16 or height < 16:
        raise RenderError(f"--size: expected at least 16x16, got {width}x{height}")
    if suffix == ".mp4":  # yuv420p wants even sides
        width, height = width + width % 2, height + height % 2
    images, count, name, seconds = frames(path, fps=fps, start=start, stop=stop, size=(width, height),
                                          renderer=renderer, progress=progress)
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        _write_gif(images, out, fps, colors)
    else:
        _write_mp4(images, out, fps, (width, height))
    return Rendered(out, count, (width, height), name, seconds)


def _write_gif(images: Iterator[Any], out: Path, fps: float, colors: int) -> None:
    from PIL import Image

    frames_ = [im.quantize(colors=colors, method=Image.Quantize.MEDIANCUT) for im in images]
    duration = max(20, round(1000.0 / fps))
    frames_[0].save(out, save_all=True, append_images=frames_[1:], duration=duration, loop=0, optimize=True)


def _write_mp4(images: Iterator[Any], out: Path, fps: float, size: tuple[int, int]) -> None:
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(str(out), size, fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                         macro_block_size=1, quality=7, ffmpeg_log_level="error")
    writer.send(None)
    try:
        for im in images:
            writer.send(np.ascontiguousarray(np.asarray(im)).tobytes())
    finally:
        writer.close()


# ---------------------------------------------------------------------- trials (for the experiments)
def trial_span(path: str | os.PathLike[str], index: int = 0) -> tuple[int, int] | None:
    """The first and last tick whose truth has ``trial == index`` (None: no such trial in the recording)."""
    ticks = [tick for tick, truth in timeline(path).truths if truth.get("trial") == index]
    return (ticks[0], ticks[-1]) if ticks else None


def trial_gif(
    recording: str | os.PathLike[str], out: str | os.PathLike[str], span: tuple[int, int] | None = None,
    *, max_frames: int = 30, fps: float = 10.0, size: tuple[int, int] = (256, 192), renderer: str = "plain",
) -> Rendered | None:
    """One example trial as a small GIF (at most ``max_frames``, played at simulated speed); None if it failed.

    ``span`` (ticks) defaults to the recording's trial 0. A failure is reported, never raised: the
    picture is an illustration, the experiment's results do not depend on it.
    """
    try:
        span = span or trial_span(recording, 0)
        if span is None:
            raise RenderError("no trial 0 in its ground truth")
        tick_s = 0.001
        seconds = max((span[1] - span[0]) * tick_s, tick_s)
        fps = min(fps, max_frames / seconds)
        done = render(recording, out, fps=fps, start=span[0], stop=span[1], size=size, renderer=renderer,
                      colors=64)
    except Exception as exc:
        print(f"(no trial picture {Path(out).name}: {exc})", flush=True)
        return None
    return done


# ---------------------------------------------------------------------- the command
def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text!r}") from None
    return w, h


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lida render", description=__doc__.split("\n")[0].split(": ", 1)[1])
    p.add_argument("file", metavar="FILE", help="a recording (.mcap) made by the recorder")
    p.add_argument("--out", help="the picture: .mp4 or .gif (default: FILE with .mp4)")
    p.add_argument("--fps", type=float, default=25.0, help="frames per simulated second (default 25)")
    p.add_argument("--from", dest="start", type=int, help="first tick drawn (default: the first ground truth)")
    p.add_argument("--to", dest="stop", type=int, help="last tick drawn (default: the last ground truth)")
    p.add_argument("--size", type=_size, default=(640, 480), help="WIDTHxHEIGHT in pixels (default 640x480)")
    p.add_argument("--renderer", choices=RENDERERS, default="auto",
                   help="mujoco (EGL or OSMesa offscreen), plain (matplotlib), auto: mujoco, else plain")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    out = Path(args.out) if args.out else Path(args.file).with_suffix(".mp4")
    started = time.monotonic()
    try:
        done = render(args.file, out, fps=args.fps, start=args.start, stop=args.stop, size=args.size,
                      renderer=args.renderer, progress=True)
    except RenderError as exc:
        print(f"lida render: {exc}", file=sys.stderr)
        return 2
    kib = done.out.stat().st_size / 1024
    print(f"{done.out}: {done.frames} frames, {done.size[0]}x{done.size[1]}, {done.seconds:.2f} s of simulated time, "
          f"{kib:.0f} KiB, {done.renderer}, in {time.monotonic() - started:.1f} s")
    return 0
