"""The Global Workspace: attention codelets form coalitions that compete; the winner is broadcast.

Attention codelets look for certain content of the Current Situational Model and form
it into coalitions, which compete in the Global Workspace for attention; the winner's
content becomes the contents of consciousness and is broadcast to the rest of the
system (Dong 2016, ch. 2). The dissertation gives no mechanics; these follow the LIDA
Framework (``GlobalWorkspaceImpl``, ``AttentionCodeletImpl``, ``CoalitionImpl`` and the
broadcast triggers), with their defaults:

- an attention codelet whose sought nodes are all in the latest situation forms a
  coalition of those nodes (as the situation has them, attributes included), with
  activation = the codelet's base-level activation x the mean activation of its content;
  it does not form another during its refractory period (50 ticks);
- the SMS's expectation coalitions (port ``expectation``) join and compete the same way;
- coalitions decay linearly per tick and leave at or under the removal threshold (0.0);
- broadcast triggers, checked each step: the sum of the coalitions' activations above
  0.8 (aggregate), one coalition above 0.5 (individual), no broadcast for 100 ticks, no
  new coalition for 50 ticks; when several hold, the first of that order names it;
- the winner is the most active coalition (ties: the smaller codelet id, then the older
  one); it leaves the workspace when broadcast; no broadcast follows another within the
  refractory period (40 ticks).

Two deliberate differences from the Framework: the threshold triggers are checked every
step, not only when a coalition arrives (so a coalition that arrived during the
refractory period is broadcast as soon as it ends), and the refractory period does not
apply before the first broadcast (the Framework counts it from tick 0). The delay
triggers count from the later of the first step, the last broadcast and (for no new
coalition) the last arrival, and fire only when there is a coalition to broadcast.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from services.runtime import Core, Inputs, ModuleParams, Outputs
from services.runtime.declarations import check_unique


@dataclass(frozen=True)
class AttentionCodelet:
    """Looks for nodes in the situation and brings them to the Global Workspace as a coalition."""

    id: str  # the codelet's name (the broadcast's coalition.codelet)
    looks_for: list[str]  # node ids that must all be in the situation
    base_activation: float = 1.0  # its base-level activation, in [0, 1] (Framework default codelet activation)
    refractory: int = 50  # ticks after forming a coalition before it forms another (Framework default)

    def check(self) -> None:
        """It must look for something; activations are in [0, 1]."""
        if not self.looks_for:
            raise ValueError(f"looks_for: expected a non-empty list of node ids, got {self.looks_for!r}")
        if not 0.0 <= self.base_activation <= 1.0:
            raise ValueError(f"base_activation: expected a number in [0, 1], got {self.base_activation!r}")
        if self.refractory < 0:
            raise ValueError(f"refractory: expected an integer >= 0, got {self.refractory!r}")


@dataclass(frozen=True)
class GlobalWorkspaceParams(ModuleParams):
    """The Global Workspace's parameters: codelets, coalition decay, triggers (ticks of 1 ms)."""

    codelets: list[AttentionCodelet] = field(default_factory=list)  # the attention codelets
    coalition_decay: float = 0.002  # activation a coalition loses per tick (ours: lasts past the delays)
    removal_threshold: float = 0.0  # at or under this a coalition leaves (Framework default)
    aggregate_threshold: float = 0.8  # the aggregate trigger: sum of activations above this (Framework default)
    individual_threshold: float = 0.5  # the individual trigger: one activation above this (Framework default)
    delay_no_broadcast: int = 100  # ticks without a broadcast that trigger one (Framework default)
    delay_no_new_coalition: int = 50  # ticks without a new coalition that trigger a broadcast (Framework default)
    refractory: int = 40  # ticks after a broadcast before the next (Framework default)

    def check(self) -> None:
        """Thresholds are activations, delays positive, codelet ids unique."""
        super().check()
        for name in ("removal_threshold", "individual_threshold"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name}: expected a number in [0, 1], got {value!r}")
        if not self.aggregate_threshold >= 0.0:
            raise ValueError(f"aggregate_threshold: expected a number >= 0, got {self.aggregate_threshold!r}")
        if not self.coalition_decay >= 0.0:
            raise ValueError(f"coalition_decay: expected a number >= 0, got {self.coalition_decay!r}")
        for name in ("delay_no_broadcast", "delay_no_new_coalition"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}: expected an integer >= 1, got {getattr(self, name)!r}")
        if self.refractory < 0:
            raise ValueError(f"refractory: expected an integer >= 0, got {self.refractory!r}")
        check_unique(self.codelets, "codelets")


@dataclass
class Coalition:
    """A coalition in the workspace."""

    codelet: str
    nodes: list[dict[str, Any]]
    activation: float
    arrived: int  # tick it joined
    order: int  # arrival order, for ties


