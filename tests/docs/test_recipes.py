"""Every command the README, deploy/README.md and docs/ show is run by a test.

The recipes are read out of the documents' code blocks. Each must be in ``COVERED`` (run by the test
named there, as written but for output paths, ports and a shortened length) or in ``HERE`` (run below,
as written but for the paths of its files): a recipe added to a document and to neither fails, and so
does an entry whose recipe the documents no longer show, or whose test is gone.
"""

from __future__ import annotations

import ast
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from tests.e2e.conftest import run_mind
from tests.support.procs import ROOT

DOCUMENTS = ["README.md", "deploy/README.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md"))]
#: What a recipe starts with (after any VAR=value assignments): our commands, never sample output.
COMMANDS = ("bin/", ".venv/bin/", "deploy/")

STOP = "tests/docs/test_recipes.py::test_the_stop_timing_recipe_runs_as_written"
TWO_HOSTS = "tests/e2e/test_several_machines.py::test_the_recipe_on_two_hosts_records_the_one_machine_run_and_grips"
SECURE = (
    "tests/e2e/test_secure_mesh.py::test_the_secure_profile_admits_the_mind_refuses_strangers_and_ignores_the_observer"
)
CLUSTER = "tests/experiments/test_cluster.py::test_the_recipe_on_a_scheduler_gives_the_local_table_though_a_worker_dies"
#: Recipes run by other tests: recipe -> "test file::test function".
COVERED = {
    ".venv/bin/dask scheduler --port 8786": CLUSTER,
    ".venv/bin/dask worker tcp://SCHEDULER:8786 --nthreads 1": CLUSTER,
    ".venv/bin/lida experiment grip --quick --cluster tcp://SCHEDULER:8786": CLUSTER,
    "bin/run": "tests/recordings/test_summary.py::test_lida_run_ends_with_the_summary_of_a_grip_that_succeeds",
    "bin/test": ".ci/run",  # the test command itself: CI runs it
    "LIDA_SCENARIO=stop LIDA_PACING=lockstep LIDA_TICKS=1300 LIDA_RECORDING=recordings/stop.mcap bin/run": STOP,
    ".venv/bin/lida timing recordings/stop.mcap": STOP,
    ".venv/bin/lida experiment grip --quick": "tests/e2e/test_grip.py::test_the_grip_experiment_runs_at_a_reduced_size",
    ".venv/bin/lida experiment lift --quick":
        "tests/e2e/test_lift.py::test_the_lift_experiment_runs_at_a_reduced_size_and_keeps_the_chapter_s_directions",
    ".venv/bin/lida experiment push --quick": "tests/e2e/test_push.py::test_the_push_experiment_runs_at_a_reduced_size",
    ".venv/bin/lida experiment priming --quick":
        "tests/e2e/test_priming.py::test_the_priming_experiment_runs_at_a_reduced_size",
    ".venv/bin/lida conformance sensory_memory -- .venv/bin/python -m services.sensory_memory.main":
        "tests/conformance/test_conformance.py::test_the_readme_recipe_records_its_own_reference",
    ".venv/bin/lida conformance sensory_memory -- bin/native sensory_memory":
        "tests/conformance/test_native.py::test_the_rust_sensory_memory_conforms_in_both_pacings",
    ".venv/bin/lida conformance sensory_memory --secure deploy/secure/certs -- bin/native sensory_memory --tls":
        "tests/conformance/test_native.py::"
        "test_built_with_tls_it_conforms_in_the_secure_profile_and_without_tls_it_cannot_join",
    ".venv/bin/lida run --procfile Procfile.rust": "tests/conformance/test_native.py::test_the_mind_grips_with_it",
    ".venv/bin/lida top": "tests/live/test_top.py::test_top_once_shows_every_module_alive_and_stepping",
    ".venv/bin/lida foxglove":
        "tests/live/test_bridge.py::test_a_websocket_client_receives_the_scene_and_the_cognitive_channels",
    ".venv/bin/lida conformance MODULE -- COMMAND...":
        "tests/conformance/test_command_line.py::test_the_readme_recipe_gives_the_candidate_its_whole_command",
    ".venv/bin/python -m lida.deploy.router deploy/sim-host.json5 &":
        TWO_HOSTS,
    "ZENOH_CONFIG=deploy/client.json5 .venv/bin/honcho start sim recorder":
        TWO_HOSTS,
    ".venv/bin/python -m lida.deploy.router deploy/mind-host.json5 &":
        TWO_HOSTS,
    "ZENOH_CONFIG=deploy/client.json5 .venv/bin/honcho start sensory_memory perception workspace global_workspace "
    "procedural sms": TWO_HOSTS,
    ".venv/bin/lida bench --flood 10000":
        "tests/e2e/test_flood.py::test_a_flood_on_perception_s_own_key_is_dropped_as_invalid_and_downsampled_by_the_router",
    "ZENOH_CONFIG=deploy/secure/client.json5 .venv/bin/honcho start -f Procfile.rust-secure":
        "tests/e2e/test_secure_mesh.py::test_the_whole_mind_grips_in_lockstep_in_the_secure_profile",
    ".venv/bin/lida certs deploy/secure/certs --address 192.0.2.10":
        SECURE,
    ".venv/bin/python -m lida.deploy.router deploy/secure/router.json5 --mind mind.toml &":
        SECURE,
    "ZENOH_CONFIG=deploy/secure/client.json5 .venv/bin/honcho start sim recorder":
        SECURE,
    ".venv/bin/python -m lida.deploy.router deploy/secure/mind-host.json5 --mind mind.toml &":
        SECURE,
    "ZENOH_CONFIG=deploy/secure/client.json5 .venv/bin/honcho start sensory_memory perception workspace "
    "global_workspace procedural sms":
        SECURE,
}
#: The full-size experiments: hours each; their code is the quick size's with other numbers.
FULL_SIZE = {
    ".venv/bin/lida experiment grip",
    ".venv/bin/lida experiment lift",
    ".venv/bin/lida experiment push --jobs 2",
    ".venv/bin/lida experiment priming",
}
#: Recipes run here on one short lockstep run's recording ({rec}), with their files in a temporary folder.
HERE = {
    ".venv/bin/lida vectors --check": [],
    ".venv/bin/lida check": [],
    ".venv/bin/lida params [MODULE]": ["params", "sms"],
    ".venv/bin/lida timing FILE.mcap": ["timing", "{rec}"],
    ".venv/bin/lida inspect FILE.mcap": ["inspect", "{rec}"],
    ".venv/bin/lida summary FILE.mcap": ["summary", "{rec}"],
    ".venv/bin/lida summary recordings/grip.mcap": ["summary", "{rec}"],
    ".venv/bin/lida render FILE.mcap --out run.mp4": ["render", "{rec}", "--out", "{tmp}/run.mp4", "--fps", "2"],
    ".venv/bin/lida render recordings/grip.mcap --out grip.gif": ["render", "{rec}", "--out", "{tmp}/g.gif"],
    ".venv/bin/lida replay FILE.mcap [--module sms]": ["replay", "{rec}", "--module", "sms"],
    ".venv/bin/lida export FILE.mcap --json OUT.mcap --csv FOLDER":
        ["export", "{rec}", "--json", "{tmp}/OUT.mcap", "--csv", "{tmp}/csv"],
    ".venv/bin/lida export FILE.mcap --foxglove OUT.mcap": ["export", "{rec}", "--foxglove", "{tmp}/OUT.mcap"],
    ".venv/bin/lida export recordings/grip.mcap --foxglove grip-fox.mcap": ["export", "{rec}", "--foxglove", "{tmp}/f"],
    ".venv/bin/lida recover CUT.mcap MENDED.mcap": ["recover", "{rec}", "{tmp}/MENDED.mcap"],
    ".venv/bin/lida bench": ["bench", "--ticks", "400", "--messages", "100", "--realtime-s", "1", "--repeat", "1",
                             "--no-native"],
    ".venv/bin/lida bench --json bench.json": ["bench", "--ticks", "400", "--messages", "100", "--realtime-s", "1",
                                               "--repeat", "1", "--no-native", "--json", "{tmp}/bench.json"],
    ".venv/bin/lida bench --reliability 20 --hog": ["bench", "--reliability", "1", "--reliability-ticks", "1500",
                                                    "--hog", "--no-native"],
    ".venv/bin/lida bench --recordings 20": ["bench", "--recordings", "1", "--recordings-ticks", "1500"],
}


