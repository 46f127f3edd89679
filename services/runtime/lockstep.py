"""The lockstep rule, written once: when a module may step tick t, and what it consumes then.

A module steps tick t once every producer it consumes from has promised (by a watermark)
to publish nothing more stamped before t, and every message those promises announce has
arrived; it then consumes exactly the messages stamped before t, in (tick, src, seq) order.
Every edge costs at least one tick, so a loop through several modules is well defined, and
the same inputs in any arrival order give the same steps: that is what makes a lockstep
run deterministic whatever the network does.

This object is pure (no Zenoh, no clock): the shell feeds it what arrives over the wire,
the in-process mind what its cores publish, replay what a recording holds.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from .core import Inputs
from .envelope import Message


@dataclass
class Promise:
    """What one producer has promised: nothing more stamped at or before `through`.

    `seqs` holds the last seq it had published on each of its channels when it promised
    (-1 before the first); `final` means it has stepped its last tick.
    """

    through: int = -1
    seqs: dict[str, int] = field(default_factory=dict)
    final: bool = False


@dataclass(frozen=True)
class Port:
    """One consumed channel: the producer module, its channel, and the consumer's port name."""

    module: str
    channel: str
    port: str


def order(message: Message) -> tuple[int, str, int]:
    """The order a core sees its inputs in: stamped tick, then publisher, then seq."""
    return (message.tick, message.src, message.seq)


class Lockstep:
    """The lockstep state of one consuming module."""

    def __init__(self, ports: Iterable[Port]) -> None:
        self._ports = {(p.module, p.channel): p.port for p in ports}
        self._promises = {module: Promise() for module, _ in self._ports}
        self._received = dict.fromkeys(self._ports, -1)
        self._buffers: dict[str, list[Message]] = {port: [] for port in self._ports.values()}
        self._first: dict[str, Promise] = {}  # the first promise heard from each producer (since it last went away)

    @property
    def producers(self) -> list[str]:
        """The modules this one waits for, sorted."""
        return sorted(self._promises)

    def promise(self, module: str, through: int, seqs: Mapping[str, int], final: bool = False) -> None:
        """A producer's watermark arrived; an older promise never takes back a newer one."""
        promise = self._promises.get(module)
        if promise is None:
            return
        self._first.setdefault(module, Promise(through, dict(seqs), final))
        if through >= promise.through:
            promise.through = through
            promise.seqs = dict(seqs)
        promise.final = promise.final or final

    def unheard(self) -> list[str]:
        """The producers no promise has come from yet, sorted."""
        return sorted(module for module in self._promises if module not in self._first)

    def joined_late(self) -> bool:
        """True when a producer's first promise announced messages: this module joined a running mind."""
        return any(seq >= 0 for promise in self._first.values() for seq in promise.seqs.values())

    def adopt(self) -> None:
        """Take what every producer's promise announces as received: those messages were published before
        this module listened (it joined a running mind), and will never come."""
        for module, promise in self._promises.items():
            for channel, seq in promise.seqs.items():
                if (module, channel) in self._received:
                    self._received[(module, channel)] = max(self._received[(module, channel)], seq)

    def resume_tick(self) -> int:
        """The earliest tick every producer's first promise reaches: where a late joiner takes up the run."""
        return min((p.through + 1 for p in self._first.values() if not p.final), default=0)

    def forget(self, module: str) -> None:
        """`module`'s process went away (PROTOCOL.md rule 9): its next incarnation counts seqs from 0 again.

        Its promise keeps `through` and `final` (what it promised stays promised) but announces
        no seqs, so this module waits for it at the next tick it has not promised, not for
        messages its past life will never send.
        """
        promise = self._promises.get(module)
        if promise is None:
            return
        promise.seqs = {}
        for key in self._received:
            if key[0] == module:
                self._received[key] = -1
        self._first.pop(module, None)

    def receive(self, module: str, channel: str, message: Message) -> bool:
        """Buffer one message of a consumed channel; False if this module does not consume it."""
        port = self._ports.get((module, channel))
        if port is None:
            return False
        self._received[(module, channel)] = max(self._received[(module, channel)], message.seq)
        self._buffers[port].append(message)
        return True

    def missing(self, module: str) -> dict[str, int]:
        """The channels of `module` whose promised messages have not all arrived: channel -> seq awaited."""
        promise = self._promises[module]
        return {
            channel: seq
            for channel, seq in promise.seqs.items()
            if self._received.get((module, channel), seq) < seq
        }

    def ready(self, tick: int) -> bool:
        """True when the module may step `tick`: every producer promised through tick - 1, all arrived."""
        for module, promise in self._promises.items():
            if promise.through < tick - 1 and not promise.final:
                return False
            if self.missing(module):
                return False
        return True

    def waiting(self, tick: int) -> list[str]:
        """What keeps `tick` from being ready, in words (for a stalled mind's log)."""
        reasons = []
        for module, promise in sorted(self._promises.items()):
            if promise.through < tick - 1 and not promise.final:
                reasons.append(f"{module} (promised through {promise.through})")
            reasons += [f"{module}/{channel} seq {seq}" for channel, seq in sorted(self.missing(module).items())]
        return reasons

    def take(self, tick: int | None = None) -> Inputs:
        """Remove and return the inputs stamped before `tick` (all of them when None), in order, by port."""
        inputs: Inputs = {}
        for port, buffer in self._buffers.items():
            if tick is None:
                taken, kept = buffer, []
            else:
                taken = [m for m in buffer if m.tick < tick]
                kept = [m for m in buffer if m.tick >= tick] if len(taken) < len(buffer) else []
            if taken:
                taken.sort(key=order)
                inputs[port] = taken
            self._buffers[port] = kept
        return inputs


@dataclass
class Promiser:
    """The publishing side of the rule: which watermark a module's new promise makes, if any.

    The first promise (before the first step) and every later one that moves go out; a final
    one always does. `through` never goes back. The shell publishes what this returns; replay
    checks recordings against it.
    """

    promised: int = -2
    final: bool = False

    def again(self, seqs: Mapping[str, int]) -> tuple[int, dict] | None:
        """The last promise once more, with the seqs published since (for a consumer that came back)."""
        if self.promised < -1:
            return None
        return max(self.promised, 0), {"through": self.promised, "seqs": dict(seqs), "final": self.final}

    def watermark(self, through: int, seqs: Mapping[str, int], final: bool = False) -> tuple[int, dict] | None:
        """(envelope tick, body) of the watermark to publish, or None when the promise did not move."""
        if through <= self.promised and not final:
            return None
        self.promised = max(through, self.promised)
        self.final = self.final or final
        return max(self.promised, 0), {"through": self.promised, "seqs": dict(seqs), "final": final}
