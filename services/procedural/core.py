"""Procedural Memory and Action Selection: schemes recruited by the broadcast, one behavior chosen.

Procedural Memory stores schemes, templates of actions with their contexts and expected
results and a base-level activation; the schemes whose contexts match the broadcast
conscious content are instantiated into behaviors, their variables bound to the current
situation; Action Selection picks one behavior, which goes to the SMS (Dong 2016, ch. 2).
The mechanics follow the LIDA Framework (``ProceduralMemoryImpl``, ``BasicActionSelection``)
and its defaults:

- a broadcast recruits every scheme with a context node in its content, and every scheme
  with a result node in it that the broadcast marks desirable (a ``desirability`` attribute
  above 0: a goal; the Framework's adding list); the scheme's activation is
  ``context_weight`` x the sum of the present context nodes' activations / the size of the
  context, plus ``result_weight`` x the sum of the present result nodes' desirabilities /
  the size of the result (the Framework's ``contextWeight`` and ``addingListWeight``, both
  1), plus its base-level activation, at most 1;
- a recruited scheme at or over the selection threshold (0.1) is instantiated: a
  behavior with the scheme's activation and its variables bound from the broadcast's
  nodes (``"node.attribute"``; ``"node.id"`` is the node's id); a binding whose node or
  attribute is missing is left out. A behavior of the same scheme with the same bindings
  already waiting is refreshed (max of the activations) rather than duplicated;
- waiting behaviors decay linearly (0.005 per tick, ours) and leave at or under the
  removal threshold (0.1); the chosen behavior is published and leaves the pool (so it is
  not chosen twice; the Framework leaves it to decay).

A scheme may declare an ``expectation``: the check points of its expected result (Dong
2016, ch. 4, lines 977-985). When action selection chooses one of its behaviors it creates
the expectation codelet, an attention codelet holding those check points and the
behavior's id, and publishes it on ``expectation`` for the global workspace's attention
codelets. The behavior is then under way: the scheme is not instantiated again (its other
waiting behaviors leave) until a broadcast carries one of the codelet's ``ends`` points for
that behavior (e.g. final: the grip is done; stuck: it failed), which ends it.

One of two action selections, by ``selection``, chooses among the waiting behaviors behind
the same messages (broadcasts in, the chosen behavior out):

- ``"basic"`` (the Framework's ``BasicActionSelection``): at every step (the Framework runs
  every 10 ticks) the most active behavior at or over the candidate threshold (0.8; ties:
  smaller scheme id, then the older behavior). While behaviors wait and none is chosen the
  threshold lowers linearly (0.01 per tick, the Framework's 0.1 per 10-tick run) down to a
  minimum (0, the Framework's floor); it is back at its start after a choice, and no choice
  follows another within the refractory period (80 ticks), during which it does not lower.
  Unlike the Framework it rests at its start while no behavior waits, so a long quiet spell
  does not make the next choice instant. It is a function of elapsed ticks, so the step
  period only rounds the tick of a choice up to the next step;
- ``"behavior_network"``: a Maes (1989) behavior network over the waiting behaviors (see
  ``behavior_network``); a scheme's ``deletes`` is its delete list, goals are declared in
  ``[procedural.behavior_network]``; the published activation is the module's. It has no
  refractory period (Maes has none): the chosen module leaves and theta starts again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from services.runtime import Core, Inputs, ModuleParams, Outputs
from services.runtime.declarations import check_activations, check_unique

from .behavior_network import BehaviorNetwork, BehaviorNetworkParams, Module


@dataclass(frozen=True)
class CheckPoint:
    """A check point of a scheme's expected result: a pattern the expectation codelet looks for."""

    id: str  # the check point's name, e.g. "holding"
    looks_for: list[str]  # node ids that must all be in the situation
    absent: list[str] = field(default_factory=list)  # node ids none of which may be in it
    seen: list[str] = field(default_factory=list)  # node ids each in it at some step since the codelet was made
    unseen: list[str] = field(default_factory=list)  # node ids none of which was in it since then

    def check(self) -> None:
        """It must look for something."""
        if not self.id:
            raise ValueError(f"id: expected a non-empty string, got {self.id!r}")
        if not self.looks_for:
            raise ValueError(f"looks_for: expected a non-empty list of node ids, got {self.looks_for!r}")

    def body(self) -> dict[str, Any]:
        """As in the expectation_codelet message (empty lists left out)."""
        out: dict[str, Any] = {"id": self.id, "looks_for": list(self.looks_for)}
        for name in ("absent", "seen", "unseen"):
            if getattr(self, name):
                out[name] = list(getattr(self, name))
        return out