def recipes() -> dict[str, str]:
    """Every recipe of the documents, as written (comments dropped), -> where it is."""
    found: dict[str, str] = {}
    for name in DOCUMENTS:
        fenced = False
        lines = (ROOT / name).read_text().split("\n")
        for number, line in enumerate(lines, 1):
            if line.startswith("```"):
                fenced = not fenced
                continue
            if not (fenced or line.startswith("    ")):
                continue
            text = re.sub(r"\s+#\s.*$", "", line).strip()
            words = [w for w in text.split() if not re.fullmatch(r"[A-Z_]+=\S*", w)]
            if words and words[0].startswith(COMMANDS):
                found.setdefault(re.sub(r"\s+", " ", text), f"{name}:{number}")
    return found


def _test_exists(node: str) -> bool:
    if node == ".ci/run":
        return (ROOT / ".ci" / "run").is_file()
    path, _, function = node.partition("::")
    return (ROOT / path).is_file() and re.search(rf"^def {re.escape(function)}\(", (ROOT / path).read_text(), re.M)


def test_every_recipe_of_the_documents_is_run_by_a_test():
    shown = recipes()
    known = set(COVERED) | FULL_SIZE | set(HERE)
    unrun = {r: where for r, where in shown.items() if r not in known}
    assert not unrun, f"recipes no test runs (add them to COVERED or HERE): {unrun}"
    stale = sorted(known - set(shown))
    assert not stale, f"recipes the documents no longer show: {stale}"
    gone = {r: node for r, node in COVERED.items() if not _test_exists(node)}
    assert not gone, f"recipes whose test is gone: {gone}"


