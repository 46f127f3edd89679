"""Perceptual Associative Memory (PAM): nodes excited by feature detectors, the percept.

PAM recognises higher-level features (objects, categories, events) from Sensory
Memory's low-level features; what it recognises makes up the percept sent to the
Workspace (Dong 2016, ch. 2). The mechanics follow the LIDA Framework's PAM:

- a feature binding excites its node by feature value x weight each time a features
  message arrives (the Framework's feature detectors calling ``receiveExcitation``; a
  list of features is a conjunction: the smallest of their values counts);
- an excited node whose total activation reaches the propagation threshold passes
  total x upscale x link weight on to its parents (the sinks of its links), which pass
  it on in turn (``UpscalePropagationStrategy``; Framework defaults upscale 0.6 and
  propagation threshold 0.05);
- current activation decays linearly per tick (``LinearDecayStrategy``);
- total activation = min(1, base-level + current); nodes whose total reaches the percept
  threshold (Framework default 0.7) form the percept, published every step it is not empty,
  and once, empty, on the step it became empty (so the workspace's perceptual buffer empties);
- the conscious broadcast reaches PAM (port ``broadcast``), which learns from it by the
  declared ``learning``: ``"none"`` (the Framework's PAM leaves learning a to-do), or
  ``"base_level"``: each PAM node in a broadcast has its base-level activation reinforced by
  ``base_level.rate`` x its activation there (the Framework's linear excite strategy on
  ``reinforceBaseLevelActivation``), up to ``base_level.maximum``, which stays under the
  percept threshold so that a learnt node is recognised sooner but never without its
  features; the learnt part decays linearly by ``base_level.decay`` per tick, down to the
  node's declared base-level. Long-term memory kept in the process (a new run starts from
  the declaration).

A semantic attribute turns a sensed quantity into a category on a node, e.g. the
object's width (feature ``object_width``) into ``size = "small"`` below 0.03 m: the
semantic value the SMS's context specification uses (Dong 2016, ch. 4).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from services.runtime import Core, Inputs, ModuleParams, Outputs
from services.runtime.declarations import check_activations, check_unique

Scalar = str | float | bool


@dataclass(frozen=True)
class PamNode:
    """A node of PAM."""

    id: str  # its name, as percepts, situations and schemes refer to it
    base_activation: float = 0.0  # base-level activation (long-term memory), in [0, 1]
    decay: float = 0.01  # current activation lost per tick (1.0 fades to 0.7 in 30 ticks)
    attributes: dict[str, Scalar] = field(default_factory=dict)  # fixed attributes copied into the percept

    def check(self) -> None:
        """Activations live in [0, 1]; attribute names must not hide id or activation."""
        if not self.id:
            raise ValueError(f"id: expected a non-empty string, got {self.id!r}")
        if not 0.0 <= self.base_activation <= 1.0:
            raise ValueError(f"base_activation: expected a number in [0, 1], got {self.base_activation!r}")
        if not self.decay >= 0.0:
            raise ValueError(f"decay: expected a number >= 0, got {self.decay!r}")
        for name in ("id", "activation"):
            if name in self.attributes:
                raise ValueError(f"attributes.{name}: expected another attribute name, got {name!r}")


@dataclass(frozen=True)
class PamLink:
    """A link: activation flows from source (the child) to sink (its parent or category)."""

    source: str  # the child node's id
    sink: str  # the parent node's id
    weight: float = 1.0  # scales what passes along the link, in [0, 1]

    def check(self) -> None:
        """Weights are activations."""
        if not 0.0 <= self.weight <= 1.0:
            raise ValueError(f"weight: expected a number in [0, 1], got {self.weight!r}")


@dataclass(frozen=True)
class FeatureBinding:
    """A feature detector's output exciting a node."""

    feature: str | list[str]  # a feature name, or a list of them that must all be present (a conjunction)
    node: str  # the node it excites
    weight: float = 1.0  # excitation per unit of feature value (negative inhibits)

    @property
    def features(self) -> list[str]:
        """The bound features as a list."""
        return [self.feature] if isinstance(self.feature, str) else list(self.feature)

    def check(self) -> None:
        """At least one feature; a finite weight."""
        if not self.features or not all(self.features):
            raise ValueError(f"feature: expected a feature name or a non-empty list of them, got {self.feature!r}")
        if not math.isfinite(self.weight):
            raise ValueError(f"weight: expected a finite number, got {self.weight!r}")


