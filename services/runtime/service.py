"""The short main() every module shares: settings, declaration, core, shell.

A service's entry point is one line handing its core class to `run`; all the
start-up checks (environment, mind.toml, the scenario's declaration) happen here
and stop start-up with a message that names what is wrong.
"""

from __future__ import annotations

import logging
import os
import sys

from .core import Core, module_seed
from .declarations import DeclarationError, section
from .schemas import SchemaError
from .settings import Settings, SettingsError, from_env
from .shell import Shell
from .wiring import WiringError, wiring
from .zenoh_session import SessionError

StartupErrors = (SettingsError, DeclarationError, WiringError, SchemaError)


def configure_logging(settings: Settings) -> None:
    """One log format for every process (honcho prefixes the process name)."""
    logging.basicConfig(
        level=settings.log_level, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s"
    )


def pin_cpus(settings: Settings) -> None:
    """Keep the mind on the CPUs it was given (LIDA_CPUS)."""
    available = os.sched_getaffinity(0)
    wanted = set(settings.cpus) & set(range(os.cpu_count() or 1))
    if not wanted:
        raise SettingsError(f"LIDA_CPUS={','.join(map(str, settings.cpus))}: none of these CPUs exist here")
    if wanted != available:
        os.sched_setaffinity(0, wanted)


def build_core(name: str, core_cls: type[Core], settings: Settings) -> Core:
    """The core as the scenario declares it, seeded for this module."""
    params = section(settings.scenario_file(), name, core_cls.Params)
    seed = module_seed(settings.seed, name)
    if core_cls.keeps_memory:
        return core_cls(params, seed, store_dir=settings.store_path())  # type: ignore[call-arg]
    return core_cls(params, seed)


def run(name: str, core_cls: type[Core]) -> None:
    """Run one module of the mind as this process; exits with its code."""
    try:
        settings = from_env()
        configure_logging(settings)
        pin_cpus(settings)
        wiring(settings.mind_path())[name]
        core = build_core(name, core_cls, settings)
    except StartupErrors as exc:
        print(f"{name}: cannot start: {exc}", file=sys.stderr)
        sys.exit(2)
    try:
        code = Shell(name, core, settings).run()
    except SessionError as exc:
        print(f"{name}: cannot start: {exc}", file=sys.stderr)
        code = 2
    sys.exit(code)