def test_each_end_to_end_test_says_which_recipes_it_runs():
    """A newcomer reading tests/e2e learns from each file's docstring which documented recipe it runs (or none)."""
    wanted: dict[str, list[str]] = {}
    for recipe, node in COVERED.items():
        wanted.setdefault(node.partition("::")[0], []).append(recipe)
    for path in sorted((ROOT / "tests" / "e2e").glob("test_*.py")):
        doc = " ".join((ast.get_docstring(ast.parse(path.read_text())) or "").split())
        assert "Recipes run:" in doc, f"{path.name}: its docstring does not say which recipes it runs"
        named = str(path.relative_to(ROOT))
        missing = [r for r in wanted.get(named, []) if " ".join(r.split()) not in doc]
        assert not missing, f"{path.name} runs these recipes but its docstring does not name them: {missing}"


def test_the_recipe_reader_finds_commands_and_leaves_output_out():
    shown = recipes()
    assert "bin/run" in shown and ".venv/bin/lida check" in shown
    assert not any(r.startswith(("GRIP", "process", "sim ")) for r in shown)


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """The cognitive cycle's recipe: its environment as written (the stop scenario, lockstep, 1300 ticks).

    The recording goes to a temporary folder; the other recipes read it.
    """
    run = run_mind(tmp_path_factory.mktemp("recipes"), ticks=1300, LIDA_SCENARIO="stop")
    assert run.returncode == 0, run.output[-3000:]
    return run.recording


@pytest.mark.e2e
@pytest.mark.parametrize("recipe", sorted(HERE))
def test_the_recipe_runs(recipe, recording, tmp_path):
    words = shlex.split(recipe)
    args = HERE[recipe] or words[1:]
    assert Path(words[0]).name == "lida" and (not HERE[recipe] or args[0] == words[1]), recipe
    args = [a.format(rec=recording, tmp=tmp_path) for a in args]
    lida = str(Path(sys.executable).with_name("lida"))
    done = subprocess.run([lida, *args], cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, f"{recipe}: {done.stdout[-2000:]}{done.stderr[-2000:]}"


@pytest.mark.e2e
def test_the_stop_timing_recipe_runs_as_written(recording):
    lida = str(Path(sys.executable).with_name("lida"))
    done = subprocess.run([lida, "timing", str(recording)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and "conscious broadcast" in done.stdout, done.stdout + done.stderr