@dataclass(frozen=True)
class SemanticAttribute:
    """A category of a sensed quantity attached to a node as an attribute."""

    node: str  # the node that carries it
    attribute: str  # the attribute's name, e.g. "size"
    feature: str  # the feature holding the quantity, e.g. "object_width"
    bounds: list[float] = field(default_factory=list)  # ascending boundaries between the labels
    labels: list[str] = field(default_factory=list)  # len(bounds) + 1 labels, the lowest range first
    value_attribute: str = ""  # if set, the raw quantity is attached too, under this name

    def label(self, value: float) -> str:
        """The label of a value (a value on a boundary takes the upper label)."""
        return self.labels[bisect.bisect_right(self.bounds, value)]

    def check(self) -> None:
        """Labels must cover every range between the bounds."""
        if len(self.labels) != len(self.bounds) + 1:
            raise ValueError(
                f"labels: expected {len(self.bounds) + 1} labels for {len(self.bounds)} bounds, got {self.labels!r}"
            )
        if not all(math.isfinite(b) for b in self.bounds) or any(
            a >= b for a, b in zip(self.bounds, self.bounds[1:], strict=False)
        ):
            raise ValueError(f"bounds: expected strictly ascending finite numbers, got {self.bounds!r}")
        if not self.attribute or self.attribute in ("id", "activation"):
            raise ValueError(f"attribute: expected a name other than id and activation, got {self.attribute!r}")
        if self.value_attribute in ("id", "activation", self.attribute):
            raise ValueError(f"value_attribute: expected another name, got {self.value_attribute!r}")


@dataclass(frozen=True)
class BaseLevelLearningParams:
    """How the broadcast reinforces PAM nodes' base-level activations (``learning = "base_level"``)."""

    rate: float = 0.1  # base-level gained per broadcast, x the node's activation in it
    decay: float = 0.0  # learnt base-level lost per tick (down to the declared base-level)
    maximum: float = 0.5  # learnt base-level stays at or under this (under the percept threshold)

    def check(self) -> None:
        """Activations in [0, 1]; a decay >= 0."""
        check_activations(self, "rate", "maximum")
        if not self.decay >= 0.0:
            raise ValueError(f"decay: expected a number >= 0, got {self.decay!r}")


@dataclass(frozen=True)
class PerceptionParams(ModuleParams):
    """PAM's parameters: its nodes, links, feature bindings and semantic attributes, and the Framework's rates."""

    nodes: list[PamNode] = field(default_factory=list)  # PAM's nodes
    links: list[PamLink] = field(default_factory=list)  # links from child nodes to their parents
    bindings: list[FeatureBinding] = field(default_factory=list)  # features exciting the nodes
    semantics: list[SemanticAttribute] = field(default_factory=list)  # categories of sensed quantities on nodes
    percept_threshold: float = 0.7  # total activation a node needs to join the percept (Framework default)
    upscale: float = 0.6  # share of a node's total activation passed to its parents (Framework default)
    propagation_threshold: float = 0.05  # total activation a node needs to pass any on (Framework default)
    learning: Literal["none", "base_level"] = "none"  # how the broadcast changes PAM (none: it does not)
    base_level: BaseLevelLearningParams = field(default_factory=BaseLevelLearningParams)  # base-level learning's

    def check(self) -> None:
        """Every reference names a declared node; thresholds are activations; the learning is known."""
        super().check()
        check_activations(self, "percept_threshold", "upscale", "propagation_threshold")
        if self.learning not in LEARNING:
            expected = ", ".join(repr(k) for k in LEARNING)
            raise ValueError(f"learning: expected one of {expected}, got {self.learning!r}")
        try:
            self.base_level.check()
        except ValueError as exc:
            raise ValueError(f"base_level.{exc}") from None
        if self.learning == "base_level" and not self.base_level.maximum < self.percept_threshold:
            raise ValueError(
                f"base_level.maximum: expected a number under percept_threshold ({self.percept_threshold!r}), "
                f"got {self.base_level.maximum!r}"
            )
        ids = check_unique(self.nodes, "nodes")
        refs = [(f"links[{i}].source", link.source) for i, link in enumerate(self.links)]
        refs += [(f"links[{i}].sink", link.sink) for i, link in enumerate(self.links)]
        refs += [(f"bindings[{i}].node", b.node) for i, b in enumerate(self.bindings)]
        refs += [(f"semantics[{i}].node", s.node) for i, s in enumerate(self.semantics)]
        for where, ref in refs:
            if ref not in ids:
                raise ValueError(f"{where}: expected a declared node id, got {ref!r}")


# ----- learning from the broadcast: one small interface, two implementations --------------
class Learning(Protocol):
    """What PAM does with the conscious broadcast."""

    def learn(self, base: dict[str, float], content: list[dict[str, Any]]) -> None:
        """Change base-level activations (by node id) from one broadcast's nodes."""
        ...

    def decay(self, base: dict[str, float], ticks: int) -> None:
        """Let learnt base-level activations fade over `ticks`."""
        ...


class NoLearning:
    """The broadcast changes nothing in PAM."""

    def __init__(self, params: PerceptionParams) -> None:
        pass

    def learn(self, base: dict[str, float], content: list[dict[str, Any]]) -> None:
        pass

    def decay(self, base: dict[str, float], ticks: int) -> None:
        pass


class BaseLevelLearning:
    """Broadcast nodes' base-level activations are reinforced; the learnt part decays linearly."""

    def __init__(self, params: PerceptionParams) -> None:
        self.p = params.base_level
        self.floor = {n.id: n.base_activation for n in params.nodes}  # the declared base-levels

    def learn(self, base: dict[str, float], content: list[dict[str, Any]]) -> None:
        for node in content:
            node_id, activation = node.get("id"), node.get("activation")
            if node_id in base and _finite(activation):
                ceiling = max(self.floor[node_id], self.p.maximum)
                gained = self.p.rate * min(1.0, max(0.0, float(activation)))
                base[node_id] = min(ceiling, base[node_id] + gained)

    def decay(self, base: dict[str, float], ticks: int) -> None:
        if ticks <= 0 or self.p.decay == 0.0:
            return
        for node_id, value in base.items():
            base[node_id] = max(self.floor[node_id], value - self.p.decay * ticks)


