"""Cores in one process by the lockstep rule (the in-process mind), with hand-fed inputs and schema checks.

A core stepping at tick t gets the messages stamped before t that it has not had yet, in
(tick, src, seq) order, on the ports mind.toml gives it; what it returns is stamped t, checked
against the channel's schema and delivered to every consumer that is present.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterable
from typing import Any

from services.runtime import Core, Message
from services.runtime.inprocess import InProcessMind
from services.runtime.schemas import registry
from services.runtime.wiring import wiring


def message(schema: str, body: dict[str, Any], tick: int = 0, seq: int = 0, src: str = "test") -> Message:
    """One message as the shell would hand it to a core."""
    return Message(schema, registry()[schema].version, src, seq, tick, body)


def schema_errors(schema: str, body: dict[str, Any]) -> str | None:
    """None if `body` fits `schema`, else the reason."""
    return registry()[schema].errors(message(schema, body))


class Mind:
    """The given cores (by module name) in the in-process mind; modules without a core are fed by hand.

    Every published body is checked against its channel's schema. A hand-fed module promises
    through t - 1 when the mind steps t, so what it publishes stamped t reaches consumers after t.
    """

    def __init__(self, cores: dict[str, Core]) -> None:
        self.wiring = wiring()
        self.cores = cores
        self.inner = InProcessMind(self.wiring, cores, wire=False, validate=True)
        self.fed = [name for name in self.wiring.names if name not in cores]

    def publish(self, module: str, channel: str, tick: int, body: dict[str, Any], check: bool = True) -> None:
        """Stamp, check and deliver one body as `module` would."""
        self.inner.feed(module, channel, tick, body, validate=check)

    def step(self, tick: int) -> None:
        """Step every core due by `tick` with what was stamped before it."""
        for name in self.fed:
            self.inner.promise(name, tick - 1)
        self.inner.step_until(tick)

    def run(self, ticks: Iterable[int], frames: Callable[[int], dict[str, Any] | None]) -> None:
        """Run the ticks, publishing frames(t) as the simulator's sensor frame when it is not None."""
        for tick in ticks:
            frame = frames(tick)
            if frame is not None:
                self.publish("sim", "sensors", tick, frame, check="vision" not in frame)
            self.step(tick)

    @property
    def log(self) -> dict[str, list[Message]]:
        """Every message published, by "module/channel"."""
        out: dict[str, list[Message]] = defaultdict(list)
        for m in self.inner.log:
            out[m.key.split("/", 2)[2]].append(m)
        return out

    def bodies(self, key: str) -> list[dict[str, Any]]:
        """Bodies published on `key` ("module/channel")."""
        return [m.body for m in self.inner.log if m.key.endswith(f"/{key}")]


def frame(
    *,
    vision: list[dict[str, Any]] | None = None,
    stimuli: list[str] | None = None,
    aperture: float = 0.0656,
    beam: float | None = None,
    touch: tuple[float, float] = (0.0, 0.0),
    ir: tuple[float, float] = (-1.0, -1.0),
    wrist_force: tuple[float, float, float] = (0.0, 0.0, 3.3),
) -> dict[str, Any]:
    """A sensor frame body; vision, when given, is the frame's list of objects."""
    body: dict[str, Any] = {
        "joints": {"joint1": 0.6, "joint2": 1.6, "joint3": 0.94},
        "aperture": aperture,
        "wrist_force": list(wrist_force),
        "touch": {"left": touch[0], "right": touch[1]},
        "beam": aperture if beam is None else beam,
        "ir": {"upper": ir[0], "lower": ir[1]},
    }
    if stimuli is not None:
        body["stimuli"] = stimuli
    if vision is not None:
        body["vision"] = {"objects": vision}
    return body
