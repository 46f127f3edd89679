"""Who moved a box: the stretches of a push run in which a box moved, and whose command was out while it did.

Table 3 sums how far the boxes went; it does not say who moved them. A box moves only when the robot drives
into it, and the robot drives by the command of one FSM at a time (the unwedger suppresses the pusher, both
suppress the finder: Fig. 22), so each step of a box's path can be credited to the FSM whose command was on
the line during that step (the SMS's ``learning`` message says which choice got out). A learned agent that
pushes boxes shows as metres credited to its pusher; one that learned to press on walls shows as none.

Everything here is measured from the recording: the simulator's ground truth (the robot's pose and the boxes'
centres once a step) and the SMS's learning messages.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: A box that moves less than this in one step (m) is settling, not pushed (a resting box in MuJoCo creeps by
#: micrometres a step; a pushed one goes millimetres: the robot's forward speed is about 5 mm a step).
MOVING = 0.001
#: Steps of stillness that end a push (a bump can lose contact for a step and go on pushing).
GAP = 2


@dataclass(frozen=True)
class Push:
    """One stretch of a trial in which a box kept moving."""

    trial: int
    start: int  # tick of the first truth frame of the stretch
    end: int  # tick of its last
    distance: float  # m, the boxes' path length in the stretch
    by: dict[str, float]  # m of it, by the FSM whose command was out during the step ("none": no command out)

    @property
    def driver(self) -> str:
        """The FSM credited with most of the stretch."""
        return max(self.by, key=lambda name: self.by[name])


@dataclass
class Trace:
    """A push run's ground truth, a frame a step, and the FSM whose command was out during each step."""

    ticks: list[int] = field(default_factory=list)
    trials: list[int] = field(default_factory=list)
    robot: list[tuple[float, float]] = field(default_factory=list)
    boxes: list[list[tuple[float, float]]] = field(default_factory=list)
    drivers: list[str] = field(default_factory=list)  # drivers[k]: whose command moved things from k-1 to k

    def add_truth(self, tick: int, body: dict[str, Any], driver: str) -> None:
        """One truth frame; ``driver`` is the FSM out in the last learning message before it."""
        self.ticks.append(tick)
        self.trials.append(int(body["trial"]))
        self.robot.append((float(body["robot"][0]), float(body["robot"][1])))
        self.boxes.append([(float(x), float(y)) for x, y in body["boxes"]])
        self.drivers.append(driver)

    def step_moves(self) -> list[float]:
        """How far the boxes went from frame k-1 to frame k (0 across a trial's reset and at frame 0)."""
        moves = [0.0]
        for k in range(1, len(self.ticks)):
            same = self.trials[k] == self.trials[k - 1]
            moves.append(sum(math.dist(a, b) for a, b in zip(self.boxes[k - 1], self.boxes[k], strict=True))
                         if same else 0.0)
        return moves


def driver_of(learning: dict[str, Any]) -> str:
    """The FSM whose command got out in one learning message ("none" if no choice got out)."""
    out = [c["fsm"] for c in learning["choices"] if c["out"]]
    return out[0] if out else "none"


def pushes(trace: Trace) -> list[Push]:
    """The stretches in which a box kept moving (at least ``MOVING`` a step, gaps up to ``GAP`` steps)."""
    moves = trace.step_moves()
    found: list[Push] = []
    current: list[int] = []
    still = 0

    def close() -> None:
        if current:
            by: Counter[str] = Counter()
            for k in current:
                by[trace.drivers[k]] += moves[k]
            found.append(Push(trace.trials[current[0]], trace.ticks[current[0] - 1], trace.ticks[current[-1]],
                              sum(moves[k] for k in current), {name: round(m, 5) for name, m in by.items()}))
        current.clear()

    for k, move in enumerate(moves):
        if k and trace.trials[k] != trace.trials[k - 1]:
            close()
            still = 0
        if move >= MOVING:
            current.append(k)
            still = 0
        elif current:
            still += 1
            if still > GAP:
                close()
    close()
    return found


def moved_by(trace: Trace) -> dict[str, float]:
    """Metres of the boxes' paths (every step, pushes or not) by the FSM out during the step."""
    by: Counter[str] = Counter()
    for move, driver in zip(trace.step_moves(), trace.drivers, strict=True):
        by[driver] += move
    return {name: round(m, 5) for name, m in sorted(by.items())}


def plot_push(trace: Trace, push: Push, title: str, path: Path, margin: int = 30) -> Path:
    """One push, drawn: the robot's and the boxes' paths from the top (coloured by the FSM out), and how far
    the boxes went each step, from ``margin`` steps before the push to ``margin`` after, in its trial."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = trace.ticks.index(push.start)
    last = trace.ticks.index(push.end)
    span = [k for k in range(max(0, first - margin), min(len(trace.ticks), last + margin + 1))
            if trace.trials[k] == push.trial]
    colours = {"pusher": "tab:red", "finder": "tab:blue", "unwedger": "tab:green", "none": "0.6"}
    fig, (top, side) = plt.subplots(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [1, 1.3]})
    for k in span[1:]:
        (x0, y0), (x1, y1) = trace.robot[k - 1], trace.robot[k]
        top.plot([x0, x1], [y0, y1], color=colours.get(trace.drivers[k], "k"), lw=1.5)
    for b in range(len(trace.boxes[span[0]])):
        xs = [trace.boxes[k][b][0] for k in span]
        ys = [trace.boxes[k][b][1] for k in span]
        top.plot(xs, ys, color="saddlebrown", lw=2.5)
        top.plot(xs[0], ys[0], "s", color="saddlebrown", ms=9, mfc="none")
        top.plot(xs[-1], ys[-1], "s", color="saddlebrown", ms=9)
    top.plot(*trace.robot[span[0]], "o", color="k", mfc="none")
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("from the top: robot (by the FSM out), boxes (brown; open: start)", fontsize=8)
    moves = trace.step_moves()
    ticks = [trace.ticks[k] for k in span]
    side.bar(ticks, [moves[k] * 1000 for k in span], width=40,
             color=[colours.get(trace.drivers[k], "k") for k in span])
    side.axvspan(push.start, push.end, color="0.9", zorder=-1)
    side.set_xlabel("tick")
    side.set_ylabel("boxes' movement in the step (mm)")
    from matplotlib.patches import Patch

    handles = [Patch(color=colour, label=name) for name, colour in colours.items()]
    side.legend(handles=handles, fontsize=7, title="command out", title_fontsize=7)
    side.set_title(f"trial {push.trial}: {push.distance * 1000:.0f} mm from tick {push.start} to {push.end}",
                   fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path