LEARNING: dict[str, type[NoLearning] | type[BaseLevelLearning]] = {
    "none": NoLearning,
    "base_level": BaseLevelLearning,
}


class PerceptionCore(Core):
    """PAM: excites, propagates, decays and thresholds its nodes every step."""

    Params = PerceptionParams

    def __init__(self, params: PerceptionParams, seed: int) -> None:
        super().__init__(params, seed)
        self.p = params
        self.nodes = {n.id: n for n in params.nodes}
        self.base = {n.id: n.base_activation for n in params.nodes}
        self.current = {n.id: 0.0 for n in params.nodes}
        self.parents: dict[str, list[PamLink]] = {n.id: [] for n in params.nodes}
        for link in params.links:
            self.parents[link.source].append(link)
        self.sensed: dict[str, float] = {}  # latest value of each feature a semantic attribute reads
        self.learning: Learning = LEARNING[params.learning](params)
        self.last_tick: int | None = None
        self._published = False

    # ----- activation --------------------------------------------------------------
    def total(self, node: str) -> float:
        """Total activation: base-level plus current, at most 1."""
        return min(1.0, self.base[node] + self.current[node])

    def decay(self, ticks: int) -> None:
        """Linear decay of every node's current activation over `ticks` ticks."""
        if ticks <= 0:
            return
        for node_id, value in self.current.items():
            self.current[node_id] = max(0.0, value - self.nodes[node_id].decay * ticks)

    def excite(self, node: str, amount: float) -> None:
        """Add `amount` to a node; positive excitation then spreads to its parents."""
        self.current[node] = min(1.0, max(0.0, self.current[node] + amount))
        if amount <= 0.0:
            return
        frontier, visited = [node], {node}
        while frontier:
            child = frontier.pop(0)
            total = self.total(child)
            if total < self.p.propagation_threshold:
                continue
            for link in self.parents[child]:
                if link.sink in visited:
                    continue
                visited.add(link.sink)
                passed = total * self.p.upscale * link.weight
                self.current[link.sink] = min(1.0, self.current[link.sink] + passed)
                if passed > 0.0:
                    frontier.append(link.sink)

    def receive(self, features: dict[str, Any]) -> None:
        """One features message: remember sensed quantities, excite the bound nodes."""
        values = {k: float(v) for k, v in features.items() if _finite(v)}
        for semantic in self.p.semantics:
            if semantic.feature in values:
                self.sensed[semantic.feature] = values[semantic.feature]
        for binding in self.p.bindings:
            names = binding.features
            if not all(n in values for n in names):
                continue
            amount = min(values[n] for n in names) * binding.weight
            if amount != 0.0:
                self.excite(binding.node, amount)

    # ----- the percept --------------------------------------------------------------
    def attributes(self, node: str) -> dict[str, Any]:
        """A node's declared attributes plus its semantic ones (when their quantity was sensed)."""
        attrs: dict[str, Any] = dict(self.nodes[node].attributes)
        for semantic in self.p.semantics:
            if semantic.node == node and semantic.feature in self.sensed:
                value = self.sensed[semantic.feature]
                attrs[semantic.attribute] = semantic.label(value)
                if semantic.value_attribute:
                    attrs[semantic.value_attribute] = value
        return attrs

    def percept(self) -> dict[str, Any]:
        """Nodes at or over the percept threshold, and the links among them."""
        nodes = []
        for node in self.nodes:
            total = self.total(node)
            if total >= self.p.percept_threshold:
                nodes.append({**self.attributes(node), "id": node, "activation": total})
        inside = {n["id"] for n in nodes}
        links = [
            {"source": link.source, "sink": link.sink, "activation": link.weight}
            for link in self.p.links
            if link.source in inside and link.sink in inside
        ]
        return {"nodes": nodes, "links": links}

    def step(self, tick: int, inputs: Inputs) -> Outputs:
        """Decay for the ticks since the last step, learn from broadcasts, take the features, publish the percept."""
        if self.last_tick is not None:
            self.decay(tick - self.last_tick)
            self.learning.decay(self.base, tick - self.last_tick)
        self.last_tick = tick
        for message in inputs.get("broadcast", []):
            coalition = message.body.get("coalition")
            nodes = coalition.get("nodes") if isinstance(coalition, dict) else None
            if isinstance(nodes, list):
                self.learning.learn(self.base, [n for n in nodes if isinstance(n, dict)])
        for message in inputs.get("features", []):
            features = message.body.get("features")
            if isinstance(features, dict):
                self.receive(features)
        percept = self.percept()
        if percept["nodes"]:
            self._published = True
            return {"percept": [percept]}
        if self._published:
            self._published = False
            return {"percept": [percept]}
        return {}


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
