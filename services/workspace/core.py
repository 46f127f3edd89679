"""The Workspace: the Current Situational Model, structure-building codelets, the conscious contents queue.

Percepts update the agent's understanding of its current situation in the Current
Situational Model (CSM); structure-building codelets build higher, more abstract
structures from it; the Conscious Contents Queue keeps the last few broadcasts, which
help update the situation (Dong 2016, ch. 2). Here:

- the CSM is a graph of nodes (id, activation, attributes) and links (source, sink,
  activation); a percept is merged in: a node's activation becomes max(old, new) and its
  attributes are updated, new nodes and links are added;
- activations decay linearly per tick; a node at or under the removal threshold leaves
  the CSM with its links (the Framework's ``isRemovable``);
- each broadcast joins the queue (the last ``queue_length`` are kept) and its content is
  refreshed in the CSM: merged in like a percept, once, when it arrives;
- a structure-building codelet reads the workspace's buffers as the Framework's do: the CSM
  (``requires``: nodes that must all be there), the conscious contents queue (``conscious``:
  nodes that must be in one of the broadcasts it keeps, i.e. that the agent has attended to)
  and the perceptual buffer, the latest percept (``unperceived``: nodes it must not hold now).
  While all of that holds it builds (or refreshes) its composite node in the CSM, with
  activation = the codelet's activation x the mean activation of the required nodes, linked
  from each of them, and with ``attributes`` bound from them (``"node.attribute"``, as scheme
  bindings are; ``"node.id"`` is the node's id). With ``retract`` the node (and its links) is
  taken down on the step its conditions stop holding, so that the structure stands only
  while what it was built from does; without, it is left to decay (the Framework's way);
- the situation is published every step in which the CSM is not empty, and once, empty,
  on the step it became empty, so that attention drops its copy.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from services.runtime import Core, Inputs, ModuleParams, Outputs
from services.runtime.declarations import check_unique


@dataclass(frozen=True)
class StructureBuildingCodelet:
    """Builds a composite node when all the nodes it requires are in the CSM."""

    id: str  # the codelet's name
    requires: list[str]  # node ids that must all be in the CSM
    builds: str  # the id of the node it adds
    activation: float = 1.0  # scales the built node's activation (x mean activation of the required nodes)
    conscious: list[str] = field(default_factory=list)  # node ids that must be in the conscious contents queue
    unperceived: list[str] = field(default_factory=list)  # node ids the latest percept must not hold
    attributes: dict[str, str] = field(default_factory=dict)  # attribute -> "node_id.attribute" of a required node
    retract: bool = False  # take the built node down when its conditions stop holding (else it decays)

    def check(self) -> None:
        """It needs something to require, an activation in [0, 1], attributes read from required nodes."""
        if not self.requires:
            raise ValueError(f"requires: expected a non-empty list of node ids, got {self.requires!r}")
        if self.builds in self.requires:
            raise ValueError(f"builds: expected a node it does not require, got {self.builds!r}")
        if not 0.0 <= self.activation <= 1.0:
            raise ValueError(f"activation: expected a number in [0, 1], got {self.activation!r}")
        for name, path in self.attributes.items():
            node, _, attribute = path.rpartition(".")
            if name in ("id", "activation", "built_by"):
                raise ValueError(f"attributes.{name}: expected another attribute name, got {name!r}")
            if node not in self.requires or not attribute:
                raise ValueError(
                    f'attributes.{name}: expected "node_id.attribute" of a required node '
                    f"({', '.join(self.requires)}), got {path!r}"
                )


@dataclass(frozen=True)
class WorkspaceParams(ModuleParams):
    """The Workspace's parameters: the CSM's rates, the queue's length, the structure-building codelets."""

    decay: float = 0.005  # activation a CSM node or link loses per tick (1.0 to 0.05 in 190 ticks)
    removal_threshold: float = 0.05  # at or under this activation a node or link leaves the CSM
    queue_length: int = 20  # broadcasts the conscious contents queue keeps
    codelets: list[StructureBuildingCodelet] = field(default_factory=list)  # structure-building codelets
    # Per tick, the share of a percept node's activation the CSM takes in (ours). 0 merges by max, as the
    # Framework does; > 0 builds the situational model over time from repeated percepts, which is what
    # puts the conscious broadcast some 150 ms after recognition (Madl, Baars & Franklin 2011).
    integration_rate: float = 0.0

    def check(self) -> None:
        """Rates and thresholds are activations; codelet ids are unique."""
        super().check()
        if not self.decay >= 0.0:
            raise ValueError(f"decay: expected a number >= 0, got {self.decay!r}")
        if not 0.0 <= self.removal_threshold < 1.0:
            raise ValueError(f"removal_threshold: expected a number in [0, 1), got {self.removal_threshold!r}")
        if not 0.0 <= self.integration_rate <= 1.0:
            raise ValueError(f"integration_rate: expected a number in [0, 1], got {self.integration_rate!r}")
        if self.queue_length < 1:
            raise ValueError(f"queue_length: expected an integer >= 1, got {self.queue_length!r}")
        check_unique(self.codelets, "codelets")


