"""Chapter 4 on the whole mind: a grip that succeeds, awareness of execution, the experiment at a reduced size.

Recipes run:
    .venv/bin/lida experiment grip --quick
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from services.runtime.declarations import overlay, read
from services.runtime.inprocess import InProcessMind
from services.runtime.paths import ROOT, SCENARIOS
from services.runtime.wiring import wiring
from tests.support.procs import free_port_base

pytestmark = pytest.mark.e2e


def _broadcast_points(messages) -> list[str]:
    return [
        n["id"]
        for m in messages
        if m.key.endswith("/global_workspace/broadcast") and m.body["coalition"]["codelet"] == "expectation:grip"
        for n in m.body["coalition"]["nodes"]
    ]


def test_the_grip_succeeds_and_holding_is_broadcast(lockstep_runs):
    messages = lockstep_runs[0].messages()
    truths = [m for m in messages if m.key.endswith("/sim/truth")]
    assert truths[-1].body["object_lifted"] and truths[-1].body["object_held"]
    assert "holding" in _broadcast_points(messages)


def test_with_no_object_stuck_is_broadcast_and_the_arm_retracts_home():
    declaration = overlay(read(SCENARIOS / "grip.toml"), {"sim": {"take_away_at": 400}})
    messages = InProcessMind.build(wiring(), declaration, seed=0).run(4000)
    points = _broadcast_points(messages)
    assert "stuck" in points and "holding" not in points
    modules = [m.body["module"] for m in messages if m.key.endswith("/sms/motor")]
    assert "egypt" in modules and modules[-1] == "home"


def test_the_grip_experiment_runs_at_a_reduced_size(tmp_path):
    out = tmp_path / "grip"
    lida = str(Path(sys.executable).with_name("lida"))
    port = free_port_base(12)
    done = subprocess.run([lida, "experiment", "grip", "--quick", "--out", str(out), "--port", str(port)],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    for name in ("fig12_consecutive.png", "fig13_pedestal_barrier.png", "fig14_small_none.png", "fig15_aperture.png",
                 "robustness.png", "grip_traces.csv", "summary.json", "summary.txt"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    f15, profile = summary["fig15"]["max_aperture_before_close_m"], summary["fig15"]["profile_m"]
    assert f15["fig15_unmodified"] == pytest.approx(0.0656, abs=5e-4)
    assert profile["fig15_unmodified"]["squeezed"] < 0.025  # squeezed smaller than the width (line 940)
    dorsal = profile["fig15_dorsal"]
    assert dorsal["plateau"] == pytest.approx(0.030, abs=5e-4)  # the specified 1.2 x 0.025 (Eq. 10)
    for name in ("fig15_dorsal", "fig15_update", "fig15_context_0"):  # both MGA peaks (line 955)
        assert profile[name]["first_peak"] > 0.064 and profile[name]["second_peak"] > profile[name]["plateau"] + 0.02
    assert dorsal["squeezed"] < 0.025
    assert summary["fig15"]["wide_object_0.04m"] == pytest.approx(0.048, abs=5e-4)  # its own aperture
    at = summary["fig15"]["aperture_when_grab_starts_m"]
    assert 0.025 < at["fig15_update"] < at["fig15_dorsal"]  # the update process comes closer to the width
    assert summary["fig12"]["grips_completed"] >= 2
    assert summary["fig13"]["pedestal"] == {"gripped": True, "uncrash": True, "over": True}
    assert summary["fig13"]["barrier"]["gripped"] and summary["fig14"]["small"]["gripped"]
    assert summary["fig14"]["none"]["stuck"] and not summary["fig14"]["none"]["gripped"]
    small = summary["fig14"]["small"]
    assert small["skim_m"] > small["skim_m_default_object"]  # the small object: more skimming (Fig. 14 a)
    assert small["grip_height_m"] < small["grip_height_m_default_object"]  # and less lifting
    replot = subprocess.run([lida, "experiment", "grip", "--quick", "--out", str(out), "--replot"],
                            cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert replot.returncode == 0 and json.loads((out / "summary.json").read_text()) == summary