@dataclass(frozen=True)
class Expectation:
    """The expectation codelet action selection makes when it selects a behavior of the scheme."""

    points: list[CheckPoint]  # the check points of the expected result
    ends: list[str] = field(default_factory=list)  # points whose broadcast ends the behavior
    codelet: str = ""  # the codelet's name (default "expectation:<scheme id>")
    base_activation: float = 1.0  # its base-level activation (Framework default codelet activation)
    refractory: int = 50  # ticks between its coalitions for one point (Framework default codelet refractory)
    threshold: float = 0.0  # a node counts as in the situation at or over this activation (0: whenever there)

    def check(self) -> None:
        """Points with unique ids; ends name points; activations in [0, 1]."""
        if not self.points:
            raise ValueError("points: expected at least one check point")
        for i, point in enumerate(self.points):
            try:
                point.check()
            except ValueError as exc:
                raise ValueError(f"points[{i}].{exc}") from None
        ids = check_unique(self.points, "points")
        for i, end in enumerate(self.ends):
            if end not in ids:
                raise ValueError(f"ends[{i}]: expected one of the points ({', '.join(sorted(ids))}), got {end!r}")
        check_activations(self, "base_activation", "threshold")
        if self.refractory < 0:
            raise ValueError(f"refractory: expected an integer >= 0, got {self.refractory!r}")


@dataclass(frozen=True)
class Scheme:
    """A scheme: in this context, this action is expected to bring about this result."""

    id: str  # the scheme's name
    context: list[str]  # node ids of its context
    action: str  # the action of the behavior (the SMS selects its motor plan template by it)
    result: list[str] = field(default_factory=list)  # node ids of its expected result
    base_activation: float = 0.0  # base-level activation: how reliably the action gives the result, in [0, 1]
    bindings: dict[str, str] = field(default_factory=dict)  # variable -> "node_id.attribute" of the broadcast
    deletes: list[str] = field(default_factory=list)  # node ids its action makes false (the behavior network's)
    expectation: Expectation | None = None  # the check points its expectation codelet looks for, if any

    def check(self) -> None:
        """A context to match, an action, bindings of the form node.attribute, a sound expectation."""
        if not self.context:
            raise ValueError(f"context: expected a non-empty list of node ids, got {self.context!r}")
        if not self.action:
            raise ValueError(f"action: expected a non-empty string, got {self.action!r}")
        if not 0.0 <= self.base_activation <= 1.0:
            raise ValueError(f"base_activation: expected a number in [0, 1], got {self.base_activation!r}")
        for variable, path in self.bindings.items():
            node, _, attribute = path.rpartition(".")
            if not node or not attribute:
                raise ValueError(f'bindings.{variable}: expected "node_id.attribute", got {path!r}')
        if self.expectation is not None:
            try:
                self.expectation.check()
            except ValueError as exc:
                raise ValueError(f"expectation.{exc}") from None

    def codelet(self, behavior: str) -> dict[str, Any] | None:
        """The expectation codelet for one of its behaviors, as the expectation_codelet message (None: none)."""
        e = self.expectation
        if e is None:
            return None
        return {
            "id": e.codelet or f"expectation:{self.id}",
            "behavior": behavior,
            "base_activation": e.base_activation,
            "refractory": e.refractory,
            "threshold": e.threshold,
            "points": [p.body() for p in e.points],
            "ends": list(e.ends),
        }


