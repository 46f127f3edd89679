"""The contract between a module's pure core and the shared shell.

A core is plain Python: built from its parameters and a seed, stepped with the
inputs the shell gathered, returning the bodies it wants published. It never sees
Zenoh or a clock, so the same core runs live, under test and under replay.
"""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .envelope import Message

Inputs = dict[str, list[Message]]
Outputs = dict[str, list[dict[str, Any]]]


@dataclass(frozen=True)
class ModuleParams:
    """Scheduling every module shares: it steps at ticks t with t % period == phase.

    The period is the LIDA Framework's ticks-per-run; the phase lets a consumer run one
    tick after its producer, so a path through several modules costs a tick per hop
    rather than a period per hop.
    """

    period: int = 1  # ticks between steps (the Framework's ticks-per-run)
    phase: int = 0  # the step ticks are those with tick % period == phase

    def check(self) -> None:
        """Reject schedules that cannot run."""
        if self.period < 1:
            raise ValueError(f"period: expected an integer >= 1, got {self.period}")
        if not 0 <= self.phase < self.period:
            raise ValueError(f"phase: expected an integer in [0, period), got {self.phase}")


class Core:
    """One base with no-op hooks; modules override what they need.

    Subclasses set ``Params`` to their parameter dataclass (derived from ModuleParams). A core
    with long-term memory sets ``keeps_memory`` and takes ``store_dir`` (where to keep it; None
    keeps it in the process): the shell hands it the run's store folder (LIDA_STORE), while
    replay and in-process runs give none, so they never touch a live store.
    """

    Params: ClassVar[type[ModuleParams]] = ModuleParams
    keeps_memory: ClassVar[bool] = False

    def __init__(self, params: ModuleParams, seed: int) -> None:
        self.params = params
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def first_tick(self) -> int:
        """The first tick this core steps at."""
        return self.params.phase

    def next_step_tick(self, tick: int) -> int:
        """The next scheduled step after `tick`."""
        return tick + self.params.period

    def next_output_tick(self, tick: int) -> int:
        """The earliest tick after `tick` at which step may publish (the lockstep promise)."""
        return self.next_step_tick(tick)

    def step(self, tick: int, inputs: Inputs) -> Outputs:
        """Advance to `tick` with the inputs consumed since the last step."""
        return {}

    def stop(self) -> None:
        """Release anything the core holds."""


def params_dict(params: Any) -> dict[str, Any]:
    """Parameters as plain data, for recordings."""
    return dataclasses.asdict(params)


def module_seed(seed: int, module: str) -> int:
    """Each module's own seed, stable across runs and platforms."""
    return zlib.crc32(f"{seed}:{module}".encode())
