"""The one way a command starts a mind: its settings written back as the environment of every process.

`lida run`, `lida experiment`, `lida bench` and `lida conformance` each start minds (through
`lida run` and honcho, or the Procfile's lines one by one to measure each process); what they
share is here: a `Settings` (every variable checked as `from_env` checks it) turned into the
environment, on top of the caller's without any LIDA_* or ZENOH_CONFIG of its own, so two minds
of one command never share a setting by accident.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from pathlib import Path

from services.runtime.paths import ROOT
from services.runtime.settings import Settings

#: The command line of this installation (`lida run` starts honcho with the Procfile).
LIDA = Path(sys.executable).with_name("lida")


def mind_env(settings: Settings, base: Mapping[str, str] | None = None, **extra: str) -> dict[str, str]:
    """The environment of a mind's processes: `base` (default ours) without LIDA_* and ZENOH_CONFIG,
    then `settings`, then `extra` (PYTHONUNBUFFERED and the like)."""
    base = os.environ if base is None else base
    env = {k: v for k, v in base.items() if not k.startswith("LIDA_") and k != "ZENOH_CONFIG"}
    env.update(settings.to_env())
    env.update(PYTHONPATH=str(ROOT), **extra)
    return env