@dataclass(frozen=True)
class ProceduralParams(ModuleParams):
    """Procedural Memory's and Action Selection's parameters (ticks of 1 ms)."""

    schemes: list[Scheme] = field(default_factory=list)  # the schemes of Procedural Memory
    selection_threshold: float = 0.1  # scheme activation needed to instantiate it (Framework default)
    context_weight: float = 1.0  # weight of the context's match in a scheme's activation (Framework default)
    result_weight: float = 1.0  # weight of the result's desirability in it (the Framework's addingListWeight)
    behavior_decay: float = 0.005  # activation a waiting behavior loses per tick (ours)
    removal_threshold: float = 0.1  # at or under this a waiting behavior is dropped (Framework default)
    selection: Literal["basic", "behavior_network"] = "basic"  # the Framework's basic selection or Maes' network
    # the basic action selection's
    candidate_threshold: float = 0.8  # behavior activation needed to be chosen, at its start (Framework default)
    threshold_decay: float = 0.01  # how much the candidate threshold lowers per tick while behaviors wait
    threshold_minimum: float = 0.0  # the candidate threshold lowers no further (the Framework's floor)
    refractory: int = 80  # ticks after a choice before the next (Framework default)
    # the behavior network's (behavior_network.py)
    behavior_network: BehaviorNetworkParams = field(default_factory=BehaviorNetworkParams)  # Maes' parameters

    def check(self) -> None:
        """Thresholds are activations; scheme ids are unique; the selection is known."""
        super().check()
        if self.selection not in SELECTORS:
            expected = ", ".join(repr(s) for s in SELECTORS)
            raise ValueError(f"selection: expected one of {expected}, got {self.selection!r}")
        for name in ("selection_threshold", "candidate_threshold", "removal_threshold", "threshold_minimum"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name}: expected a number in [0, 1], got {value!r}")
        if self.threshold_minimum > self.candidate_threshold:
            raise ValueError(
                f"threshold_minimum: expected at most candidate_threshold ({self.candidate_threshold!r}), "
                f"got {self.threshold_minimum!r}"
            )
        for name in ("threshold_decay", "behavior_decay", "context_weight", "result_weight"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: expected a number >= 0, got {getattr(self, name)!r}")
        if self.refractory < 0:
            raise ValueError(f"refractory: expected an integer >= 0, got {self.refractory!r}")
        try:
            self.behavior_network.check()
        except ValueError as exc:
            raise ValueError(f"behavior_network.{exc}") from None
        check_unique(self.schemes, "schemes")


@dataclass
class Behavior:
    """An instantiated scheme waiting in action selection."""

    id: str
    scheme: Scheme
    bindings: dict[str, Any]
    activation: float
    order: int

    def body(self, activation: float | None = None) -> dict[str, Any]:
        """As the behavior message (with the selection's activation, if given)."""
        return {
            "id": self.id,
            "scheme": self.scheme.id,
            "action": self.scheme.action,
            "context": list(self.scheme.context),
            "result": list(self.scheme.result),
            "bindings": dict(self.bindings),
            "activation": self.activation if activation is None else activation,
        }


Content = dict[str, dict[str, Any]]  # a broadcast's nodes by id


def _activation(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return min(1.0, max(0.0, float(value)))


def _desirability(node: dict[str, Any]) -> float:
    """A node's desirability (how much it is wanted, as a goal), 0 when it has none."""
    value = _activation(node.get("desirability"))
    return 0.0 if value is None else value


def _scalar(value: Any) -> bool:
    """Whether a value fits a behavior binding (string, finite number or boolean)."""
    if isinstance(value, (str, bool)):
        return True
    return isinstance(value, (int, float)) and math.isfinite(value)


# ----- action selection: one small interface, two implementations ------------------------
class Selection(Protocol):
    """Chooses among the waiting behaviors at each step."""

    def choose(self, tick: int, waiting: list[Behavior], content: Content | None) -> tuple[Behavior, float] | None:
        """The behavior chosen at `tick` and the activation to publish, if any (the caller removes it).

        `waiting` is the pool after decay and this step's recruitment; `content` is the latest
        broadcast's content if one arrived since the last step, else None.
        """
        ...

    def threshold(self, tick: int) -> float:
        """The threshold a choice at `tick` would be held to, if nothing changes before."""
        ...


class BasicSelection:
    """The most active behavior over a candidate threshold that lowers while behaviors wait."""

    def __init__(self, params: ProceduralParams) -> None:
        self.p = params
        self.waiting: set[str] = set()  # ids waiting after the last step
        self.waiting_since: int | None = None  # tick from which behaviors have waited without a break
        self.refractory_until: int | None = None  # first tick after a choice at which another may be chosen

    def threshold(self, tick: int) -> float:
        """Its start value while nothing waits and through a refractory period, then lowering linearly."""
        if self.waiting_since is None:
            return self.p.candidate_threshold
        start = self.waiting_since if self.refractory_until is None else max(self.waiting_since, self.refractory_until)
        if tick <= start:
            return self.p.candidate_threshold
        lowered = round(self.p.candidate_threshold - self.p.threshold_decay * (tick - start), 12)  # no float noise
        return max(self.p.threshold_minimum, lowered)

    def choose(self, tick: int, waiting: list[Behavior], content: Content | None) -> tuple[Behavior, float] | None:
        if not waiting:
            self.waiting_since = None
        elif self.waiting_since is None or not any(b.id in self.waiting for b in waiting):
            self.waiting_since = tick  # the pool was empty (or emptied) since the last step
        chosen = None
        if self.refractory_until is None or tick >= self.refractory_until:
            threshold = self.threshold(tick)
            candidates = [b for b in waiting if b.activation >= threshold]
            if candidates:
                chosen = min(candidates, key=lambda b: (-b.activation, b.scheme.id, b.order))
                self.refractory_until = tick + self.p.refractory
        self.waiting = {b.id for b in waiting if b is not chosen}
        if not self.waiting:
            self.waiting_since = None
        return None if chosen is None else (chosen, chosen.activation)


class NetworkSelection:
    """The behavior network over the waiting behaviors (their ids name its modules)."""

    def __init__(self, params: ProceduralParams) -> None:
        self.network = BehaviorNetwork(params.behavior_network)

    @staticmethod
    def module(b: Behavior) -> Module:
        s = b.scheme
        return Module(b.id, tuple(s.context), tuple(s.result), tuple(s.deletes), (s.id, b.order), b.activation)

    def threshold(self, tick: int) -> float:
        return self.network.threshold(tick)

    def choose(self, tick: int, waiting: list[Behavior], content: Content | None) -> tuple[Behavior, float] | None:
        by_id = {b.id: b for b in waiting}
        chosen = self.network.step(tick, [self.module(b) for b in waiting], None if content is None else content)
        return None if chosen is None else (by_id[chosen[0].id], chosen[1])


SELECTORS: dict[str, type[BasicSelection] | type[NetworkSelection]] = {
    "basic": BasicSelection,
    "behavior_network": NetworkSelection,
}


class ProceduralCore(Core):
    """Recruits and instantiates schemes on each broadcast; selects one behavior at a time."""

    Params = ProceduralParams

    def __init__(self, params: ProceduralParams, seed: int) -> None:
        super().__init__(params, seed)
        self.p = params
        self.base = {s.id: s.base_activation for s in params.schemes}
        self.behaviors: list[Behavior] = []
        self.instantiated = 0
        self.last_tick: int | None = None
        self.selector: Selection = SELECTORS[params.selection](params)
        self.schemes = {s.id: s for s in params.schemes}
        self.under_way: dict[str, str] = {}  # scheme id -> its behavior under way (schemes with an expectation)

    # ----- procedural memory --------------------------------------------------------
    def scheme_activation(self, scheme: Scheme, content: Content) -> float | None:
        """A scheme's activation from a broadcast's content (None: neither its context nor a desired result in it)."""
        present = [content[n]["activation"] for n in scheme.context if n in content]
        desired = [d for n in scheme.result if n in content and (d := _desirability(content[n])) > 0.0]
        if not present and not desired:
            return None
        by_context = self.p.context_weight * sum(present) / len(scheme.context)
        by_result = self.p.result_weight * sum(desired) / len(scheme.result) if desired else 0.0
        return min(1.0, by_context + by_result + self.base[scheme.id])

    @staticmethod
    def bind(scheme: Scheme, content: Content) -> dict[str, Any]:
        """The scheme's variables bound from the broadcast's nodes (unresolvable ones left out)."""
        bound = {}
        for variable, path in scheme.bindings.items():
            node_id, _, attribute = path.rpartition(".")
            node = content.get(node_id)
            if node is not None and attribute in node and _scalar(node[attribute]):
                bound[variable] = node[attribute]
        return bound

    @staticmethod
    def content(coalition: dict[str, Any]) -> Content:
        """A coalition's well-formed nodes by id, activations clipped to [0, 1]."""
        content: Content = {}
        for node in coalition.get("nodes") or []:
            if isinstance(node, dict) and isinstance(node.get("id"), str):
                activation = _activation(node.get("activation"))
                if activation is not None:
                    content[node["id"]] = {**node, "activation": activation}
        return content

    def recruit(self, content: Content) -> None:
        """Instantiate every scheme the broadcast content activates enough (none whose behavior is under way)."""
        for scheme in self.p.schemes:
            if scheme.id in self.under_way:
                continue
            activation = self.scheme_activation(scheme, content)
            if activation is None or activation < self.p.selection_threshold:
                continue
            bindings = self.bind(scheme, content)
            same = next((b for b in self.behaviors if b.scheme.id == scheme.id and b.bindings == bindings), None)
            if same is not None:
                same.activation = max(same.activation, activation)
                continue
            self.behaviors.append(
                Behavior(f"{scheme.id}-{self.instantiated}", scheme, bindings, activation, self.instantiated)
            )
            self.instantiated += 1

    def end(self, content: Content) -> None:
        """A broadcast that carries an end point of a behavior under way ends it."""
        for node_id, node in content.items():
            for scheme_id, behavior in list(self.under_way.items()):
                expectation = self.schemes[scheme_id].expectation
                if node.get("behavior") == behavior and expectation is not None and node_id in expectation.ends:
                    del self.under_way[scheme_id]

    def decay(self, ticks: int) -> None:
        """Linear decay of waiting behaviors over `ticks`, then removal at or under the threshold."""
        if ticks > 0:
            for b in self.behaviors:
                b.activation = max(0.0, b.activation - self.p.behavior_decay * ticks)
        self.behaviors = [b for b in self.behaviors if b.activation > self.p.removal_threshold]

    # ----- the step -----------------------------------------------------------------
    def step(self, tick: int, inputs: Inputs) -> Outputs:
        """Decay, end and recruit by each broadcast, then let the selection choose at most one behavior."""
        self.decay(0 if self.last_tick is None else tick - self.last_tick)
        self.last_tick = tick
        latest: Content | None = None
        for message in inputs.get("broadcast", []):
            coalition = message.body.get("coalition")
            if isinstance(coalition, dict):
                latest = self.content(coalition)
                self.end(latest)
                self.recruit(latest)
        choice = self.selector.choose(tick, self.behaviors, latest)
        if choice is None:
            return {}
        chosen, activation = choice
        self.behaviors.remove(chosen)
        outputs: Outputs = {"behavior": [chosen.body(min(1.0, max(0.0, activation)))]}
        codelet = chosen.scheme.codelet(chosen.id)
        if codelet is not None:  # the behavior is under way; its expectation codelet goes to attention
            self.under_way[chosen.scheme.id] = chosen.id
            self.behaviors = [b for b in self.behaviors if b.scheme.id != chosen.scheme.id]
            outputs["expectation"] = [codelet]
        return outputs
