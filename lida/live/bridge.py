"""`lida foxglove`: stream a running mind to the Foxglove app over foxglove-sdk's WebSocket server.

The bridge only listens: it subscribes `lida/<agent>/**` on a Zenoh session that connects to
the mind's mesh and listens on no port of it (or opens ZENOH_CONFIG's session), and declares no
liveliness token, so the mind neither waits for it nor sees it. Every key becomes a JSON channel
(its schema the registry's composed jsonschema), and the ground truth gives the same /scene,
/tf and /plots/... as `lida export --foxglove` (lida.recordings.foxglove), on the simulated clock
(tick x 1 ms). In the Foxglove app: Open connection, Foxglove WebSocket, ws://HOST:PORT.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import threading
from collections.abc import Callable
from typing import Any

import foxglove
import foxglove.channels as fc
import zenoh

from lida.recordings import foxglove as fx
from lida.recordings.export import to_json
from services.runtime import declarations
from services.runtime.envelope import DecodeError, Message, decode
from services.runtime.schemas import registry
from services.runtime.settings import Settings, SettingsError, from_env
from services.runtime.step import Expander
from services.runtime.stopping import StopFlag
from services.runtime.wiring import wiring
from services.runtime.zenoh_session import open_watcher

log = logging.getLogger("lida.foxglove")
PROCESS = "foxglove"  # not a process of the mind: it listens on no port of the mesh


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lida foxglove", description=__doc__.split("\n\n")[0])
    agent = os.environ.get("LIDA_AGENT") or Settings().agent
    p.add_argument("--agent", default=agent, help="the mind's agent (LIDA_AGENT)")
    p.add_argument("--host", default="127.0.0.1", help="WebSocket address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8765, help="WebSocket port (default 8765; 0: any free one)")
    p.add_argument(
        "--scenario",
        default=os.environ.get("LIDA_SCENARIO") or Settings().scenario,
        help="the mind's scenario, for the world the 3D scene draws (LIDA_SCENARIO)",
    )
    p.add_argument("--no-scene", action="store_true", help="no /scene (no MuJoCo world loaded)")
    p.add_argument("--period", type=int, default=fx.SCENE_PERIOD_TICKS, help="ticks between /scene updates")
    p.add_argument("--all", action="store_true", help="the modules' manifest, watermark and health channels too")
    return p


def settings_for(args: argparse.Namespace) -> Settings:
    """The environment's settings with this command's agent and scenario."""
    return from_env({**os.environ, "LIDA_AGENT": args.agent, "LIDA_SCENARIO": args.scenario})


def scene_pose(settings: Settings) -> Callable[[dict[str, Any]], list[Any]]:
    """Scene.pose of the scenario's world (its [sim] table, as the simulator reads it)."""
    from lida.recordings.scene import Scene  # noqa: PLC0415 - MuJoCo only when a scene is drawn
    from sim.core import SimParams  # noqa: PLC0415

    params = declarations.section(settings.scenario_file(), "sim", SimParams)
    return Scene(params.world, params.robot, params).pose


def open_listening_session(settings: Settings) -> zenoh.Session:
    """A session that connects to every process of the mesh and listens on none of its ports."""
    return open_watcher(settings, PROCESS, wiring(settings.mind_path()).processes)


class Bridge:
    """Zenoh samples in, Foxglove channels out (created the first time a topic is seen)."""

    def __init__(
        self,
        context: foxglove.Context,
        pose: Callable[[dict[str, Any]], list[Any]] | None,
        period: int,
        runtime: bool = False,
    ):
        self.context = context
        self.runtime = runtime  # forward the modules' manifest, watermark and health channels too
        self.scene = fx.SceneSampler(pose, period)
        self.channels: dict[str, Any] = {}
        self.lock = threading.Lock()  # zenoh calls back from its own threads; MuJoCo's pose is not reentrant
        self.counts: dict[str, int] = {}
        self.invalid = 0
        self.expander: Expander | None = None  # step messages go out as the channels they carry, as recorded

    def on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            message = decode(sample.payload.to_bytes(), key)
        except DecodeError:
            self.invalid += 1
            return
        with self.lock:
            if self.expander is None:
                self.expander = Expander(key.rsplit("/", 2)[0])
            for each in self.expander.view(message):
                self.forward(each)

    def forward(self, message: Message) -> None:
        tick = message.tick
        if not self.runtime and fx.is_runtime(message.key):
            plotted = fx.plot(message)  # the modules' lags, from their health
            if plotted is not None:
                self._plot(plotted[0]).log(plotted[1], log_time=fx.ns(tick))
            return
        self._json(message.key, message.schema).log(to_json(message.to_wire()), log_time=fx.ns(tick))
        self._count(message.key)
        if fx.is_truth(message):
            if self.scene.due(tick):
                self._typed(fx.SCENE_TOPIC, fc.SceneUpdateChannel).log(
                    self.scene.update(message.body, tick), log_time=fx.ns(tick)
                )
            tf = fx.transforms(message.body, tick)
            if tf is not None:
                self._typed(fx.TF_TOPIC, fc.FrameTransformsChannel).log(tf, log_time=fx.ns(tick))
        plotted = fx.plot(message)
        if plotted is not None:
            self._plot(plotted[0]).log(plotted[1], log_time=fx.ns(tick))

    def _count(self, topic: str) -> None:
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _json(self, topic: str, schema: str) -> Any:
        if topic not in self.channels:
            data = registry()[schema].json_bytes() if schema in registry() else b"{}"
            self.channels[topic] = foxglove.Channel(
                topic,
                schema=foxglove.Schema(name=schema, encoding="jsonschema", data=data),
                message_encoding="json",
                context=self.context,
            )
        return self.channels[topic]

    def _typed(self, topic: str, kind: Any) -> Any:
        if topic not in self.channels:
            self.channels[topic] = kind(topic, context=self.context)
        self._count(topic)
        return self.channels[topic]

    def _plot(self, topic: str) -> Any:
        if topic not in self.channels:
            self.channels[topic] = foxglove.Channel(topic, schema=fx.PLOT_SCHEMA, context=self.context)
        self._count(topic)
        return self.channels[topic]


def main(argv: list[str] | None = None) -> int:
    """Run the bridge until Ctrl-C or SIGTERM; 0 on a clean stop, 2 on bad settings."""
    args = parser().parse_args(argv)
    logging.basicConfig(level=os.environ.get("LIDA_LOG_LEVEL", "INFO").upper(), stream=sys.stderr)
    try:
        settings = settings_for(args)
        pose = None if args.no_scene else scene_pose(settings)
    except (SettingsError, declarations.DeclarationError) as exc:
        log.error("%s", exc)
        return 2
    stop = StopFlag().install()
    context = foxglove.Context()
    bridge = Bridge(context, pose, args.period, args.all)
    session = open_listening_session(settings)
    try:
        server = foxglove.start_server(name=f"lida {settings.agent}", host=args.host, port=args.port, context=context)
    except RuntimeError as exc:
        session.close()
        log.error("cannot serve on %s:%s: %s", args.host, args.port, exc)
        return 1
    subscriber = session.declare_subscriber(f"{settings.prefix}/**", bridge.on_sample)
    try:
        print(f"lida foxglove: streaming {settings.prefix}/** on ws://{args.host}:{server.port}", flush=True)
        while not stop.wait(0.2):
            pass
    finally:
        subscriber.undeclare()
        session.close()
        server.stop()
    log.info("stopped: %d messages on %d topics", sum(bridge.counts.values()), len(bridge.counts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
