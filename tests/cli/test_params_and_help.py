"""The command line: help text, the parameter reference, the pre-launch check."""

from __future__ import annotations

import pytest

from lida.check import check
from lida.cli import COMMANDS, commands_text, parser
from lida.protocol.params import module_params, render, rows
from services.runtime.paths import ROOT


@pytest.mark.parametrize("module", sorted(module_params()))
def test_every_parameter_has_a_documented_default(module):
    undocumented = [key for key, _default, meaning in rows(module_params()[module]) if not meaning]
    assert not undocumented, f"{module}: parameters without a comment saying what they mean: {undocumented}"


def test_the_reference_lists_every_module():
    text = render()
    for module in module_params():
        assert f"[{module}]" in text


def test_every_command_has_help():
    sub = next(a for a in parser()._actions if a.dest == "command")
    for name, command in sub.choices.items():
        assert command.format_help(), name
    assert {"run", "check", "inspect", "replay", "export", "recover", "timing", "params", "bench"} <= set(sub.choices)


def test_help_and_the_readme_list_the_commands_of_one_table():
    sub = next(a for a in parser()._actions if a.dest == "command")
    assert list(sub.choices) == list(COMMANDS)  # every command, in the table's order
    shown = {a.dest: a.help for a in sub._choices_actions}
    assert all(shown[name].startswith(c.help) for name, c in COMMANDS.items())
    readme = (ROOT / "README.md").read_text()
    tools = readme.split("## Tools\n\n", 1)[1].split("\n\n", 1)[0]
    assert tools == commands_text(), "README's tool list is not the command table's: paste lida.cli.commands_text()"


@pytest.mark.parametrize("scenario", ["grip", "stop"])
def test_the_shipped_scenarios_pass_the_pre_launch_check(scenario):
    assert check(scenario) == []


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--resume", "--fresh"], "--resume and --fresh say opposite things"),
        (["--store", "/tmp/shared"], "--store is for --cluster"),
        (["--cluster", "tcp://127.0.0.1:8786", "--jobs", "2"], "--jobs sizes the LocalCluster here"),
    ],
)
def test_the_experiment_s_scheduling_options_that_do_not_fit_together_are_refused(argv, says):
    from lida.cli import _scheduling

    args = parser().parse_args(["experiment", "push", *argv])
    with pytest.raises(SystemExit, match=says):
        _scheduling(args)
    ok = parser().parse_args(["experiment", "push", "--cluster", "tcp://127.0.0.1:8786", "--store", "/tmp/shared"])
    assert _scheduling(ok).address == "tcp://127.0.0.1:8786" and str(_scheduling(ok).store) == "/tmp/shared"
