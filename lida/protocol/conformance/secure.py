"""`lida conformance --secure DIR`: the candidate run in the secure profile (deploy/secure/).

Each run gets a router of its own (router.json5 on a free port, access control from mind.toml),
the candidate a client of it with its own certificate (client.json5, `{process}` its name, from
DIR as `lida certs` makes it), and the harness a client showing the routers' certificate: it
stands in for every other process, so it must put on every key, which only `lida-router` may.
So a candidate passes only if it speaks TLS, shows a certificate of the profile's CA, and keeps
to what its own certificate allows.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import zenoh

from lida.deploy.certs import make, profile, tls_client
from services.runtime.paths import ROOT
from services.runtime.wiring import wiring
from services.runtime.zenoh_session import free_port_base

ROUTER_START_S = 60.0


def certificates(folder: Path) -> Path:
    """`folder`, holding the profile's certificates for this checkout's mind (made there if it has no CA)."""
    if not (folder / "ca.pem").is_file() or not all((folder / f"{p}.pem").is_file() for p in wiring().processes):
        make(folder, wiring(), [])
    return folder


class SecureRouter:
    """One run's router of the secure profile, and the two client configs that reach it."""

    def __init__(self, certs: Path, folder: Path) -> None:
        self.certs, self.port = certs, free_port_base(1)
        folder.mkdir(parents=True, exist_ok=True)
        router = profile("router.json5", folder, certs, self.port)
        self.candidate_config = profile("client.json5", folder, certs, self.port)
        self.log = folder / "router.log"
        with open(self.log, "wb") as out:
            self.proc = subprocess.Popen([sys.executable, "-m", "lida.deploy.router", str(router), "--mind",
                                          str(ROOT / "mind.toml")], cwd=ROOT, stdout=out, stderr=subprocess.STDOUT)
        self._wait_routing()

    def _wait_routing(self) -> None:
        deadline = time.monotonic() + ROUTER_START_S
        while time.monotonic() < deadline and self.proc.poll() is None:
            if "lida.deploy.router: routing with" in self.log.read_text(errors="replace"):
                return
            time.sleep(0.1)
        self.close()
        raise RuntimeError(f"the conformance run's router did not start:\n{self.log.read_text()[-2000:]}")

    def harness_config(self) -> zenoh.Config:
        """A client of this router showing the routers' certificate (CN lida-router: every key)."""
        return tls_client(self.port, self.certs, "router")

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
