"""Chapter 7's motor priming in the whole mind (real processes over Zenoh): a consistent and an inconsistent
trial of the finger-pointing experiment, read from their recordings, and the experiment at a reduced size.

Recipes run:
    .venv/bin/lida experiment priming --quick
"""

from __future__ import annotations

from pathlib import Path

import pytest
import tomli_w

from lida.experiments.priming import read_run
from lida.recordings.reader import in_tick_order
from lida.recordings.replay import replay
from tests.e2e.conftest import lida_experiment, run_mind

pytestmark = pytest.mark.e2e
PLACES = ("ur", "dl")


def one_trial(folder: Path, consistent: bool, pacing: str = "lockstep", original: bool = False) -> Path:
    """One trial (blank 40) of the priming scenario, recorded; `original`: the SMS without the extension."""
    folder.mkdir(parents=True, exist_ok=True)
    variant = folder / "variant.toml"
    declaration: dict = {
        "agent": {"extends": "priming"},
        "sim": {"priming": {"enabled": True, "trials": 1, "blank": 40, "consistent": consistent, "side": "dl"}},
    }
    if original:
        declaration["sms"] = {"priming": {"expected": []}}
    variant.write_bytes(tomli_w.dumps(declaration).encode())
    run = run_mind(folder, ticks=1400, pacing=pacing, LIDA_SCENARIO=str(variant), LIDA_STORE=str(folder / "store"))
    assert run.returncode == 0, run.output[-3000:]
    return run.recording


@pytest.fixture(scope="module")
def trials(tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("priming")
    return {name: one_trial(base / name, name == "consistent") for name in ("consistent", "inconsistent")}


def events(recording: Path) -> list[tuple[int, dict]]:
    return [(m.tick, e) for m in in_tick_order(recording) if m.key.endswith("/sms/priming") for e in m.body["events"]]


def forces_after(recording: Path, tick: int) -> list[dict[str, float]]:
    """The finger's two forces, as the SMS sent them, from `tick` on."""
    out = []
    for m in in_tick_order(recording):
        if m.key.endswith("/sms/motor") and m.tick >= tick:
            out.append({c["motor"]: c["value"] for c in m.body["commands"]})
    return out


def test_inconsistent_the_prime_readies_a_plan_the_finger_goes_the_wrong_way_then_corrects(trials):
    (trial,) = read_run(trials["inconsistent"]).trials
    assert trial.target == "dl" and not trial.consistent
    happened = events(trials["inconsistent"])
    primed = [(tick, e["plan"]) for tick, e in happened if e["event"] == "primed"]
    assert primed[0][1] == "point_ur" and primed[0][0] < trial.mask_onset  # the red prime, before any behavior
    assert primed[1][1] == "point_dl" and primed[1][0] >= trial.mask_onset  # the red mask
    started = [(tick, e) for tick, e in happened if e["event"] == "started"]
    assert {e["plan"] for _, e in started} == {"point_ur", "point_dl"} and len({t for t, _ in started}) == 1
    start = started[0][0]
    assert start - primed[1][0] > 40  # the behavior came the conscious way: well after the dorsal way's plan
    assert {e["plan"]: e["own"] for _, e in started} == {"point_ur": False, "point_dl": True}
    first = forces_after(trials["inconsistent"], start)[0]
    assert first["force_ur"] > first["force_dl"]  # the prime's plan waited longer: more tension
    assert trial.amplitude() > 0.005  # more than 5 mm the wrong way ...
    assert trial.arrived > start  # ... then to the red mask


def test_consistent_two_plans_go_straight_to_the_target(trials):
    (trial,) = read_run(trials["consistent"]).trials
    assert trial.consistent and trial.target == "dl"
    happened = events(trials["consistent"])
    assert [e["plan"] for _, e in happened if e["event"] == "primed"] == ["point_dl", "point_dl#2"]  # prime, mask
    assert trial.amplitude() < 0.001
    assert trial.arrived > trial.mask_onset
    assert trial.running_time < read_run(trials["inconsistent"]).trials[0].running_time  # no detour


def test_the_original_sms_is_not_primed(tmp_path, trials):
    """Chapter 7's starting point: without the extension the inconsistent trial goes as the consistent one."""
    (original,) = read_run(one_trial(tmp_path / "original", consistent=False, original=True)).trials
    (consistent,) = read_run(trials["consistent"]).trials
    assert original.amplitude() < 0.001
    assert abs(original.running_time - consistent.running_time) <= 10


def test_a_realtime_trial_replays_module_by_module(tmp_path):
    """The asynchronous mind's trial, kept as a regression test: every module's core, fed what the
    recording says it consumed, computes what it published (the SMS's tensions and forces too)."""
    recording = one_trial(tmp_path / "realtime", consistent=False, pacing="realtime")
    (trial,) = read_run(recording).trials
    assert trial.arrived > 0 and trial.amplitude() > 0.001  # it went the wrong way (how far varies in realtime)
    for module in ("sensory_memory", "procedural", "sms"):
        result = replay(recording, module)
        assert result.ok, result.report()


def test_the_priming_experiment_runs_at_a_reduced_size(tmp_path):
    """`lida experiment priming --quick`: both pacings, every output, the claims; replot gives the same."""
    out = tmp_path / "priming"
    summary = lida_experiment("priming", out, ports=12)
    for name in ("fig28_realtime.png", "fig28_lockstep.png", "amplitude_vs_blank.png", "priming_trials.csv",
                 "fig28.csv", "summary.json", "summary.txt", "priming_mechanism.png", "fig28_ablation_no_tension.png"):
        assert (out / name).is_file(), name
    assert set(summary["ablations"]) == {"no_tension", "slow_conscious", "fixed_limit"}
    (vanishes,) = summary["ablations"]["no_tension"]["predictions"]
    assert vanishes["holds"], vanishes  # no tension growth, no wrong way: the effect is the mechanism's
    later = summary["ablations"]["slow_conscious"]["predictions"][0]
    assert later["claim"] == "the onset comes later" and later["holds"], later
    assert sum(summary["provenance"].values()) > 30 and summary["provenance"]["unsaid"] == 0
    for pacing in ("realtime", "lockstep"):
        result = summary["pacings"][pacing]
        configs = result["configurations"]
        assert set(configs) == {f"{c}_blank{b}" for c in ("consistent", "inconsistent") for b in (0, 50)}
        assert all(c["kept"] >= 1 for c in configs.values())
        assert all(c["over_lag_bound"] >= 0 and c["rerun"] >= 0 for c in configs.values())
        assert [c["claim"] for c in result["claims"]][0] == "consistent goes straight to the target"
        assert configs["inconsistent_blank50"]["amplitude_mm"] > configs["inconsistent_blank0"]["amplitude_mm"]
        assert configs["inconsistent_blank50"]["peak_speed"] > configs["inconsistent_blank0"]["peak_speed"]
        assert all(20 <= c["arrival_period"] <= 60 for c in configs.values())  # then at rest on the target
    assert lida_experiment("priming", out, "--replot") == summary
    again = lida_experiment("priming", out, ports=12)  # resumed: every configuration is already run
    assert again == summary
