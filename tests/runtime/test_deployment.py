"""ZENOH_CONFIG replaces the loopback mesh: the toy mind runs with one config file per 'machine'."""

from __future__ import annotations

import time

from services.runtime.settings import from_env
from tests.support.listener import Listener
from tests.support.procs import free_port_base, mind_env, start_module, stop_all
from tests.support.toy import TOY_MIND


def test_processes_open_their_sessions_from_zenoh_config(tmp_path):
    mind = tmp_path / "mind.toml"
    mind.write_text(TOY_MIND + "\n[recorder]\n")
    port = free_port_base(1)
    hub = tmp_path / "hub.json5"
    hub.write_text(
        '{ mode: "peer", listen: { endpoints: ["tcp/127.0.0.1:' + str(port) + '"] }, '
        'scouting: { multicast: { enabled: false } } }'
    )
    spoke = tmp_path / "spoke.json5"
    spoke.write_text(
        '{ mode: "peer", connect: { endpoints: ["tcp/127.0.0.1:' + str(port) + '"] }, '
        'scouting: { multicast: { enabled: false } } }'
    )
    # LIDA_ZENOH_PORT points at nothing: only the config files can connect these processes.
    common = {"LIDA_MIND": str(mind), "LIDA_PACING": "lockstep", "LIDA_TICKS": "100"}
    env_hub = mind_env(free_port_base(3), ZENOH_CONFIG=str(hub), **common)
    env_spoke = mind_env(free_port_base(3), ZENOH_CONFIG=str(spoke), **common)
    listener = Listener(from_env(env_spoke), ["tick", "echo", "recorder"])
    procs = [
        start_module("tick", "tests.support.toy:TickCore", env_hub, tmp_path / "tick.log"),
        start_module("echo", "tests.support.toy:EchoCore", env_spoke, tmp_path / "echo.log"),
    ]
    try:
        procs[0].wait(60)
    finally:
        codes = stop_all(procs)
        listener.close()
    assert codes == [0, 0], (tmp_path / "tick.log").read_text() + (tmp_path / "echo.log").read_text()
    echoes = [m for m in listener.messages if m.key.endswith("/echo/echo")]
    assert [m.body["values"]["n"] for m in echoes] == [float(t) for t in range(0, 100, 5)]


def test_sigterm_and_sigint_close_a_module_well_inside_five_seconds(tmp_path):
    import signal

    mind = tmp_path / "mind.toml"
    mind.write_text(TOY_MIND + "\n[recorder]\n")
    env = mind_env(free_port_base(4), LIDA_MIND=str(mind), LIDA_PACING="realtime", LIDA_TICKS="0")
    listener = Listener(from_env(env), ["tick", "echo", "recorder"])
    procs = [
        start_module("tick", "tests.support.toy:TickCore", env, tmp_path / "tick.log"),
        start_module("echo", "tests.support.toy:EchoCore", env, tmp_path / "echo.log"),
    ]
    try:
        assert listener.wait_for(lambda: len(listener.on("/echo/echo")) > 5, 30)
        for proc, sig in zip(procs, (signal.SIGTERM, signal.SIGINT), strict=True):
            start = time.monotonic()
            proc.send_signal(sig)
            assert proc.wait(5) == 0
            assert time.monotonic() - start < 4.5  # inside honcho's 5 s before SIGKILL
    finally:
        stop_all(procs)
        listener.close()


def test_process_in_a_zenoh_config_file_is_the_reading_process_s_name(tmp_path):
    """One client file for every process, each showing its own certificate (deploy/secure/client.json5)."""
    import json

    from services.runtime.zenoh_session import SessionError, from_file

    path = tmp_path / "client.json5"
    path.write_text('{ mode: "client", transport: { link: { tls: { connect_certificate: "certs/{process}.pem" } } } }')
    key = "transport/link/tls/connect_certificate"
    tls = {p: json.loads(from_file(str(path), p).get_json(key)) for p in ("sim", "sms")}
    assert tls == {"sim": "certs/sim.pem", "sms": "certs/sms.pem"}
    try:
        from_file(str(tmp_path / "missing.json5"), "sim")
    except SessionError as exc:
        assert "missing.json5" in str(exc)
    else:
        raise AssertionError("a missing ZENOH_CONFIG file was not named")
