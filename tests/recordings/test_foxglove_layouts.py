"""The shipped Foxglove layouts (docs/foxglove/<scenario>.json) name only what an export of that scenario has.

Each layout shows what the LIDA Framework's GUI panels show: the 3D world, PAM's node activations,
the workspace's situational model, the coalition and the conscious broadcast, the selected behavior,
the SMS's plan (its estimate, rewards or tension) and motor commands, and every module's lag. A
panel naming a topic or a plotted field the export lacks would stay empty in the app: this runs each
scenario for 3,000 lockstep ticks, exports it, and looks up every name the layout uses.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from tests.e2e.conftest import run_mind
from tests.support.procs import ROOT

pytestmark = pytest.mark.e2e
LAYOUTS = ROOT / "docs" / "foxglove"
LIDA = str(Path(sys.executable).with_name("lida"))


def names(layout: dict) -> tuple[set[str], dict[str, set[str]]]:
    """The topics a layout's panels show, and the fields its plots read per topic."""
    topics: set[str] = set()
    fields: dict[str, set[str]] = {}
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!", 1)[0]
        if kind == "3D":
            topics |= set(config["topics"])
        elif kind == "RawMessages":
            topics.add(config["topicPath"])
        elif kind == "Plot":
            for path in config["paths"]:
                topic, _, field = path["value"].partition(".")
                topics.add(topic)
                fields.setdefault(topic, set()).add(field)
    return topics, fields


def _panels(tree: dict | str) -> set[str]:
    return {tree} if isinstance(tree, str) else _panels(tree["first"]) | _panels(tree["second"])


def test_a_layout_ships_for_every_scenario_the_readme_runs():
    assert {p.stem for p in LAYOUTS.glob("*.json")} == {"grip", "lift", "push", "priming"}
    for path in LAYOUTS.glob("*.json"):
        layout = json.loads(path.read_text())
        assert _panels(layout["layout"]) == set(layout["configById"]), path.name  # every panel placed, once


@pytest.mark.parametrize("scenario", ["grip", "lift", "push", "priming"])
def test_every_topic_and_plotted_field_of_the_layout_is_in_an_export_of_its_scenario(scenario, tmp_path):
    run = run_mind(tmp_path / "run", ticks=3000, LIDA_SCENARIO=scenario, LIDA_STORE=str(tmp_path / "store"))
    assert run.returncode == 0, run.output[-3000:]
    export = tmp_path / "fox.mcap"
    done = subprocess.run([LIDA, "export", str(run.recording), "--foxglove", str(export)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    found: dict[str, set[str]] = {}
    with open(export, "rb") as file:
        for _, channel, message in make_reader(file).iter_messages():
            keys = found.setdefault(channel.topic, set())
            if channel.topic.startswith("/plots/"):
                keys.update(json.loads(message.data))
    topics, fields = names(json.loads((LAYOUTS / f"{scenario}.json").read_text()))
    assert topics <= set(found), sorted(topics - set(found))
    missing = {t: sorted(f - found[t]) for t, f in fields.items() if f - found[t]}
    assert not missing, missing
