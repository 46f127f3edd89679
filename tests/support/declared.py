"""A module's parameters as a shipped scenario declares them, through the loader the processes use."""

from __future__ import annotations

import dataclasses
from typing import Any

from services.runtime.declarations import section
from services.runtime.paths import SCENARIOS
from services.runtime.wiring import wiring


def declared(module: str, scenario: str = "grip", **changes: Any) -> Any:
    """`module`'s Params from scenarios/<scenario>.toml, with `changes` (fields) replaced and checked."""
    cls = wiring()[module].core_class().Params
    params = section(SCENARIOS / f"{scenario}.toml", module, cls)
    if changes:
        params = dataclasses.replace(params, **changes)
        params.check()
    return params
