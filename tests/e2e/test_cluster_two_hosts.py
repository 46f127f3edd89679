"""An experiment across two hosts: a Dask scheduler and one worker on host A, a second worker on host B.

The hosts are two network namespaces joined by a veth pair (as in test_several_machines.py): each has
its own loopback, so each worker's minds are on a network of their own, and what crosses between the
hosts is Dask's traffic (tasks, and the runs' files sent back to the client on A). The quick grip
experiment, run from host A, gives the table it gives on one host.

Recipes run: docs/cluster.md's three (`dask scheduler`, `dask worker`, `lida experiment grip --quick
--cluster`), with host A's address for SCHEDULER.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.e2e.test_several_machines import two_hosts
from tests.support.procs import ROOT, free_port_base

pytestmark = pytest.mark.e2e

BIN = Path(sys.executable).parent


def _in(host: str, args: list[str], log: Path) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if not k.startswith("LIDA_") and k != "ZENOH_CONFIG"}
    return subprocess.Popen(
        ["ip", "netns", "exec", host, *args],
        cwd=ROOT,
        env=env,
        stdout=log.open("wb"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def _workers_on(address: str, host: str, count: int, log: Path) -> None:
    """Wait until the scheduler (asked from `host`) has `count` workers."""
    probe = (
        f"from distributed import Client; c = Client({address!r}, timeout=60); "
        f"c.wait_for_workers({count}, timeout=90); print(sorted(c.scheduler_info()['workers']))"
    )
    done = subprocess.run(
        ["ip", "netns", "exec", host, sys.executable, "-c", probe],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=180,
    )
    log.write_text(done.stdout + done.stderr)
    assert done.returncode == 0, done.stderr[-2000:]


def test_the_quick_grip_experiment_across_two_hosts_gives_the_one_host_table(tmp_path):
    with two_hosts() as hosts:
        address = f"tcp://{hosts.address_a}:8786"
        dask = str(BIN / "dask")
        procs = [
            _in(hosts.a, [dask, "scheduler", "--port", "8786"], tmp_path / "scheduler.log"),
        ]
        try:
            time.sleep(1.0)
            procs += [
                _in(host, [dask, "worker", address, "--nthreads", "1"], tmp_path / f"worker-{k}.log")
                for k, host in enumerate((hosts.a, hosts.b))
            ]
            _workers_on(address, hosts.a, 2, tmp_path / "workers.log")
            lida = str(BIN / "lida")
            remote = tmp_path / "remote"
            run = subprocess.run(
                [
                    "ip",
                    "netns",
                    "exec",
                    hosts.a,
                    lida,
                    "experiment",
                    "grip",
                    "--quick",
                    "--quiet",
                    "--out",
                    str(remote),
                    "--cluster",
                    address,
                ],
                cwd=ROOT,
                capture_output=True,
                text=True,
                timeout=900,
            )
            assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
        finally:
            for proc in procs:
                if proc.poll() is None:
                    os.killpg(proc.pid, signal.SIGKILL)
    workers = json.loads((remote / "workers.json").read_text())
    address_b = hosts.address_a.rsplit(".", 1)[0] + ".2"
    assert {w.split("//")[1].split(":")[0] for w in workers.values()} == {hosts.address_a, address_b}, workers
    here = tmp_path / "here"
    local = subprocess.run(
        [
            str(BIN / "lida"),
            "experiment",
            "grip",
            "--quick",
            "--quiet",
            "--out",
            str(here),
            "--port",
            str(free_port_base(20)),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert local.returncode == 0, local.stdout[-3000:]
    assert _summary(remote) == _summary(here)