def _activation(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return min(1.0, max(0.0, float(value)))


def _clean_nodes(nodes: Any) -> list[dict[str, Any]]:
    """Nodes with a string id and a finite activation, clamped to [0, 1]."""
    out = []
    for node in nodes if isinstance(nodes, list) else []:
        if isinstance(node, dict) and isinstance(node.get("id"), str):
            activation = _activation(node.get("activation"))
            if activation is not None:
                out.append({**node, "activation": activation})
    return out


class GlobalWorkspaceCore(Core):
    """Attention codelets, coalitions, triggers and the broadcast."""

    Params = GlobalWorkspaceParams

    def __init__(self, params: GlobalWorkspaceParams, seed: int) -> None:
        super().__init__(params, seed)
        self.p = params
        self.base = {c.id: c.base_activation for c in params.codelets}
        self.situation: dict[str, dict[str, Any]] = {}  # the latest situation's nodes by id
        self.coalitions: list[Coalition] = []
        self.codelet_fired: dict[str, int] = {}  # codelet id -> tick it last formed a coalition
        self.broadcasts = 0
        self.last_broadcast: int | None = None
        self.last_arrival: int | None = None
        self.start: int | None = None
        self.last_tick: int | None = None
        self._order = 0

    # ----- coalitions ----------------------------------------------------------------
    def add(self, codelet: str, nodes: list[dict[str, Any]], activation: float, tick: int) -> None:
        """A new coalition joins the competition, unless it is already at or under the removal threshold."""
        if activation <= self.p.removal_threshold:
            return
        self.coalitions.append(Coalition(codelet, nodes, min(1.0, max(0.0, activation)), tick, self._order))
        self._order += 1
        self.last_arrival = tick

    def decay(self, ticks: int) -> None:
        """Linear decay over `ticks`, then removal at or under the threshold."""
        if ticks > 0:
            for c in self.coalitions:
                c.activation = max(0.0, c.activation - self.p.coalition_decay * ticks)
        self.coalitions = [c for c in self.coalitions if c.activation > self.p.removal_threshold]

    def run_codelets(self, tick: int) -> None:
        """Each codelet out of its refractory period whose nodes are all in the situation forms a coalition."""
        for codelet in sorted(self.p.codelets, key=lambda c: c.id):
            fired = self.codelet_fired.get(codelet.id)
            if fired is not None and tick - fired < codelet.refractory:
                continue
            if not all(n in self.situation for n in codelet.looks_for):
                continue
            content = [dict(self.situation[n]) for n in codelet.looks_for]
            mean = sum(n["activation"] for n in content) / len(content)
            self.add(codelet.id, content, self.base[codelet.id] * mean, tick)
            self.codelet_fired[codelet.id] = tick

    # ----- triggers ------------------------------------------------------------------
    def trigger(self, tick: int) -> str | None:
        """The name of the first trigger that holds, if a broadcast may happen now."""
        if not self.coalitions:
            return None
        if self.last_broadcast is not None and tick - self.last_broadcast < self.p.refractory:
            return None
        if sum(c.activation for c in self.coalitions) > self.p.aggregate_threshold:
            return "aggregate"
        if any(c.activation > self.p.individual_threshold for c in self.coalitions):
            return "individual"
        since_broadcast = max(x for x in (self.start, self.last_broadcast) if x is not None)
        if tick - since_broadcast >= self.p.delay_no_broadcast:
            return "no_broadcast"
        since_coalition = max(x for x in (self.start, self.last_broadcast, self.last_arrival) if x is not None)
        if tick - since_coalition >= self.p.delay_no_new_coalition:
            return "no_new_coalition"
        return None

    def winner(self) -> Coalition:
        """The most active coalition; ties go to the smaller codelet id, then the older coalition."""
        return min(self.coalitions, key=lambda c: (-c.activation, c.codelet, c.order))

    # ----- the step ------------------------------------------------------------------
    def step(self, tick: int, inputs: Inputs) -> Outputs:
        """Decay, take the situation and expectations, run the codelets, maybe broadcast."""
        if self.start is None:
            self.start = tick
        self.decay(0 if self.last_tick is None else tick - self.last_tick)
        self.last_tick = tick
        situations = inputs.get("situation", [])
        if situations:
            nodes = _clean_nodes(situations[-1].body.get("nodes"))
            self.situation = {n["id"]: n for n in nodes}
        for message in inputs.get("expectation", []):
            codelet, activation = message.body.get("codelet"), _activation(message.body.get("activation"))
            if isinstance(codelet, str) and activation is not None:
                self.add(codelet, _clean_nodes(message.body.get("nodes")), activation, tick)
        self.run_codelets(tick)
        name = self.trigger(tick)
        if name is None:
            return {}
        won = self.winner()
        self.coalitions.remove(won)
        body = {
            "coalition": {"codelet": won.codelet, "nodes": won.nodes, "activation": won.activation},
            "trigger": name,
            "number": self.broadcasts,
        }
        self.broadcasts += 1
        self.last_broadcast = tick
        return {"broadcast": [body]}
