"""Test-wide settings: hypothesis without per-example deadlines (CI runs on a loaded two-core machine), and
the fixtures tests of the recorder and of the tools that read recordings share."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

settings.register_profile("default", deadline=None)
settings.register_profile("ci", deadline=None, derandomize=True, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "default")


@pytest.fixture
def mcap_path(tmp_path: Path) -> Path:
    """Where a test writes its recording (a folder that does not exist yet)."""
    return tmp_path / "out" / "run.mcap"
