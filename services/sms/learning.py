"""The SMS's sensorimotor learning (Dong 2016, ch. 6, Fig. 22): learning FSMs and reward updates.

A learning FSM (``[modules.<m>.learn]`` of a network file, see ``subsumption.LearnSpec``) in a
state marked ``learn = true`` chooses its command each step; how depends on the condition
(``LearningParams.mode``):

- ``learned``: with probability 1 - exploration the command with the highest Q(x, m) in the
  FSM's state x (ties broken by a seeded draw), otherwise a command drawn uniformly (90 % / 10 %,
  lines 1322-1323); every draw is the core's seeded rng;
- ``random``: a command drawn uniformly; nothing is learned;
- ``handcoded``: the first of the FSM's ``handcoded`` rules whose condition holds chooses at
  random among its commands; in other states any command at random (lines 1390-1391); nothing
  is learned.

The reward updating process (Eq. 20) is cued by the conscious broadcast (lines 1290-1300): on a
broadcast's arrival, and only then, each learning FSM whose choice got out since its last update
updates Q(x, m) <- Q(x, m) + beta (r + gamma E(y) - Q(x, m)), E(y) = max_m Q(y, m), with x and m
its credited choice, y its state now and r its reward expression now. beta is a constant or, as
``"dynamic"``, Eq. 21-22 from the FSM's memory of errors (its history before this error; n = 0
gives 0.5, "the same as the default value", line 1380); the reward error is then remembered.
Rewards (Q) and the memories of errors live in Sensory Motor Memory (``memory.py``), so they
persist across plans (the ten trials of a condition) and across restarts. In ``random`` and
``handcoded`` the broadcast still cues evaluating the immediate reward (what the experiment
plots for every condition, Fig. 24) but no Q changes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .memory import ErrorMemory, SensoryMotorMemory, errors_name
from .network import LearnSpec
from .subsumption import Choice, Chooser, MotorPlan

MODES = ("learned", "random", "handcoded")
GAMMA = 0.9  # Eq. 20, "set to 0.9"
THETA = 1.0  # Eq. 22, "set to 1.0 by default"


@dataclass(frozen=True)
class LearningParams:
    """The sensorimotor learning condition (ch. 6's six: random, handcoded, beta 0.1/0.5/0.9, dynamic)."""

    mode: str = "learned"  # how learning FSMs choose: "learned" (Q, 10 % exploration), "random", "handcoded"
    beta: float | str = 0.5  # Eq. 20's learning rate: a constant in [0, 1], or "dynamic" (Eq. 21-22)
    theta: float = THETA  # Eq. 22: how sharply the memory of errors' t = n - 2 s sets the dynamic beta
    gamma: float = GAMMA  # Eq. 20: the discount of the expected reward E(y) of the next state
    exploration: float | None = None  # share of random choices in "learned"; None: each FSM's declared (0.1)

    def check(self) -> None:
        """Reject conditions that cannot run, naming the key."""
        if self.mode not in MODES:
            raise ValueError(f"mode: expected one of {', '.join(MODES)}, got {self.mode!r}")
        if isinstance(self.beta, str):
            if self.beta != "dynamic":
                raise ValueError(f"beta: expected a number in [0, 1] or 'dynamic', got {self.beta!r}")
        elif not (isinstance(self.beta, int | float) and 0.0 <= self.beta <= 1.0):
            raise ValueError(f"beta: expected a number in [0, 1] or 'dynamic', got {self.beta!r}")
        if not (math.isfinite(self.theta) and self.theta >= 0):
            raise ValueError(f"theta: expected a finite number >= 0, got {self.theta!r}")
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma: expected a number in [0, 1], got {self.gamma!r}")
        if self.exploration is not None and not 0.0 <= self.exploration <= 1.0:
            raise ValueError(f"exploration: expected a share in [0, 1], got {self.exploration!r}")


def dynamic_beta(n: int, s: int, theta: float = THETA) -> float:
    """Eq. 21-22: t = n - 2 s, beta = 1 / (1 + exp(-theta t)); n errors, s switches of their sign."""
    if n < 0 or s < 0:
        raise ValueError(f"dynamic_beta: expected n >= 0 and s >= 0, got n={n}, s={s}")
    x = -theta * (n - 2 * s)
    if x > 700:  # exp would overflow: beta is 0 to double precision
        return 0.0
    return 1.0 / (1.0 + math.exp(x))


def q_update(q: float, r: float, expected: float, beta: float, gamma: float = GAMMA) -> tuple[float, float]:
    """Eq. 20: (Q after, the reward error r + gamma E(y) - Q)."""
    error = r + gamma * expected - q
    return q + beta * error, error


class Learner:
    """The choices and reward updates of every learning FSM, with their Q in Sensory Motor Memory."""

    def __init__(self, params: LearningParams, memory: SensoryMotorMemory, rng: np.random.Generator) -> None:
        params.check()
        self.params = params
        self.memory = memory
        self.rng = rng
        self.q: dict[tuple[str, str], dict[tuple[str, str], float]] = {}  # (template, fsm) -> rewards

    def rewards(self, template: str, fsm: str) -> dict[tuple[str, str], float]:
        """The FSM's rewards database (read from SMM once, then kept in step with it)."""
        key = (template, fsm)
        if key not in self.q:
            self.q[key] = self.memory.rewards(template, fsm)
        return self.q[key]

    def value(self, template: str, fsm: str, state: str, command: str) -> float:
        """Q(state, command); 0 for a pair never updated."""
        return self.rewards(template, fsm).get((state, command), 0.0)

    def expected(self, template: str, fsm: str, spec: LearnSpec, state: str) -> float:
        """E(y) = max_m Q(y, m) over the FSM's commands."""
        return max(self.value(template, fsm, state, m) for m in spec.verbs)

    # ----- choosing -----------------------------------------------------------------------
    def chooser(self, template: str) -> Chooser:
        """The chooser a motor plan of `template` takes."""

        def choose(module: str, spec: LearnSpec, state: str, env: Mapping[str, float]) -> tuple[int, bool]:
            return self.choose(template, module, spec, state, env)

        return choose

    def choose(
        self, template: str, fsm: str, spec: LearnSpec, state: str, env: Mapping[str, float]
    ) -> tuple[int, bool]:
        """(index of the chosen command, whether the choice was a random one) in state x = `state`."""
        count = len(spec.commands)
        mode = self.params.mode
        if mode == "random":
            return int(self.rng.integers(count)), True
        if mode == "handcoded":
            for when, choices in spec.handcoded:
                if when.truth(env):
                    return choices[int(self.rng.integers(len(choices)))], False
            return int(self.rng.integers(count)), True
        exploration = spec.exploration if self.params.exploration is None else self.params.exploration
        if self.rng.random() < exploration:
            return int(self.rng.integers(count)), True
        values = [self.value(template, fsm, state, m) for m in spec.verbs]
        best = max(values)
        ties = [i for i, v in enumerate(values) if v == best]
        return (ties[0] if len(ties) == 1 else ties[int(self.rng.integers(len(ties)))]), False

    # ----- the reward updating process (Eq. 20-22) ----------------------------------------
    def beta(self, memory: ErrorMemory) -> float:
        """The learning rate: the declared constant, or Eq. 21-22 from the FSM's memory of errors."""
        if self.params.beta == "dynamic":
            return dynamic_beta(memory.n, memory.s, self.params.theta)
        return float(self.params.beta)

    def update(self, template: str, plan: MotorPlan, fsm: str, choice: Choice) -> dict[str, Any]:
        """One FSM's update for its credited `choice` on the plan's latest step; what it did, to publish."""
        spec = plan.network.modules[fsm].learn
        assert spec is not None
        y = plan.observed[fsm]
        r = float(plan.reward(fsm, choice))
        report: dict[str, Any] = {
            "fsm": fsm,
            "state": choice.state,
            "command": choice.command,
            "next": y,
            "r": r,
            "learned": False,
        }
        if self.params.mode != "learned":
            return report
        q = self.value(template, fsm, choice.state, choice.command)
        expected = self.expected(template, fsm, spec, y)
        before = self.memory.errors(errors_name(template, fsm))
        beta = self.beta(before)
        after_q, error = q_update(q, r, expected, beta, self.params.gamma)
        memory = self.memory.learn(template, fsm, choice.state, choice.command, after_q, error)
        self.rewards(template, fsm)[(choice.state, choice.command)] = after_q
        report.update(
            learned=True,
            q_before=q,
            q_after=after_q,
            expected=expected,
            beta=beta,
            error=error,
            memory={"n": memory.n, "s": memory.s, "type": memory.type},
        )
        return report
