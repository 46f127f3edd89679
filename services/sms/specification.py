"""Specification and update: binding a motor plan template's command values (Dong 2016, ch. 4).

Two associations turn the object's width into the grip aperture (Eq. 10):

    aperture = width x magnification - closed gap

- the *dorsal* association reads the true width sensed through the dorsal stream;
- the *context* association reads the width the selected behavior's context gives, a
  semantic value made imprecise by Eq. 11: width = approximate rate x true width, the rate
  drawn uniformly from [1.0, 1.1] (the true width is the behavior's ``width`` binding when
  PAM sends it, else a nominal width for its ``size`` label).

The dorsal association suppresses the context one (Fig. 5's S) unless the dorsal data is
delayed (no object width newer than ``delay_ticks``), the association is missing (an
unfamiliar skill: ``dorsal_association = false``) or semantic analysis is needed
(``semantic_analysis = true``). With ``enabled = false`` nothing is bound: the unmodified
controller keeps the template's defaults (the maximum aperture, 0.0656 m). Only ``value``
is bound: the two MGA peaks of Fig. 15 (b)-(d) are not specified. The first is "a fixed MGA
value" held "for a short while when the execution starts", the second the aperture "set to
become maximal" when the grippers touch the surface (line 955); the MGA is "a fixed aperture
value for Herbert's grip" (line 953), 0.0656 m. Both are the template's own values.

The update process re-binds ``value`` during execution from the dorsal width with a
magnification that falls linearly from ``start`` to ``end`` over ``steps`` plan steps, so
the aperture comes closer to the object's width as the situation becomes clearer.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class SpecificationParams:
    """How the specification process binds the grip aperture before execution."""

    enabled: bool = True  # false: the unmodified controller (no specification; the template's default aperture)
    value: str = "grip_aperture"  # the template value the aperture association binds (and update re-binds)
    magnification: float = 1.2  # Eq. 10
    closed_gap: float = 0.004  # m, the gap between closed grippers, subtracted in Eq. 10
    dorsal_association: bool = True  # false: the association from the sensed width is missing (unfamiliar skill)
    semantic_analysis: bool = False  # true: the object needs semantic analysis, so the context specifies
    delay_ticks: int = 50  # dorsal object_width older than this many ticks counts as delayed
    approximate_rate: tuple[float, float] = (1.0, 1.1)  # Eq. 11, uniform
    size_widths: dict[str, float] = field(default_factory=dict)  # m, nominal width of each size label (PAM's)
    max_aperture: float = 0.0656  # m, apertures are clipped to [0, max_aperture]

    def check(self) -> None:
        """Reject values Eq. 10-11 cannot use."""
        if not self.magnification > 0:
            raise ValueError(f"magnification: expected a number > 0, got {self.magnification!r}")
        if self.closed_gap < 0:
            raise ValueError(f"closed_gap: expected a number >= 0, got {self.closed_gap!r}")
        lo, hi = self.approximate_rate
        if not 0 < lo <= hi:
            raise ValueError(f"approximate_rate: expected 0 < low <= high, got {self.approximate_rate!r}")
        if self.delay_ticks < 0:
            raise ValueError(f"delay_ticks: expected an integer >= 0, got {self.delay_ticks!r}")


@dataclass(frozen=True)
class UpdateParams:
    """The update process: re-binding the aperture during execution (Fig. 15 d)."""

    enabled: bool = False  # true: the aperture is re-bound on every plan step
    start: float = 1.2  # magnification at the first step of execution
    end: float = 1.05  # magnification from `steps` on (the opening, width x 1.05, still clears the object)
    steps: int = 60  # plan steps over which the magnification falls

    def check(self) -> None:
        """The magnification falls (or stays) over a positive number of steps."""
        if not 0 < self.end <= self.start:
            raise ValueError(f"end: expected 0 < end <= start, got start {self.start!r}, end {self.end!r}")
        if self.steps < 1:
            raise ValueError(f"steps: expected an integer >= 1, got {self.steps!r}")


@dataclass(frozen=True)
class Specified:
    """What the specification chose: the bound values, where they came from and the width used."""

    values: dict[str, float]
    source: str  # "dorsal", "context" or "default" (nothing bound)
    reason: str  # why that source (e.g. "unfamiliar skill", "dorsal data delayed")
    width: float | None  # the width the association read (for context: after Eq. 11)
    rate: float | None = None  # the approximate rate drawn (context only)


def aperture(width: float, magnification: float, p: SpecificationParams) -> float:
    """Eq. 10, clipped to what the gripper can do."""
    return min(max(width * magnification - p.closed_gap, 0.0), p.max_aperture)


def dorsal_width(dorsal: Mapping[str, Any], width_tick: int | None, tick: int, p: SpecificationParams) -> float | None:
    """The sensed width if the association exists and the data is fresh, else None."""
    width = dorsal.get("object_width")
    if not p.dorsal_association or width_tick is None or tick - width_tick > p.delay_ticks:
        return None
    if not isinstance(width, (int, float)) or isinstance(width, bool) or not math.isfinite(width) or width <= 0:
        return None
    return float(width)


def context_width(bindings: Mapping[str, Any], p: SpecificationParams) -> float | None:
    """The true width the behavior's context carries (its width binding, else its size label's width)."""
    width = bindings.get("width")
    if isinstance(width, (int, float)) and not isinstance(width, bool) and math.isfinite(width) and width > 0:
        return float(width)
    size = bindings.get("size")
    if isinstance(size, str) and size in p.size_widths:
        return float(p.size_widths[size])
    return None


def specify(
    p: SpecificationParams,
    dorsal: Mapping[str, Any],
    width_tick: int | None,
    tick: int,
    bindings: Mapping[str, Any],
    rng: np.random.Generator,
) -> Specified:
    """Bind the aperture before execution: the dorsal association suppresses the context one."""
    if not p.enabled:
        return Specified({}, "default", "no specification (unmodified controller)", None)
    sensed = dorsal_width(dorsal, width_tick, tick, p)
    if not p.dorsal_association:
        why = "unfamiliar skill"
    elif p.semantic_analysis:
        why = "semantic analysis"
    elif sensed is None:
        why = "dorsal data delayed"
    else:
        why = ""
    if sensed is not None and not p.semantic_analysis:
        value = aperture(sensed, p.magnification, p)
        return Specified({p.value: value}, "dorsal", "sensed width", sensed)
    true_width = context_width(bindings, p)
    if true_width is not None:
        rate = float(rng.uniform(*p.approximate_rate))
        width = rate * true_width  # Eq. 11
        value = aperture(width, p.magnification, p)
        return Specified({p.value: value}, "context", why, width, rate)
    if sensed is not None:
        value = aperture(sensed, p.magnification, p)
        return Specified({p.value: value}, "dorsal", f"{why}, but the context has no width", sensed)
    return Specified({}, "default", f"{why}, and the context has no width", None)


def update(
    p: UpdateParams,
    spec: SpecificationParams,
    dorsal: Mapping[str, Any],
    width_tick: int | None,
    tick: int,
    step: int,
) -> dict[str, float]:
    """Re-bind the aperture during execution (empty when disabled or the sensed width is not available)."""
    if not p.enabled or not spec.enabled:
        return {}
    width = dorsal_width(dorsal, width_tick, tick, spec)
    if width is None:
        return {}
    fraction = min(1.0, step / p.steps)
    magnification = p.start - (p.start - p.end) * fraction
    return {spec.value: aperture(width, magnification, spec)}
