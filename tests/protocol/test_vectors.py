"""The committed test vectors are what the Python cores do, read the way another language would read them."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from lida.protocol import vectors
from services.runtime.core import module_seed
from services.runtime.declarations import build
from services.runtime.envelope import Message
from services.runtime.wiring import wiring

FILES = sorted(vectors.DEFAULT_OUT.glob("*/*.json"))


def test_there_are_vectors_for_every_spec():
    names = {f"{p.parent.name}/{p.name}" for p in FILES}
    assert {f"{s.module}/{s.scenario}.json" for s in vectors.SPECS} <= names
    assert "sensory_memory/grip.json" in names


@pytest.mark.parametrize("path", FILES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_a_fresh_core_replays_the_vector_exactly(path: Path):
    """Built from the file's declaration and seed alone, stepped at every scheduled tick, the core
    returns the file's outputs, bit for bit (compared as JSON text: ints stay ints, floats exact)."""
    text = path.read_text()
    assert len(text.encode()) < vectors.MAX_BYTES
    data = json.loads(text)
    assert set(data) == {"module", "scenario", "seed", "declaration", "steps"}
    module = data["module"]
    assert path.parent.name == module
    core_cls = wiring()[module].core_class()
    core = core_cls(build(core_cls.Params, data["declaration"], path, module), module_seed(data["seed"], module))
    steps = {s["tick"]: s for s in data["steps"]}
    assert len(steps) == len(data["steps"]) and data["steps"], "one entry per step tick"
    ports = {i.port for i in wiring()[module].inputs}
    tick, last = core.first_tick(), data["steps"][-1]["tick"]
    while tick <= last:
        step = steps.pop(tick, {"inputs": {}, "outputs": {}})
        assert set(step["inputs"]) <= ports
        inputs = {
            port: [Message(m["schema"], m["version"], m["src"], m["seq"], m["tick"], m["body"], m["key"]) for m in ms]
            for port, ms in step["inputs"].items()
        }
        for port, messages in step["inputs"].items():
            assert [(m["tick"], m["src"], m["seq"]) for m in messages] == sorted(
                (m["tick"], m["src"], m["seq"]) for m in messages
            ), f"{port} at {tick}: inputs in (tick, src, seq) order"
            assert all(m["tick"] < tick for m in messages), "only what is stamped before the step"
        outputs = {c: vectors._plain(b) for c, b in core.step(tick, inputs).items() if b}
        assert json.dumps(outputs) == json.dumps(step["outputs"]), f"{path.name}: tick {tick}"
        tick = core.next_step_tick(tick)
    assert not steps, f"steps at ticks the module does not step: {sorted(steps)}"


@pytest.fixture(scope="module")
def generated() -> dict[str, str]:
    """Every vector file as the cores give it now (one whole in-process run per scenario)."""
    return vectors.generate()


def test_the_committed_vectors_are_what_the_cores_give_now(generated):
    assert vectors.check(vectors.DEFAULT_OUT, generated) is None, "regenerate: python -m lida.protocol.vectors"


def test_check_names_the_first_difference(tmp_path: Path, generated):
    files = {k: v for k, v in generated.items() if k.startswith("sensory_memory/")}
    vectors.write(tmp_path, files)
    assert vectors.check(tmp_path, files) is None
    path = tmp_path / "sensory_memory" / "grip.json"
    data = json.loads(path.read_text())
    data["steps"][3]["outputs"]["features"][0]["features"]["object_seen"] = 0.5
    path.write_text(vectors._dumps(data))
    assert vectors.check(tmp_path, files) == f"{path}: step 3 (tick 31) differs in outputs"
    (tmp_path / "sensory_memory" / "old.json").write_text("{}")
    assert "no longer generated" in vectors.check(tmp_path, files)
    shutil.rmtree(tmp_path / "sensory_memory")
    assert "missing" in vectors.check(tmp_path, files)


def test_main_check_exits_1_on_drift(tmp_path: Path, generated, monkeypatch, capsys):
    monkeypatch.setattr(vectors, "generate", lambda: generated)
    out = tmp_path / "v"
    shutil.copytree(vectors.DEFAULT_OUT, out)
    assert vectors.main(["--out", str(out), "--check"]) == 0
    path = out / "sensory_memory" / "push.json"
    path.write_text(path.read_text().replace('"tick":51,', '"tick":52,', 1))
    assert vectors.main(["--out", str(out), "--check"]) == 1
    assert "push.json: step 1 (tick 51) differs in tick" in capsys.readouterr().err
    assert vectors.main(["--out", str(tmp_path / "w")]) == 0
    assert vectors.check(tmp_path / "w", generated) is None


def test_the_generated_files_are_small_and_exact(generated):
    for name, text in generated.items():
        assert len(text.encode()) < vectors.MAX_BYTES, name
        data = json.loads(text)
        assert vectors._dumps(data) == text, f"{name}: floats and ints round-trip through JSON exactly"
