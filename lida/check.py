"""Checks before launch: schemas, the wiring, the Procfile's set and the declaration agree."""

from __future__ import annotations

import socket
from pathlib import Path

from services.runtime.declarations import DeclarationError, section
from services.runtime.paths import ROOT, SCENARIOS, WIRING
from services.runtime.schemas import registry
from services.runtime.settings import Settings
from services.runtime.wiring import RUNTIME_CHANNELS, WiringError, load
from services.runtime.zenoh_session import mesh_ports


def procfile_names(text: str) -> list[str]:
    """Process names of a Procfile."""
    names = []
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#") and ":" in line:
            names.append(line.split(":", 1)[0].strip())
    return names


def check(scenario: str, procfile: Path = ROOT / "Procfile", mind_path: Path = WIRING) -> list[str]:
    """Every problem found, as a line naming the file and what is wrong (empty: all fits)."""
    problems: list[str] = []
    try:
        schemas = registry()
        mind = load(mind_path, schemas=schemas)
    except (WiringError, ValueError) as exc:
        return [str(exc)]
    if not procfile.is_file():
        return [f"{procfile}: no such Procfile"]
    names = procfile_names(procfile.read_text())
    for name in mind.processes:
        if name not in names:
            problems.append(f"{procfile}: no process {name!r}, which mind.toml declares")
    for name in names:
        if name not in mind.processes:
            problems.append(f"{procfile}: process {name!r} is not in mind.toml")
    used = {*RUNTIME_CHANNELS.values(), "clock"}
    for module in mind.modules.values():
        used |= set(module.publishes.values())
    problems += [f"schemas/{n}.json: no channel uses this schema" for n in schemas.names() if n not in used]
    path = Path(scenario) if scenario.endswith(".toml") else SCENARIOS / f"{scenario}.toml"
    for module in mind.modules.values():
        try:
            section(path, module.name, module.core_class().Params)
        except (DeclarationError, ImportError, AttributeError, WiringError) as exc:
            problems.append(str(exc))
    return problems


def taken_ports(settings: Settings, processes: list[str]) -> list[str]:
    """The default mesh's ports that something already listens on, as lines naming the process.

    honcho would start the set anyway and each process would fail alone; one clear line first
    is kinder. With ZENOH_CONFIG the endpoints are the file's business, so nothing is probed.
    """
    if settings.zenoh_config:
        return []
    mind = load(settings.mind_path())
    ports = mesh_ports(settings, mind.processes)
    taken = []
    for name in [p for p in mind.processes if p in processes]:
        with socket.socket() as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as a listener does: TIME_WAIT is no conflict
            try:
                probe.bind(("127.0.0.1", ports[name]))
            except OSError:
                taken.append(f"{name}: port {ports[name]} is in use")
    return taken
