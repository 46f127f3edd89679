"""Specification (Eq. 10-11, the suppress between the dorsal and context associations) and update."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from services.sms.specification import SpecificationParams, UpdateParams, aperture, specify, update
from tests.support.declared import declared

P = declared("sms").specification  # the grip declaration's: Eq. 10-11 and the widths of PAM's size labels
FRESH = {"object_width": 0.025}
CONTEXT = {"object": "object", "size": "small", "width": 0.025}


def spec(p: SpecificationParams = P, dorsal=FRESH, width_tick=100, tick=102, bindings=CONTEXT, seed=0):
    return specify(p, dorsal, width_tick, tick, bindings, np.random.default_rng(seed))


def test_eq10_dorsal_aperture():
    got = spec()
    assert got.source == "dorsal"
    assert got.values == {"grip_aperture": pytest.approx(0.026)}  # 0.025 x 1.2 - 0.004; the MGA peaks stay fixed
    assert aperture(0.04, 1.2, P) == pytest.approx(0.044)
    assert aperture(1.0, 1.2, P) == P.max_aperture  # clipped to the gripper


def test_the_dorsal_association_suppresses_the_context_one():
    assert spec(bindings={"size": "large", "width": 0.04}).values["grip_aperture"] == pytest.approx(0.026)


@pytest.mark.parametrize(
    ("p", "width_tick", "dorsal", "reason"),
    [
        (replace(P, dorsal_association=False), 100, FRESH, "unfamiliar skill"),
        (replace(P, semantic_analysis=True), 100, FRESH, "semantic analysis"),
        (P, 100 - P.delay_ticks - 10, FRESH, "dorsal data delayed"),  # the last width is too old
        (P, None, {}, "dorsal data delayed"),  # the width never came (the data terminated)
    ],
)
def test_the_context_specifies_when_the_dorsal_association_cannot(p, width_tick, dorsal, reason):
    got = spec(p, dorsal=dorsal, width_tick=width_tick)
    assert got.source == "context"
    assert got.reason == reason
    assert 1.0 <= got.rate <= 1.1
    assert got.width == pytest.approx(got.rate * 0.025)  # Eq. 11
    assert got.values["grip_aperture"] == pytest.approx(got.rate * 0.025 * 1.2 - 0.004)


def test_context_apertures_spread_over_the_approximate_rate():
    p = replace(P, dorsal_association=False)
    values = [spec(p, seed=s).values["grip_aperture"] for s in range(200)]
    lo, hi = 0.025 * 1.2 * 1.0 - 0.004, 0.025 * 1.2 * 1.1 - 0.004
    assert all(lo <= v <= hi for v in values)
    assert max(values) - min(values) > 0.8 * (hi - lo)  # they really spread over the range
    five = [spec(p, seed=s).values["grip_aperture"] for s in range(5)]
    assert len(set(five)) == 5
    # the spread is the rate's: a larger approximate rate, a larger aperture (Eq. 11 into Eq. 10)
    drawn = sorted((spec(p, seed=s).rate, spec(p, seed=s).values["grip_aperture"]) for s in range(20))
    assert [v for _, v in drawn] == sorted(v for _, v in drawn)


def test_context_width_falls_back_on_the_size_label():
    p = replace(P, dorsal_association=False)
    assert spec(p, bindings={"size": "large"}).width / spec(p, bindings={"size": "large"}).rate == pytest.approx(0.04)
    assert spec(p, bindings={"size": "small"}).width / spec(p, bindings={"size": "small"}).rate == pytest.approx(0.025)
    nothing = spec(p, bindings={"size": "medium"})
    assert nothing.source == "default" and nothing.values == {}


def test_unmodified_controller_binds_nothing():
    got = spec(replace(P, enabled=False))
    assert got.source == "default" and got.values == {}  # the template keeps its 0.0656 m


def test_semantic_analysis_without_a_context_width_falls_back_on_the_sensed_one():
    got = spec(replace(P, semantic_analysis=True), bindings={})
    assert got.source == "dorsal"


def test_update_brings_the_aperture_closer_to_the_width():
    u = UpdateParams(enabled=True)
    values = [update(u, P, FRESH, 100, 102, step)["grip_aperture"] for step in range(0, 100, 5)]
    assert values[0] == pytest.approx(0.026)  # starts at the specification's magnification
    assert all(b <= a for a, b in zip(values, values[1:], strict=False))  # never opens again
    assert values[-1] == pytest.approx(0.025 * 1.05 - 0.004)
    # the grippers then open to that plus the closed gap, 0.025 x 1.05: closer to the width, still clear of it
    assert 0.025 < values[-1] + 0.004 < 0.027
    assert update(UpdateParams(), P, FRESH, 100, 102, 10) == {}  # disabled
    assert update(u, P, {}, None, 102, 10) == {}  # no sensed width: nothing to update from
    assert update(u, replace(P, dorsal_association=False), FRESH, 100, 102, 10) == {}


@pytest.mark.parametrize(
    ("kind", "fields", "message"),
    [
        (SpecificationParams, {"magnification": 0.0}, "magnification"),
        (SpecificationParams, {"approximate_rate": (1.1, 1.0)}, "approximate_rate"),
        (SpecificationParams, {"closed_gap": -1.0}, "closed_gap"),
        (UpdateParams, {"start": 1.1, "end": 1.2}, "end"),
        (UpdateParams, {"steps": 0}, "steps"),
    ],
)
def test_params_check(kind, fields, message):
    with pytest.raises(ValueError, match=message):
        kind(**fields).check()
