"""Process settings from the environment, read the same way by every process.

The defaults live here and only here (there is no ``.env``: honcho would let one win over
the environment), so plain ``honcho start``, ``honcho start sim recorder``, ``lida run``
and a process started by hand all take a variable set in the environment over the
default. A bad value stops start-up with the variable's name and what was expected,
never a silent fallback.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from .paths import ROOT, SCENARIOS, WIRING

PACINGS = ("realtime", "lockstep")
DEFAULT_TICKS = 20_000  # 20 s of simulated time; LIDA_TICKS=0 runs until stopped


class SettingsError(ValueError):
    """An environment variable with a value the mind cannot use."""


@dataclass(frozen=True)
class Settings:
    """Everything a process needs to know about the run it belongs to."""

    agent: str = "a1"
    scenario: str = "grip"
    pacing: str = "realtime"
    seed: int = 0
    ticks: int = DEFAULT_TICKS
    recording: str = ""
    zenoh_config: str = ""
    zenoh_port: int = 7447
    cpus: tuple[int, ...] = (0, 1)
    rate: float = 1.0
    log_level: str = "INFO"
    mind: str = ""
    store: str = ""

    def mind_path(self) -> Path:
        """The wiring file (LIDA_MIND, default mind.toml of the checkout)."""
        return Path(self.mind) if self.mind else WIRING

    @property
    def prefix(self) -> str:
        """The agent's key-space root: lida/<agent>."""
        return f"lida/{self.agent}"

    def key(self, module: str, channel: str) -> str:
        """The key of one module's channel."""
        return f"{self.prefix}/{module}/{channel}"

    def scenario_file(self) -> Path:
        """The agent declaration: scenarios/<name>.toml, or a .toml file's path (an experiment's variant)."""
        if self.scenario.endswith(".toml"):
            return Path(self.scenario).resolve()
        return SCENARIOS / f"{self.scenario}.toml"

    def store_path(self) -> Path:
        """Where modules keep long-term memory (LIDA_STORE, default var/<agent>; relative to the checkout)."""
        path = Path(self.store or f"var/{self.agent}")
        return path if path.is_absolute() else ROOT / path

    def to_env(self) -> dict[str, str]:
        """The environment `from_env` reads back as these settings: how a launcher hands them to every process."""
        env = {
            "LIDA_AGENT": self.agent,
            "LIDA_SCENARIO": self.scenario,
            "LIDA_PACING": self.pacing,
            "LIDA_SEED": str(self.seed),
            "LIDA_TICKS": str(self.ticks),
            "LIDA_ZENOH_PORT": str(self.zenoh_port),
            "LIDA_CPUS": ",".join(map(str, self.cpus)),
            "LIDA_RATE": repr(self.rate),
            "LIDA_LOG_LEVEL": self.log_level,
        }
        optional = {"LIDA_RECORDING": self.recording, "LIDA_STORE": self.store, "LIDA_MIND": self.mind,
                    "ZENOH_CONFIG": self.zenoh_config}
        env.update({name: value for name, value in optional.items() if value})
        return env

    def recording_path(self) -> Path:
        """Where the recorder writes; relative paths are taken from the checkout."""
        path = Path(self.recording or f"recordings/{self.scenario}.mcap")
        return path if path.is_absolute() else ROOT / path


_DEFAULT = Settings()  # every variable's default is its field's


def _int(env: Mapping[str, str], name: str, default: int, minimum: int) -> int:
    raw = env.get(name, "").strip()
    if raw == "":
        return default
    try:
        value = int(raw)
    except ValueError:
        raise SettingsError(f"{name}={raw!r}: expected an integer >= {minimum}") from None
    if value < minimum:
        raise SettingsError(f"{name}={raw!r}: expected an integer >= {minimum}")
    return value


