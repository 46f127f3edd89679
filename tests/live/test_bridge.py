"""`lida foxglove`: a Foxglove WebSocket client receives the scene and the cognitive channels of a running mind.

The bridge must not disturb the mind: it declares no liveliness token, listens on no Zenoh port
(only its WebSocket one), and the mind runs to its end tick and exits 0.
"""

from __future__ import annotations

import asyncio
import base64
import json
import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import websockets
import zenoh

from lida.recordings.foxglove import is_runtime
from services.runtime.settings import from_env
from services.runtime.wiring import wiring
from services.runtime.zenoh_session import config
from tests.recordings.test_foxglove_export import Protobuf
from tests.support.procs import ROOT, free_port_base, mind_env, stop_gently

pytestmark = pytest.mark.e2e
LIDA = str(Path(sys.executable).with_name("lida"))
#: foxglove-sdk 0.30 speaks the protocol as "foxglove.sdk.v1"; the Foxglove app also offers the older name.
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 0x01


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


async def _connect(url: str, deadline: float) -> Any:
    while True:
        try:
            return await websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None)
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.2)


async def receive(url: str, want: set[str], timeout: float) -> dict[str, list[tuple[int, bytes, dict]]]:
    """Subscribe every advertised channel; (timestamp, payload, channel) per topic until each of `want` came."""
    deadline = time.monotonic() + timeout
    ws = await _connect(url, deadline)
    got: dict[str, list[tuple[int, bytes, dict]]] = {}
    subscriptions: dict[int, dict] = {}
    try:
        assert ws.subprotocol in SUBPROTOCOLS
        while not want <= set(got) and time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=1.0)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                op = json.loads(frame)
                if op.get("op") == "advertise":
                    for channel in op["channels"]:
                        subscriptions[channel["id"]] = channel
                    subs = [{"id": channel["id"], "channelId": channel["id"]} for channel in op["channels"]]
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif frame[0] == MESSAGE_DATA:
                sub, stamp = struct.unpack_from("<IQ", frame, 1)
                channel = subscriptions[sub]
                got.setdefault(channel["topic"], []).append((stamp, bytes(frame[13:]), channel))
    finally:
        await ws.close()
    return got


def listening_ports(pid: int) -> set[int]:
    """The TCP ports process `pid` listens on (its sockets' inodes among /proc/net/tcp*'s LISTEN rows)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    ports = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for row in Path(table).read_text().splitlines()[1:]:
            cols = row.split()
            if cols[3] == "0A" and cols[9] in inodes:
                ports.add(int(cols[1].rsplit(":", 1)[1], 16))
    return ports


def alive_tokens(env: dict[str, str]) -> set[str]:
    """The liveliness tokens of the mind's key space, asked from a session that listens on nothing."""
    settings = from_env(env)
    session = zenoh.open(config(settings, "probe", [*wiring(settings.mind_path()).names, "recorder"]))
    try:
        time.sleep(1.0)
        replies = session.liveliness().get(f"{settings.prefix}/alive/**", timeout=3.0)
        return {str(reply.ok.key_expr) for reply in replies if reply.ok is not None}
    finally:
        session.close()


def test_a_websocket_client_receives_the_scene_and_the_cognitive_channels(tmp_path: Path) -> None:
    env = mind_env(
        free_port_base(9),
        LIDA_PACING="realtime",
        LIDA_TICKS="30000",  # 30 s: raw channels are not kept for a late client, so the mind must outlast a slow start
        LIDA_RECORDING=str(tmp_path / "run.mcap"),
        LIDA_STORE=str(tmp_path / "store"),
    )
    mind_log, bridge_log = open(tmp_path / "mind.log", "w"), open(tmp_path / "bridge.log", "w")  # noqa: SIM115
    mind = subprocess.Popen(
        [LIDA, "run"], env=env, cwd=ROOT, stdout=mind_log, stderr=subprocess.STDOUT, start_new_session=True
    )
    port = _free_port()
    bridge = subprocess.Popen(
        [LIDA, "foxglove", "--port", str(port)],
        env=env,
        cwd=ROOT,
        stdout=bridge_log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        want = {"/scene", "lida/a1/sim/truth", "lida/a1/global_workspace/broadcast"}
        got = asyncio.run(receive(f"ws://127.0.0.1:{port}", want, timeout=60))
        assert want <= set(got), (sorted(got), (tmp_path / "bridge.log").read_text()[-2000:])
        assert not any(is_runtime(t) for t in got), sorted(got)  # manifests, watermarks, health: only with --all
        assert listening_ports(bridge.pid) == {port}
        tokens = alive_tokens(env)
        assert tokens and not any("foxglove" in t for t in tokens), tokens
        assert mind.poll() is None
    finally:
        bridge_rc = stop_gently(bridge, timeout=15)
        try:
            mind_rc = mind.wait(timeout=120)
        except subprocess.TimeoutExpired:
            mind_rc = stop_gently(mind)
        mind_log.close()
        bridge_log.close()
    assert bridge_rc == 0, (tmp_path / "bridge.log").read_text()[-2000:]
    assert mind_rc == 0, (tmp_path / "mind.log").read_text()[-3000:]

    stamp, payload, channel = got["/scene"][0]
    assert (channel["encoding"], channel["schemaName"]) == ("protobuf", "foxglove.SceneUpdate")
    scene = Protobuf(base64.b64decode(channel["schema"])).decode(channel["schemaName"], payload)
    ids = {entity["id"] for entity in scene["entities"]}
    assert {"object_geom", "palm", "finger_left_pad", "finger_right_pad"} <= ids
    truth_stamp, truth, truth_channel = got["lida/a1/sim/truth"][0]
    assert truth_channel["encoding"] == "json" and truth_channel["schemaEncoding"] == "jsonschema"
    envelope = json.loads(truth)
    assert envelope["schema"] == "ground_truth" and truth_stamp == envelope["tick"] * 1_000_000
    broadcast = json.loads(got["lida/a1/global_workspace/broadcast"][0][1])
    assert 0 <= broadcast["body"]["coalition"]["activation"] <= 1
    assert stamp % 1_000_000 == 0  # on the simulated clock: whole ticks