def _activation(value: Any) -> float | None:
    """An activation from a message, clamped to [0, 1]; None if it is not a finite number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return min(1.0, max(0.0, float(value)))


class WorkspaceCore(Core):
    """Keeps the CSM and the conscious contents queue; publishes the situation."""

    Params = WorkspaceParams

    def __init__(self, params: WorkspaceParams, seed: int) -> None:
        super().__init__(params, seed)
        self.p = params
        self.nodes: dict[str, dict[str, Any]] = {}  # id -> {"activation": a, **attributes}
        self.links: dict[tuple[str, str], dict[str, Any]] = {}  # (source, sink) -> {"activation": a, ...}
        self.queue: deque[dict[str, Any]] = deque(maxlen=params.queue_length)  # conscious contents, oldest first
        self.perceived: set[str] = set()  # the perceptual buffer: node ids of the latest percept
        self.last_tick: int | None = None
        self._published = False

    # ----- the CSM -----------------------------------------------------------------
    def decay(self, ticks: int) -> None:
        """Linear decay over `ticks`, then removal of what is at or under the threshold."""
        if ticks > 0:
            loss = self.p.decay * ticks
            for item in [*self.nodes.values(), *self.links.values()]:
                item["activation"] = max(0.0, item["activation"] - loss)
        limit = self.p.removal_threshold
        self.nodes = {k: v for k, v in self.nodes.items() if v["activation"] > limit}
        self.links = {
            k: v for k, v in self.links.items() if v["activation"] > limit and k[0] in self.nodes and k[1] in self.nodes
        }

    def merge_node(self, node: dict[str, Any]) -> None:
        """Merge one node: max of the activations, attributes updated."""
        node_id, activation = node.get("id"), _activation(node.get("activation"))
        if not isinstance(node_id, str) or activation is None:
            return
        attrs = {k: v for k, v in node.items() if k not in ("id", "activation")}
        old = self.nodes.get(node_id)
        if old is None:
            self.nodes[node_id] = {**attrs, "activation": activation}
        else:
            old.update(attrs)
            old["activation"] = max(old["activation"], activation)

    def merge_link(self, link: dict[str, Any]) -> None:
        """Merge one link the same way."""
        source, sink, activation = link.get("source"), link.get("sink"), _activation(link.get("activation"))
        if not isinstance(source, str) or not isinstance(sink, str) or activation is None:
            return
        attrs = {k: v for k, v in link.items() if k not in ("source", "sink", "activation")}
        old = self.links.get((source, sink))
        if old is None:
            self.links[(source, sink)] = {**attrs, "activation": activation}
        else:
            old.update(attrs)
            old["activation"] = max(old["activation"], activation)

    def integrate(self, percept: dict[str, Any], ticks: int) -> None:
        """Take in a percept over `ticks`: each node gains integration_rate x its activation per tick."""
        for node in percept.get("nodes") or []:
            if not isinstance(node, dict):
                continue
            node_id, activation = node.get("id"), _activation(node.get("activation"))
            if not isinstance(node_id, str) or activation is None:
                continue
            gain = self.p.integration_rate * max(ticks, 1) * activation
            old = self.nodes.get(node_id, {"activation": 0.0})
            attrs = {k: v for k, v in node.items() if k not in ("id", "activation")}
            self.nodes[node_id] = {**old, **attrs, "activation": min(1.0, old["activation"] + gain)}
        for link in percept.get("links") or []:
            if isinstance(link, dict):
                self.merge_link(link)

    def merge(self, structure: dict[str, Any]) -> None:
        """Merge a percept (or a broadcast's content): its nodes, then its links."""
        for node in structure.get("nodes") or []:
            if isinstance(node, dict):
                self.merge_node(node)
        for link in structure.get("links") or []:
            if isinstance(link, dict):
                self.merge_link(link)

    def conscious(self) -> set[str]:
        """Node ids in the conscious contents queue."""
        return {
            n["id"]
            for body in self.queue
            for n in body["coalition"].get("nodes") or []
            if isinstance(n, dict) and isinstance(n.get("id"), str)
        }

    def build_structures(self) -> None:
        """Run every structure-building codelet once."""
        conscious = self.conscious() if any(c.conscious for c in self.p.codelets) else set()
        for codelet in self.p.codelets:
            holds = (
                all(n in self.nodes for n in codelet.requires)
                and all(n in conscious for n in codelet.conscious)
                and not any(n in self.perceived for n in codelet.unperceived)
            )
            if not holds:
                if codelet.retract and self.nodes.get(codelet.builds, {}).get("built_by") == codelet.id:
                    del self.nodes[codelet.builds]
                    self.links = {k: v for k, v in self.links.items() if codelet.builds not in k}
                continue
            mean = sum(self.nodes[n]["activation"] for n in codelet.requires) / len(codelet.requires)
            activation = codelet.activation * mean
            node = {"id": codelet.builds, "activation": activation, "built_by": codelet.id}
            for name, path in codelet.attributes.items():
                source, _, attribute = path.rpartition(".")
                value = source if attribute == "id" else self.nodes[source].get(attribute)
                if value is not None:
                    node[name] = value
            self.merge_node(node)
            for required in codelet.requires:
                self.merge_link({"source": required, "sink": codelet.builds, "activation": activation})

    def situation(self) -> dict[str, Any]:
        """The CSM's content as a situation body (nodes and links sorted by id)."""
        nodes = [{**self.nodes[k], "id": k} for k in sorted(self.nodes)]
        links = [
            {**self.links[k], "source": k[0], "sink": k[1]}
            for k in sorted(self.links)
            if k[0] in self.nodes and k[1] in self.nodes
        ]
        return {"nodes": nodes, "links": links}

    # ----- the step ------------------------------------------------------------------
    def step(self, tick: int, inputs: Inputs) -> Outputs:
        """Decay, refresh broadcasts, merge percepts, build structures, publish the situation."""
        elapsed = self.p.period if self.last_tick is None else tick - self.last_tick
        self.decay(0 if self.last_tick is None else elapsed)
        self.last_tick = tick
        for message in inputs.get("broadcast", []):
            coalition = message.body.get("coalition")
            if isinstance(coalition, dict):
                self.queue.append(message.body)
                self.merge({"nodes": coalition.get("nodes")})
        percepts = inputs.get("percept", [])
        if percepts:
            nodes = percepts[-1].body.get("nodes") or []
            self.perceived = {n["id"] for n in nodes if isinstance(n, dict) and isinstance(n.get("id"), str)}
        for message in percepts:  # after the broadcasts: a percept's attributes are fresher
            if self.p.integration_rate > 0:
                self.integrate(message.body, elapsed // len(percepts))
            else:
                self.merge(message.body)
        self.build_structures()
        if self.nodes:
            self._published = True
            return {"situation": [self.situation()]}
        if self._published:
            self._published = False
            return {"situation": [{"nodes": [], "links": []}]}
        return {}
