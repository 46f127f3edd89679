"""A Maes-style behavior network (Maes 1989, "How to do the right thing"): the alternative action selection.

The LIDA Framework offers it beside the basic selection (``BehaviorNetwork``). The waiting
behaviors are the competence modules: a module's preconditions are its scheme's context,
its add list the scheme's result, its delete list the scheme's ``deletes``. A proposition
is a node id; it is true when the node is in the current broadcast content (the latest
broadcast's nodes). Goals and protected goals are declared node ids.

Every tick (Maes' time step, here one tick of 1 ms) each module x receives, from its
activation alpha at the start of the tick (all modules are updated at once, as in Maes):

- from the state: for every true precondition j, phi / #M(j) / |c(x)|;
- from the goals: for every goal j not yet true in its add list, gamma / #A(j) / |a(x)|;
- from the protected goals: for every true protected goal j in its delete list, it loses
  delta / #U(j) / |d(x)|;
- backward: every non-executable module y gives, for every false precondition j, to each
  other x with j in its add list, spread x alpha_y / #A(j) / |a(x)|;
- forward: every executable module y gives, for every false proposition j of its add list,
  to each other x with j among its preconditions, spread x alpha_y x (phi/gamma) / #M(j) / |c(x)|;
- inhibition: every module y takes from each other x that deletes one of y's true
  preconditions j spread x alpha_y x (delta/gamma) / #U(j) / |d(x)|, except that of two
  modules that delete each other's true preconditions only the more active one inhibits;

with M(j), A(j), U(j) the modules with j among their preconditions, add list, delete list.
Activations are then kept at least 0 and normalised so that their mean is pi (Maes keeps the
total activation constant), at most 1. A module is selected when it is executable (every
precondition true) and its activation exceeds theta; the most active wins (ties: smaller
scheme id, then the older behavior). theta is reset to its initial value after a selection
and, each tick nothing is selected while a module waits, lowered by a fraction (Maes: 10%
per time step), not below a floor; it rests at its initial value while no module waits (so a
quiet spell does not make the next selection instant).

Maes' own values (20 phi, 70 gamma, 50 delta, 20 pi, 45 theta, in units where activation
has no upper bound) are divided by 100 to fit activations in [0, 1]; her time step is taken
as 10 ticks (the Framework's action selection period), so the per-tick inputs are a tenth
of hers (phi 0.02, gamma 0.07, delta 0.05), module-to-module spreading passes a tenth of
her amount (spread 0.1), and theta loses 1% a tick (0.99 ** 10 ~ 0.90, her 10% a step).
pi and theta are levels, not rates: 0.2 and 0.45.

The network is pure and deterministic: the same modules, states and ticks give the same
activations and choices. Selection is tried at the core's steps; between two steps the
network runs one tick at a time with the state and modules it had, so only the moment a
choice is published depends on the step period (rounded up to the next step).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

SETTLED = 1e-12  # a tick changing no activation by more than this is a fixed point: the rest of the interval is skipped


@dataclass(frozen=True)
class BehaviorNetworkParams:
    """The behavior network's parameters (per tick of 1 ms; Maes' values scaled, see the module doc)."""

    goals: list[str] = field(default_factory=list)  # node ids the agent wants true (none by default)
    protected_goals: list[str] = field(default_factory=list)  # node ids to keep true once true (none by default)
    phi: float = 0.02  # input from each true proposition per tick (Maes 20 per step)
    gamma: float = 0.07  # input from each goal per tick (Maes 70 per step)
    delta: float = 0.05  # taken by each protected goal per tick (Maes 50 per step)
    spread: float = 0.1  # fraction of Maes' module-to-module spreading passed per tick (her step = 10 ticks)
    pi: float = 0.2  # mean activation level the normalisation keeps (Maes 20)
    theta: float = 0.45  # initial selection threshold (Maes 45)
    theta_reduction: float = 0.01  # fraction theta loses each tick nothing is selected (Maes 10% per step)
    theta_minimum: float = 0.0  # theta is not lowered below this (ours; Maes has no floor)

    def check(self) -> None:
        """Rates are non-negative, gamma positive (it divides), levels and fractions in their ranges."""
        for name in ("phi", "delta", "spread"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: expected a number >= 0, got {getattr(self, name)!r}")
        if not self.gamma > 0.0:
            raise ValueError(f"gamma: expected a number > 0, got {self.gamma!r}")
        if not 0.0 < self.pi <= 1.0:
            raise ValueError(f"pi: expected a number in (0, 1], got {self.pi!r}")
        if not 0.0 <= self.theta <= 1.0:
            raise ValueError(f"theta: expected a number in [0, 1], got {self.theta!r}")
        if not 0.0 <= self.theta_reduction < 1.0:
            raise ValueError(f"theta_reduction: expected a number in [0, 1), got {self.theta_reduction!r}")
        if not 0.0 <= self.theta_minimum <= self.theta:
            raise ValueError(f"theta_minimum: expected a number in [0, theta], got {self.theta_minimum!r}")
        for name in ("goals", "protected_goals"):
            for i, goal in enumerate(getattr(self, name)):
                if not goal:
                    raise ValueError(f"{name}[{i}]: expected a node id, got {goal!r}")


@dataclass(frozen=True)
class Module:
    """A competence module: a waiting behavior seen by the network."""

    id: str  # the behavior's id
    preconditions: tuple[str, ...]  # its scheme's context
    adds: tuple[str, ...] = ()  # its scheme's result
    deletes: tuple[str, ...] = ()  # its scheme's deletes
    rank: tuple = ()  # tie-break among equally active candidates (smaller first)
    strength: float = 1.0  # its instantiation activation in [0, 1]: it enters at pi x strength (ours)


@dataclass(frozen=True)
class _Links:
    """The modules by each proposition they need (pre), make true (add) or make false (delete)."""

    pre: dict[str, list[Module]]
    add: dict[str, list[Module]]
    delete: dict[str, list[Module]]


def _index(modules: list[Module], lists: str) -> dict[str, list[Module]]:
    index: dict[str, list[Module]] = {}
    for m in modules:
        for j in dict.fromkeys(getattr(m, lists)):
            index.setdefault(j, []).append(m)
    return index


class BehaviorNetwork:
    """Activations of the waiting modules, the current state and theta, advanced tick by tick."""

    def __init__(self, params: BehaviorNetworkParams) -> None:
        self.p = params
        self.activation: dict[str, float] = {}  # module id -> alpha
        self.state: frozenset[str] = frozenset()  # true propositions: the current broadcast content's node ids
        self.theta = params.theta  # the threshold a selection at the next tick is compared with
        self.last_tick: int | None = None

    # ----- one tick ----------------------------------------------------------------
    def executable(self, m: Module) -> bool:
        """All preconditions true."""
        return all(j in self.state for j in m.preconditions)

    def increments(self, modules: list[Module]) -> dict[str, float]:
        """The change of every module's activation over one tick, before clipping and normalisation."""
        index = _Links(_index(modules, "preconditions"), _index(modules, "adds"), _index(modules, "deletes"))
        inc = {m.id: 0.0 for m in modules}
        self._from_outside(inc, index)
        if self.p.spread == 0.0:
            return inc
        for y in modules:  # among modules, in this order: the sums are the same to the last bit
            if self.activation[y.id] != 0.0:
                self._spread_from(y, inc, index)
        return inc

    def _from_outside(self, inc: dict[str, float], index: _Links) -> None:
        """Activation from the state (phi), the goals (gamma) and the protected goals (delta, taken away)."""
        p, s = self.p, self.state
        for j in s:
            for x in index.pre.get(j, ()):
                inc[x.id] += p.phi / len(index.pre[j]) / len(x.preconditions)
        for j in dict.fromkeys(p.goals):
            if j not in s:
                for x in index.add.get(j, ()):
                    inc[x.id] += p.gamma / len(index.add[j]) / len(x.adds)
        for j in dict.fromkeys(p.protected_goals):
            if j in s:
                for x in index.delete.get(j, ()):
                    inc[x.id] -= p.delta / len(index.delete[j]) / len(x.deletes)

    def _spread_from(self, y: Module, inc: dict[str, float], index: _Links) -> None:
        """What module `y` spreads: forward to its successors if it is executable, else backward to its
        predecessors; and, either way, inhibition of its conflictors."""
        self._spread_along(y, inc, index)
        self._inhibit_conflictors(y, inc, index)

    def _spread_along(self, y: Module, inc: dict[str, float], index: _Links) -> None:
        """Forward to the successors of an executable `y`; backward to the predecessors of one that is not."""
        p, s, a_y = self.p, self.state, self.activation[y.id]
        if self.executable(y):
            forward = p.spread * p.phi / p.gamma
            for j in dict.fromkeys(y.adds):
                if j not in s:
                    for x in index.pre.get(j, ()):
                        if x is not y:
                            inc[x.id] += forward * a_y / len(index.pre[j]) / len(x.preconditions)
        else:
            for j in dict.fromkeys(y.preconditions):
                if j not in s:
                    for x in index.add.get(j, ()):
                        if x is not y:
                            inc[x.id] += p.spread * a_y / len(index.add[j]) / len(x.adds)

    def _inhibit_conflictors(self, y: Module, inc: dict[str, float], index: _Links) -> None:
        """`y` takes activation from the modules that would make its true preconditions false."""
        p, s, a_y = self.p, self.state, self.activation[y.id]
        inhibit = p.spread * p.delta / p.gamma
        for j in dict.fromkeys(y.preconditions):
            if j in s:
                for x in index.delete.get(j, ()):
                    if x is not y and not self._spared(y, x):
                        inc[x.id] -= inhibit * a_y / len(index.delete[j]) / len(x.deletes)

    def _spared(self, y: Module, x: Module) -> bool:
        """A conflictor that would undo `y`'s true preconditions as `y` undoes its own, and is more active, is
        not inhibited by `y` (Maes's rule against mutual inhibition)."""
        mutual = any(i in self.state and i in x.preconditions for i in y.deletes)
        return mutual and self.activation[y.id] < self.activation[x.id]

    def normalise(self, modules: list[Module]) -> None:
        """Mean activation pi (when any is positive), each at most 1."""
        total = sum(self.activation[m.id] for m in modules)
        if total > 0.0:
            scale = self.p.pi * len(modules) / total
            for m in modules:
                self.activation[m.id] = min(1.0, self.activation[m.id] * scale)

    def spread_once(self, modules: list[Module]) -> float:
        """One tick of spreading and normalisation; the largest change."""
        inc = self.increments(modules)
        before = {m.id: self.activation[m.id] for m in modules}
        for m in modules:
            self.activation[m.id] = max(0.0, before[m.id] + inc[m.id])
        self.normalise(modules)
        return max((abs(self.activation[m.id] - before[m.id]) for m in modules), default=0.0)

    def lower_theta(self, ticks: int = 1) -> None:
        """theta after `ticks` ticks without a selection while modules wait."""
        if ticks > 0:
            self.theta = max(self.p.theta_minimum, self.theta * (1.0 - self.p.theta_reduction) ** ticks)

    def run(self, modules: list[Module], ticks: int) -> None:
        """`ticks` ticks without a selection attempt (between two steps)."""
        if not modules:
            self.theta = self.p.theta  # nothing waits: theta rests
            return
        for done in range(ticks):
            if self.spread_once(modules) <= SETTLED:
                self.lower_theta(ticks - done)
                return
            self.lower_theta()

    # ----- selection -----------------------------------------------------------------
    def candidates(self, modules: Iterable[Module]) -> list[Module]:
        """Executable modules over theta."""
        return [m for m in modules if self.executable(m) and self.activation[m.id] > self.theta]

    def threshold(self, tick: int) -> float:
        """theta for a selection at `tick`, if nothing arrives before it."""
        if self.last_tick is None or not self.activation or tick <= self.last_tick + 1:
            return self.theta if self.activation else self.p.theta
        return max(self.p.theta_minimum, self.theta * (1.0 - self.p.theta_reduction) ** (tick - self.last_tick - 1))

    def step(self, tick: int, modules: list[Module], state: Iterable[str] | None) -> tuple[Module, float] | None:
        """Advance to `tick` and try a selection.

        `modules` are the behaviors waiting now; those already known ran through the ticks since
        the last step with the state then; new ones enter now. `state` is the latest broadcast's
        node ids if one arrived since the last step (None: the state is unchanged). The chosen
        module leaves the network; its activation is returned with it.
        """
        elapsed = 1 if self.last_tick is None else max(1, tick - self.last_tick)
        self.last_tick = tick
        known = [m for m in modules if m.id in self.activation]
        self.activation = {m.id: self.activation[m.id] for m in known}
        self.run(known, elapsed - 1)
        for m in modules:
            if m.id not in self.activation:
                self.activation[m.id] = self.p.pi * min(1.0, max(0.0, m.strength))
        if state is not None:
            self.state = frozenset(state)
        if not modules:
            self.theta = self.p.theta
            return None
        self.spread_once(modules)
        candidates = self.candidates(modules)
        if not candidates:
            self.lower_theta()
            return None
        chosen = min(candidates, key=lambda m: (-self.activation[m.id], m.rank))
        activation = self.activation.pop(chosen.id)
        self.theta = self.p.theta
        return chosen, activation
