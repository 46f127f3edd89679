"""Every value of the chapters' scenarios names its source (a seed line, Dong's agent, or chosen with why)."""

from __future__ import annotations

from pathlib import Path

import pytest

from lida.experiments.provenance import SCENARIOS, line, provenance

CHAPTERS = ["lift", "lift_author_timing", "push", "push_dense", "push_central", "push_walls", "push_ahead", "priming"]


@pytest.mark.parametrize("name", CHAPTERS)
def test_no_value_of_a_chapters_scenario_is_unsaid(name):
    counts = provenance(SCENARIOS / f"{name}.toml")
    assert counts["unsaid"] == 0 and sum(counts.values()) >= 1, counts


def test_a_line_without_a_source_is_counted_unsaid(tmp_path: Path):
    path = tmp_path / "x.toml"
    path.write_text('[a]\nk = 1  # seed 12: said\nm = 2  # chosen: why\nn = 3\nname = "v2"\nq = 4  # agent: key\n')
    assert provenance(path) == {"seed": 1, "agent": 1, "chosen": 1, "unsaid": 1}
    assert "1 unsaid" in line("x", provenance(path))
