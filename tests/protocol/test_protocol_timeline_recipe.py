"""PROTOCOL.md's worked timeline, run as written: a lockstep grip recorded by honcho, then the table.

The rows a run gives must be the rows PROTOCOL.md shows, key by key in each publisher's order
(the recorder interleaves publishers as they arrive; health is paced by the wall clock, so how
many a run has depends on the machine: those rows are left out).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.procs import ROOT, free_port_base, mind_env

pytestmark = pytest.mark.e2e


def shown_tables() -> list[str]:
    """The two timeline tables of section 4, as text."""
    text = (ROOT / "PROTOCOL.md").read_text()
    section = text[text.index("## 4. A worked timeline") : text.index("## 5. Joining the mind")]
    return re.findall(r"(\| # \| dir \|.*?)(?:\n\n|\Z)", section, flags=re.S)


def by_key(table: str) -> dict[str, list[str]]:
    rows: dict[str, list[str]] = {}
    for line in table.strip().splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if not cells[2].endswith("/health`"):
            rows.setdefault(cells[2], []).append(" | ".join(cells[1:]))
    return rows


def test_the_recipe_gives_the_tables_shown(tmp_path: Path):
    recording = tmp_path / "p.mcap"
    env = mind_env(
        free_port_base(9),
        LIDA_PACING="lockstep",
        LIDA_TICKS="200",
        LIDA_RECORDING=str(recording),
        LIDA_STORE=str(tmp_path / "pstore"),
    )
    honcho = Path(sys.executable).with_name("honcho")
    run = subprocess.run([str(honcho), "start"], env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-2000:]
    tables = shown_tables()
    assert len(tables) == 2
    for shown, (first, last) in zip(tables, [("0", "30"), ("190", "300")], strict=True):
        made = subprocess.run(
            [
                sys.executable,
                "-m",
                "lida.protocol.vectors",
                "--timeline",
                str(recording),
                "sensory_memory",
                first,
                last,
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert made.returncode == 0, made.stderr
        assert by_key(made.stdout) == by_key(shown), f"PROTOCOL.md's table for ticks {first}-{last} is out of date"
