"""The experimenter's tasks (sim/tasks.py): which one a declaration makes, and what they do between commands."""

from __future__ import annotations

import pytest

from services.runtime.declarations import read, section
from services.runtime.paths import SCENARIOS
from sim.core import SimCore, SimParams
from sim.tasks import TASKS, GripTask, LiftTask, PrimingTask, PushTask, Task, task_name


@pytest.mark.parametrize(
    ("scenario", "task"),
    [("grip", GripTask), ("stop", GripTask), ("lift", LiftTask), ("push", PushTask), ("priming", PrimingTask)],
)
def test_each_shipped_scenario_declares_its_chapters_task(scenario: str, task: type[Task]) -> None:
    params = section(SCENARIOS / f"{scenario}.toml", "sim", SimParams)
    assert TASKS[task_name(params)] is task
    core = SimCore(params, seed=1)
    assert isinstance(core.task, task) and core.world is core.task.world


def test_every_task_reports_ground_truth_and_a_frame_of_its_robots_sensors() -> None:
    """The same interface for all four: a sensing tick's frame holds the robot's groups, the truth its trial."""
    for scenario in ("grip", "lift", "push", "priming"):
        params = section(SCENARIOS / f"{scenario}.toml", "sim", SimParams)
        core = SimCore(params, seed=1)
        out = core.step(0, {})
        assert set(out) == {"sensors", "truth"}, scenario
        assert "trial" in out["truth"][0], scenario
        assert set(core.task.groups) <= set(out["sensors"][0]), scenario


def test_the_object_is_taken_away_even_when_its_tick_is_skipped() -> None:
    """The experimenter's part of a tick runs for ticks the caller skips too (the physics is advanced through them)."""

    def object_at_10(take_away_at: int, stepped: range) -> list[float]:
        core = SimCore(SimParams(take_away_at=take_away_at), seed=0)
        out = {}
        for tick in stepped:
            out = core.step(tick, {})
        return out["truth"][0]["object"]

    assert abs(object_at_10(-1, range(0, 11))[1]) < 0.01  # left in place
    every_tick = object_at_10(5, range(0, 11))
    assert every_tick[1] > 0.5  # out of sight, far to the side
    assert object_at_10(5, range(0, 11, 10)) == every_tick  # ticks 1-9 skipped, 5 among them


def test_a_lift_declared_on_a_world_without_an_object_names_the_field() -> None:
    assert read(SCENARIOS / "lift.toml")["sim"]["lift"]["enabled"] is True
    with pytest.raises(ValueError, match="lift.enabled"):
        SimCore(SimParams(lift=section(SCENARIOS / "lift.toml", "sim", SimParams).lift, world="grip_none.xml"))
