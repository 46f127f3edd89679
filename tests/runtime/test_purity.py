"""Cores are pure: importing and running them needs no Zenoh, and reads no environment variable."""

from __future__ import annotations

import subprocess
import sys

from tests.support.procs import ROOT

# Runs in a fresh interpreter where `import zenoh` fails and os.environ/getenv refuse LIDA_* reads.
PROGRAM = """
import os, sys
sys.modules["zenoh"] = None  # importing zenoh now raises ImportError

class Guarded(dict):
    def _check(self, key):
        if str(key).startswith("LIDA_"):
            raise AssertionError(f"a core read {key} from the environment")

    def __getitem__(self, key):
        self._check(key)
        return super().__getitem__(key)

    def get(self, key, default=None):
        self._check(key)
        return super().get(key, default)

os.environ = Guarded(os.environ)
from services.runtime.declarations import read
from services.runtime.inprocess import InProcessMind
from services.runtime.paths import SCENARIOS
from services.runtime.wiring import wiring

mind = InProcessMind.build(wiring(), read(SCENARIOS / "grip.toml"), seed=0)
log = mind.run(300)
assert "zenoh" not in [m for m in sys.modules if sys.modules[m] is not None]
print(len(log), "messages")
"""


def test_every_core_runs_without_zenoh_and_without_the_environment():
    proc = subprocess.run([sys.executable, "-c", PROGRAM], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "messages" in proc.stdout


def test_the_guard_notices_zenoh():
    shell_first = "import services.runtime.shell\nfrom services.runtime.inprocess"
    program = PROGRAM.replace("from services.runtime.inprocess", shell_first)
    proc = subprocess.run([sys.executable, "-c", program], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and "zenoh" in proc.stderr


def test_the_guard_notices_an_environment_read():
    program = PROGRAM.replace("log = mind.run(300)", "os.environ.get('LIDA_AGENT')")
    proc = subprocess.run([sys.executable, "-c", program], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and "read LIDA_AGENT" in proc.stderr
