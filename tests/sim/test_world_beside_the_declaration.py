"""A user's scenario outside the checkout may name a world file beside it (worlds are not only sim/worlds')."""

from __future__ import annotations

import shutil

import pytest

from lida.recordings.reader import read as read_recording
from services.runtime.declarations import section
from sim.core import SimCore, SimParams
from sim.world import WORLDS_DIR
from tests.e2e.conftest import run_mind


def _user_folder(tmp_path, x: float = 0.30):
    """A copy of the grip world with its box moved to x, and a declaration beside it that extends grip."""
    folder = tmp_path / "my_lab"
    shutil.copytree(WORLDS_DIR, folder)
    (folder / "object.xml").write_text((WORLDS_DIR / "object.xml").read_text().replace('pos="0.26 0 0.04"',
                                                                                      f'pos="{x} 0 0.04"'))
    (folder / "my_grip.xml").write_text((WORLDS_DIR / "grip.xml").read_text())
    declaration = folder / "mine.toml"
    declaration.write_text('[agent]\nextends = "grip"\n\n[sim]\nworld = "my_grip.xml"\n')
    return declaration


def test_a_world_beside_the_declaration_is_the_one_simulated(tmp_path):
    declaration = _user_folder(tmp_path)
    params = section(declaration, "sim", SimParams)
    assert params.world == str((declaration.parent / "my_grip.xml").resolve())
    truth = SimCore(params, seed=0).step(0, {})["truth"][0]
    assert truth["object"][0] == pytest.approx(0.30, abs=1e-3)  # the lab's box, not sim/worlds' (0.26)


def test_a_name_with_no_file_beside_it_is_a_shipped_world_or_named_as_missing(tmp_path):
    (tmp_path / "a.toml").write_text('[agent]\nextends = "grip"\n\n[sim]\nworld = "grip_pedestal.xml"\n')
    assert section(tmp_path / "a.toml", "sim", SimParams).world == "grip_pedestal.xml"
    (tmp_path / "b.toml").write_text('[agent]\nextends = "grip"\n\n[sim]\nworld = "nowhere.xml"\n')
    with pytest.raises(ValueError, match="world: expected a file in sim/worlds .* or beside the declaration"):
        section(tmp_path / "b.toml", "sim", SimParams).check()


@pytest.mark.e2e
def test_the_mind_runs_a_scenario_from_a_folder_of_its_own(tmp_path):
    declaration = _user_folder(tmp_path)
    run = run_mind(tmp_path / "run", ticks=400, LIDA_SCENARIO=str(declaration))
    assert run.returncode == 0, run.output[-3000:]
    truths = [r.message.body for r in read_recording(run.recording) if r.topic.endswith("/sim/truth")]
    assert truths and truths[0]["object"][0] == pytest.approx(0.30, abs=1e-3)