def _cpus(env: Mapping[str, str]) -> tuple[int, ...]:
    raw = env.get("LIDA_CPUS", "").strip() or ",".join(map(str, _DEFAULT.cpus))
    try:
        cpus = tuple(int(part) for part in raw.split(","))
    except ValueError:
        raise SettingsError(f"LIDA_CPUS={raw!r}: expected CPU numbers separated by commas, e.g. 0,1") from None
    if not cpus or min(cpus) < 0:
        raise SettingsError(f"LIDA_CPUS={raw!r}: expected CPU numbers separated by commas, e.g. 0,1")
    return cpus


def _port(env: Mapping[str, str]) -> int:
    port = _int(env, "LIDA_ZENOH_PORT", _DEFAULT.zenoh_port, 1024)
    if port > 65535 - 64:
        raise SettingsError(f"LIDA_ZENOH_PORT={port}: expected a port from 1024 to {65535 - 64}")
    return port


def from_env(env: Mapping[str, str] | None = None) -> Settings:
    """Read and check every LIDA_* variable (and ZENOH_CONFIG)."""
    env = os.environ if env is None else env
    agent = env.get("LIDA_AGENT", "").strip() or _DEFAULT.agent
    if not re.fullmatch(r"[A-Za-z0-9_-]+", agent):
        raise SettingsError(f"LIDA_AGENT={agent!r}: expected letters, digits, '_' or '-' (one key segment)")
    scenario = env.get("LIDA_SCENARIO", "").strip() or _DEFAULT.scenario
    if scenario.endswith(".toml"):
        if not Path(scenario).is_file():
            raise SettingsError(f"LIDA_SCENARIO={scenario!r}: no such declaration file")
    elif not (SCENARIOS / f"{scenario}.toml").is_file():
        known = ", ".join(sorted(p.stem for p in SCENARIOS.glob("*.toml")))
        raise SettingsError(f"LIDA_SCENARIO={scenario!r}: expected one of {known} (files in {SCENARIOS})")
    pacing = env.get("LIDA_PACING", "").strip() or _DEFAULT.pacing
    if pacing not in PACINGS:
        raise SettingsError(f"LIDA_PACING={pacing!r}: expected one of {', '.join(PACINGS)}")
    zenoh_config = env.get("ZENOH_CONFIG", "").strip()
    if zenoh_config and not Path(zenoh_config).is_file():
        raise SettingsError(f"ZENOH_CONFIG={zenoh_config!r}: expected the path of a json5 Zenoh config file")
    raw_rate = env.get("LIDA_RATE", "").strip() or repr(_DEFAULT.rate)
    try:
        rate = float(raw_rate)
    except ValueError:
        rate = -1.0
    if not (rate > 0 and math.isfinite(rate)):
        raise SettingsError(f"LIDA_RATE={raw_rate!r}: expected a number > 0 (simulated seconds per wall second)")
    level = (env.get("LIDA_LOG_LEVEL", "").strip() or _DEFAULT.log_level).upper()
    if level not in ("DEBUG", "INFO", "WARNING", "ERROR"):
        raise SettingsError(f"LIDA_LOG_LEVEL={level!r}: expected DEBUG, INFO, WARNING or ERROR")
    mind = env.get("LIDA_MIND", "").strip()
    if mind and not Path(mind).is_file():
        raise SettingsError(f"LIDA_MIND={mind!r}: expected the path of a wiring file like mind.toml")
    return Settings(
        mind=mind,
        agent=agent,
        scenario=scenario,
        pacing=pacing,
        seed=_int(env, "LIDA_SEED", _DEFAULT.seed, 0),
        ticks=_int(env, "LIDA_TICKS", _DEFAULT.ticks, 0),
        recording=env.get("LIDA_RECORDING", "").strip(),
        store=env.get("LIDA_STORE", "").strip(),
        zenoh_config=zenoh_config,
        zenoh_port=_port(env),
        cpus=_cpus(env),
        rate=rate,
        log_level=level,
    )
