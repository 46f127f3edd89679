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
- expectation codelets (port ``expectation``) are attention codelets that action selection
  creates when it selects a behavior whose scheme has one (Dong 2016, ch. 4, lines 977-981);
  they join this module's codelets at run time. Each holds the behavior's expected result
  as check points (e.g. initial, final, holding, stuck), each a pattern over the situation:
  nodes that must be there (``looks_for``), must not be (``absent``), must have been there
  since the codelet was created (``seen``) or must not have been (``unseen``). While a point
  holds and has not yet been broadcast, the codelet forms a coalition for it (at most one
  per refractory period): its content is one node, the check point, whose activation is
  the mean activation of the nodes found and which names the behavior; the coalition's
  activation is the codelet's base-level activation x that, as for any coalition. Once a
  point's coalition is broadcast the agent is aware of it: the point's other coalitions
  leave, and a point among the codelet's ``ends`` ends the codelet too (the behavior is over;
  procedural memory, receiving the same broadcast, ends it there). A newer codelet of the
  same name replaces the older;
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


@dataclass(frozen=True)
class CheckPoint:
    """One check point of an expectation codelet: a pattern over the situation."""

    id: str
    looks_for: tuple[str, ...]  # all in the situation now (their mean activation is the point's)
    absent: tuple[str, ...] = ()  # none in the situation now
    seen: tuple[str, ...] = ()  # each in the situation at some step since the codelet was created
    unseen: tuple[str, ...] = ()  # none in the situation at any step since the codelet was created


@dataclass
class ExpectationCodelet:
    """An attention codelet holding a selected behavior's expected result (made from its message)."""

    id: str
    behavior: str
    base_activation: float
    refractory: int
    threshold: float  # a node counts as in the situation at or over this activation
    points: tuple[CheckPoint, ...]
    ends: frozenset[str]
    seen: set[str] = field(default_factory=set)  # nodes present at some step since it arrived
    fired: dict[str, int] = field(default_factory=dict)  # point -> tick it last formed a coalition
    aware: set[str] = field(default_factory=set)  # points already broadcast

    @classmethod
    def from_body(cls, body: dict[str, Any]) -> ExpectationCodelet | None:
        """From an expectation_codelet body (None if it is not usable; malformed points are left out)."""
        base, refractory = _activation(body.get("base_activation")), body.get("refractory")
        name, behavior, threshold = body.get("id"), body.get("behavior"), _activation(body.get("threshold", 0.0))
        if base is None or threshold is None or isinstance(refractory, bool) or not isinstance(refractory, int):
            return None
        if not isinstance(name, str) or not isinstance(behavior, str):
            return None
        points = []
        for p in body.get("points") or []:
            if not isinstance(p, dict) or not isinstance(p.get("id"), str) or not _ids(p.get("looks_for")):
                continue
            lists = [p.get(k, []) for k in ("absent", "seen", "unseen")]
            if all(_ids(x, empty=True) for x in lists):
                points.append(CheckPoint(p["id"], tuple(p["looks_for"]), *(tuple(x) for x in lists)))
        ends = frozenset(e for e in body.get("ends") or [] if isinstance(e, str))
        return cls(name, behavior, base, max(0, refractory), threshold, tuple(points), ends)

    def present(self, situation: dict[str, dict[str, Any]]) -> set[str]:
        """The nodes of a situation that count as there (at or over the threshold)."""
        return {k for k, n in situation.items() if n["activation"] >= self.threshold}

    def holds(self, point: CheckPoint, present: set[str]) -> bool:
        """Whether the point is found among the present nodes, given what the codelet has seen."""
        return (
            all(n in present for n in point.looks_for)
            and not any(n in present for n in point.absent)
            and all(n in self.seen for n in point.seen)
            and not any(n in self.seen for n in point.unseen)
        )


@dataclass
class Coalition:
    """A coalition in the workspace."""

    codelet: str
    nodes: list[dict[str, Any]]
    activation: float
    arrived: int  # tick it joined
    order: int  # arrival order, for ties
    point: str | None = None  # the check point, for an expectation codelet's coalition


def _activation(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return min(1.0, max(0.0, float(value)))


def _ids(value: Any, empty: bool = False) -> bool:
    """Whether a value is a list of node ids (a non-empty one unless `empty`)."""
    return isinstance(value, list) and (empty or bool(value)) and all(isinstance(v, str) for v in value)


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
        self.expectations: dict[str, ExpectationCodelet] = {}  # the expectation codelets by id
        self.broadcasts = 0
        self.last_broadcast: int | None = None
        self.last_arrival: int | None = None
        self.start: int | None = None
        self.last_tick: int | None = None
        self._order = 0

    # ----- coalitions ----------------------------------------------------------------
    def add(
        self, codelet: str, nodes: list[dict[str, Any]], activation: float, tick: int, point: str | None = None
    ) -> None:
        """A new coalition joins the competition, unless it is already at or under the removal threshold."""
        if activation <= self.p.removal_threshold:
            return
        self.coalitions.append(Coalition(codelet, nodes, min(1.0, max(0.0, activation)), tick, self._order, point))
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

    def run_expectations(self, tick: int) -> None:
        """Each expectation codelet forms a coalition for every point that holds and is not yet broadcast."""
        for codelet in (self.expectations[k] for k in sorted(self.expectations)):
            present = codelet.present(self.situation)
            codelet.seen.update(present)
            for point in codelet.points:
                if point.id in codelet.aware or not codelet.holds(point, present):
                    continue
                fired = codelet.fired.get(point.id)
                if fired is not None and tick - fired < codelet.refractory:
                    continue
                mean = sum(self.situation[n]["activation"] for n in point.looks_for) / len(point.looks_for)
                node = {"id": point.id, "activation": mean, "behavior": codelet.behavior}
                self.add(codelet.id, [node], codelet.base_activation * mean, tick, point.id)
                codelet.fired[point.id] = tick

    def broadcast_point(self, won: Coalition) -> None:
        """The agent is aware of a check point: its other coalitions leave; an end point ends the codelet."""
        codelet = self.expectations.get(won.codelet)
        if codelet is None or won.point is None:
            return
        codelet.aware.add(won.point)
        self.coalitions = [c for c in self.coalitions if (c.codelet, c.point) != (won.codelet, won.point)]
        if won.point in codelet.ends:
            del self.expectations[won.codelet]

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
        """Decay, take the situation and new expectation codelets, run the codelets, maybe broadcast."""
        if self.start is None:
            self.start = tick
        self.decay(0 if self.last_tick is None else tick - self.last_tick)
        self.last_tick = tick
        situations = inputs.get("situation", [])
        if situations:
            nodes = _clean_nodes(situations[-1].body.get("nodes"))
            self.situation = {n["id"]: n for n in nodes}
        for message in inputs.get("expectation", []):
            codelet = ExpectationCodelet.from_body(message.body)
            if codelet is not None:
                self.expectations[codelet.id] = codelet  # a newer one of the same name replaces it
                self.coalitions = [c for c in self.coalitions if c.codelet != codelet.id]
        self.run_codelets(tick)
        self.run_expectations(tick)
        name = self.trigger(tick)
        if name is None:
            return {}
        won = self.winner()
        self.coalitions.remove(won)
        self.broadcast_point(won)
        body = {
            "coalition": {"codelet": won.codelet, "nodes": won.nodes, "activation": won.activation},
            "trigger": name,
            "number": self.broadcasts,
        }
        self.broadcasts += 1
        self.last_broadcast = tick
        return {"broadcast": [body]}
