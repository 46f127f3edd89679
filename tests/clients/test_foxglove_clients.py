"""Foxglove's own client libraries read what the mind serves and writes: not our own decoders.

`ws_client.mjs` is @foxglove/ws-protocol's FoxgloveClient against `lida foxglove` on a running
mind; `mcap_decode.mjs` is @mcap/core reading a `lida export --foxglove` file, every message
decoded against its channel's schema (protobuf via the file's descriptors, JSON validated by Ajv
against its JSON Schema), every foxglove.* schema one of @foxglove/schemas'. The packages are
pinned by package-lock.json and installed by `.ci/run` (`npm ci` here); without Node or without
them the tests skip, saying which.
"""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.procs import ROOT, free_port_base, mind_env, stop_gently

pytestmark = pytest.mark.e2e
HERE = Path(__file__).resolve().parent
LIDA = str(Path(sys.executable).with_name("lida"))


@pytest.fixture(scope="module")
def node() -> str:
    found = shutil.which("node")
    if found is None:
        pytest.skip("Node is not installed: Foxglove's client libraries cannot run (https://nodejs.org)")
    if not (HERE / "node_modules" / "@foxglove" / "ws-protocol").is_dir():
        pytest.skip("tests/clients/node_modules is missing: run `npm ci` in tests/clients (.ci/run does)")
    return found


def _node(node: str, script: str, *args: str, timeout: float) -> dict:
    done = subprocess.run([node, str(HERE / script), *args], cwd=HERE, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_mcap_core_decodes_every_message_of_a_foxglove_export_against_its_schema(node, tmp_path):
    from tests.e2e.conftest import run_mind  # noqa: PLC0415 - a lockstep grip of 1,500 ticks

    run = run_mind(tmp_path / "grip", LIDA_STORE=str(tmp_path / "store"))
    assert run.returncode == 0, run.output[-3000:]
    out = tmp_path / "grip-fox.mcap"
    exported = subprocess.run([LIDA, "export", str(run.recording), "--foxglove", str(out)], cwd=ROOT,
                              capture_output=True, text=True, timeout=300)
    assert exported.returncode == 0, exported.stderr
    summary = _node(node, "mcap_decode.mjs", str(out), timeout=300)
    assert summary["failures"] == [] and summary["messages"] == summary["decoded"] > 1000, summary["failures"]
    assert summary["unknownFoxglove"] == []
    names = summary["schemaNames"]
    assert names["/scene"] == "protobuf:foxglove.SceneUpdate" and names["/tf"] == "protobuf:foxglove.FrameTransforms"
    assert names["lida/a1/sim/truth"] == "jsonschema:ground_truth"
    assert {"/scene", "lida/a1/global_workspace/broadcast", "lida/a1/sms/motor"} <= set(summary["byTopic"])


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_foxglove_client_subscribes_to_the_live_bridge_and_decodes_scene_truth_and_broadcast(node, tmp_path):
    env = mind_env(free_port_base(9), LIDA_PACING="realtime", LIDA_TICKS="30000",
                   LIDA_RECORDING=str(tmp_path / "run.mcap"), LIDA_STORE=str(tmp_path / "store"))
    logs = {name: open(tmp_path / f"{name}.log", "w") for name in ("mind", "bridge")}  # noqa: SIM115
    mind = subprocess.Popen([LIDA, "run"], env=env, cwd=ROOT, stdout=logs["mind"], stderr=subprocess.STDOUT,
                            start_new_session=True)
    port = _free_port()
    bridge = subprocess.Popen([LIDA, "foxglove", "--port", str(port)], env=env, cwd=ROOT, stdout=logs["bridge"],
                              stderr=subprocess.STDOUT, start_new_session=True)
    want = ["/scene", "lida/a1/sim/truth", "lida/a1/global_workspace/broadcast"]
    try:
        summary = _node(node, "ws_client.mjs", f"ws://127.0.0.1:{port}", "60", *want, timeout=120)
    finally:
        stop_gently(bridge, timeout=15)
        stop_gently(mind, timeout=30)
        for log in logs.values():
            log.close()
    bridge_log = (tmp_path / "bridge.log").read_text()[-2000:]
    assert summary["subprotocol"] == "foxglove.sdk.v1", summary
    assert summary["failures"] == [], summary["failures"]
    assert set(want) <= set(summary["got"]), (summary["got"], bridge_log)
    topics = {c["topic"]: c for c in summary["advertised"]}
    assert topics["/scene"]["schemaName"] == "foxglove.SceneUpdate"
    assert not any(t.endswith(("/health", "/watermark", "/manifest")) for t in topics)  # only with --all
    scene = summary["samples"]["/scene"]["value"]
    assert {"object_geom", "palm"} <= {entity["id"] for entity in scene["entities"]}
    truth = summary["samples"]["lida/a1/sim/truth"]
    assert truth["value"]["schema"] == "ground_truth"
    assert truth["timestamp"] == truth["value"]["tick"] * 1_000_000  # the simulated clock, in ns
    broadcast = summary["samples"]["lida/a1/global_workspace/broadcast"]["value"]
    assert 0 <= broadcast["body"]["coalition"]["activation"] <= 1
