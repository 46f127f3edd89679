"""`lida conformance MODULE -- COMMAND...` as the README writes it: the candidate's command is everything after --."""

from __future__ import annotations

import pytest

from lida import cli


@pytest.fixture
def called(monkeypatch) -> list[tuple]:
    seen: list[tuple] = []
    import lida.protocol.conformance

    def main(module: str, command: list[str], *rest: object, **options: object) -> int:
        seen.append((module, command))
        return 0

    monkeypatch.setattr(lida.protocol.conformance, "main", main)
    return seen


def test_the_readme_recipe_gives_the_candidate_its_whole_command(called):
    command = [".venv/bin/python", "-m", "services.sensory_memory.main"]
    assert cli.main(["conformance", "sensory_memory", "--", *command]) == 0
    assert called == [("sensory_memory", [".venv/bin/python", "-m", "services.sensory_memory.main"])]


def test_options_go_before_or_after_the_module_and_the_candidates_own_options_stay_its(called):
    cli.main(["conformance", "--pacing", "lockstep", "sms", "--ticks", "600", "--", "prog", "--pacing", "x", "--"])
    assert called == [("sms", ["prog", "--pacing", "x", "--"])]


def test_a_command_without_its_double_dash_is_told_how(called):
    with pytest.raises(SystemExit, match="after --"):
        cli.main(["conformance", "sms", "prog"])
    assert not called
