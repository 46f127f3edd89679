"""A taken port stops a module at start with a clear error that says what to set, not a traceback."""

from __future__ import annotations

import socket

import pytest

from tests.support.procs import free_port_base, mind_env, start_module
from tests.support.toy import TOY_MIND


@pytest.mark.e2e
def test_a_module_whose_mesh_port_is_taken_says_what_to_set(tmp_path):
    mind = tmp_path / "mind.toml"
    mind.write_text(TOY_MIND + "\n[recorder]\n")
    base = free_port_base(3)
    with socket.socket() as squatter:  # something else listens on echo's port (base + its place in the mind)
        squatter.bind(("127.0.0.1", base + 1))
        squatter.listen()
        env = mind_env(base, LIDA_MIND=str(mind), LIDA_PACING="lockstep")
        log = tmp_path / "echo.log"
        proc = start_module("echo", "tests.support.toy:EchoCore", env, log)
        code = proc.wait(30)
    text = log.read_text()
    assert code == 2, text
    assert f"port {base + 1} of the loopback mesh" in text and "LIDA_ZENOH_PORT" in text
    assert "Traceback" not in text
