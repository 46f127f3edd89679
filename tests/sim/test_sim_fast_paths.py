"""The world's cached and vectorised readings equal straightforward reference readings.

``GripWorld`` reads contacts, sensors and ground truth through ids and addresses looked
up once; these references look everything up by name each time, as a first version
would, and must give the same values bit for bit (compared as msgpack bytes, which
tell 0.0 from -0.0) in every state of a scripted grip and of the other worlds.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import msgpack
import numpy as np
import pytest

from sim.core import SimCore, SimParams
from sim.world import LIFT_THRESHOLD, OBJECT_GEOM, VISION_RANGE, WORLDS_DIR, GripWorld
from tests.sim.test_sim_grip import grip_script


def reference_contacts(world: GripWorld) -> tuple[bool, set[int]]:
    """(touches anything outside the arm, finger geoms it touches), one contact struct at a time."""
    m, d = world.model, world.data
    obj = world._object_id
    arm = {g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == m.body_rootid[m.body("base").id]}
    fingers_of_arm = {m.geom("finger_left_geom").id, m.geom("finger_right_geom").id}
    supported = False
    fingers: set[int] = set()
    for i in range(d.ncon):
        c = d.contact[i]
        g1, g2 = int(c.geom1), int(c.geom2)
        b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
        if obj not in (b1, b2):
            continue
        other = g2 if b1 == obj else g1
        if other in fingers_of_arm:
            fingers.add(other)
        elif other not in arm:
            supported = True
    return supported, fingers


def _sensor(world: GripWorld, name: str) -> np.ndarray:
    m = world.model
    i = m.sensor(name).id
    return world.data.sensordata[m.sensor_adr[i] : m.sensor_adr[i] + m.sensor_dim[i]]


def _range(world: GripWorld, name: str) -> float:
    value = float(_sensor(world, name)[0])
    cutoff = float(world.model.sensor(name).cutoff[0])
    return -1.0 if value < 0.0 or (cutoff > 0.0 and value >= cutoff) else value


def reference_sensors(world: GripWorld) -> dict[str, Any]:
    """The Table 2 sensors read by name (the world must be refreshed)."""
    m, d = world.model, world.data
    beam = _range(world, "beam")
    seen: list[dict[str, Any]] = []
    if world._object_id is not None:
        geom = m.geom(OBJECT_GEOM)
        hand = d.site_xpos[m.site("grip_center").id]
        centre = d.xpos[world._object_id]
        if float(np.linalg.norm(centre[:2] - hand[:2])) <= VISION_RANGE:
            seen = [{
                "id": "object",
                "width": float(2 * geom.size[1]),
                "height": float(2 * geom.size[2]),
                "distance": float(centre[0] - hand[0]),
            }]
    return {
        "joints": {j: float(_sensor(world, f"pos_{j}")[0]) for j in ("joint1", "joint2", "joint3")},
        "aperture": float(_sensor(world, "finger_left")[0] + _sensor(world, "finger_right")[0]),
        "wrist_force": [float(x) for x in _sensor(world, "wrist_force")],
        "touch": {"left": float(_sensor(world, "touch_left")[0]), "right": float(_sensor(world, "touch_right")[0])},
        "beam": beam if beam < 0.0 else max(beam - float(m.site("beam").pos[1]), 0.0),
        "ir": {"upper": _range(world, "ir_upper"), "lower": _range(world, "ir_lower")},
        "vision": {"objects": seen},
    }


def reference_truth(world: GripWorld) -> dict[str, Any]:
    """Ground truth read by name (the world must be refreshed)."""
    m, d = world.model, world.data
    qpos = d.qpos
    out: dict[str, Any] = {
        "tips": [[float(x) for x in d.site_xpos[m.site(s).id]] for s in ("tip_left", "tip_right")],
        "hand": [float(x) for x in d.site_xpos[m.site("grip_center").id]],
        "joint3": [float(x) for x in d.xanchor[m.joint("joint3").id]],
        "base": [float(x) for x in d.xpos[m.body("base").id]],
        "aperture": float(sum(qpos[m.jnt_qposadr[m.joint(j).id]] for j in ("finger_left", "finger_right"))),
        "object": None,
        "object_rise": 0.0,
        "object_held": False,
        "object_lifted": False,
    }
    if world._object_id is None:
        return out
    pos = d.xpos[world._object_id]
    rise = float(pos[2]) - world._object_rest_z
    supported, fingers = reference_contacts(world)
    out.update(
        object=[float(x) for x in pos],
        object_rise=rise,
        object_held=len(fingers) == 2,
        object_lifted=(not supported) and rise > LIFT_THRESHOLD,
    )
    return out


def grip_states(params: SimParams, every: int = 1) -> Iterator[tuple[int, SimCore]]:
    """The core after every ``every``-th frame of the scripted grip (open, descend, close, lift)."""
    core = SimCore(params, seed=1)
    script = grip_script(core)
    pending: list[Any] = []
    tick = frames = 0
    while True:
        out = core.step(tick, {"motor": pending})
        pending = []
        if "truth" in out:
            if frames % every == 0:
                yield tick, core
            frames += 1
            try:
                msg = next(script)
            except StopIteration:
                return
            if msg is not None:
                pending = [msg]
        tick += 1


def same(a: Any, b: Any) -> bool:
    """Equal to the bit, as they go on the wire."""
    return msgpack.packb(a) == msgpack.packb(b)


def test_contact_scan_matches_the_reference_through_a_grip() -> None:
    seen = set()
    for tick, core in grip_states(SimParams()):
        world = core.world
        got = world._object_contacts()
        assert got == reference_contacts(world), f"tick {tick}"
        seen.add((got[0], len(got[1])))
    # the grip went through standing on the floor, touched by a finger or two, and held in the air
    assert (True, 0) in seen and (False, 2) in seen
    assert any(n == 1 or (supported and n == 2) for supported, n in seen)


@pytest.mark.parametrize("world", ["grip_pedestal.xml", "grip_barrier.xml", "grip_small.xml", "grip_none.xml"])
def test_readings_match_the_reference_in_every_world(world: str) -> None:
    for tick, core in grip_states(SimParams(world=world), every=3):
        w = core.world
        sensors, truth = w.sensors(), w.truth()
        assert same(sensors, reference_sensors(w)), f"tick {tick}"
        assert same(truth, reference_truth(w)), f"tick {tick}"


def test_readings_match_the_reference_through_a_grip() -> None:
    for tick, core in grip_states(SimParams()):
        w = core.world
        assert same(w.sensors(), reference_sensors(w)), f"tick {tick}"
        assert same(w.truth(), reference_truth(w)), f"tick {tick}"


def test_contact_scan_with_the_object_taken_away_and_put_back() -> None:
    world = GripWorld(WORLDS_DIR / "grip.xml")
    world.take_object_away()
    for _ in range(50):  # falling in free air: no contact with it at all
        world.step()
        world.truth()
        assert world._object_contacts() == reference_contacts(world) == (False, set())
    world.replace_object(0.01)
    for _ in range(20):
        world.step()
        world.truth()
        assert world._object_contacts() == reference_contacts(world)
    assert world._object_contacts()[0]  # back on the floor


def test_stepping_with_sensors_off_changes_no_state_and_no_reading() -> None:
    """GripWorld.step disables sensors inside mj_step; a plain mj_step world must agree to the bit."""
    import mujoco

    fast, plain = (SimCore(SimParams(), seed=1) for _ in range(2))
    flags = int(fast.world.model.opt.disableflags)

    def plain_step() -> None:
        mujoco.mj_step(plain.world.model, plain.world.data)
        plain.world._stale = True

    plain.world.step = plain_step  # type: ignore[method-assign]
    script = grip_script(fast)
    pending: list[Any] = []
    for tick in range(2000):
        a, b = fast.step(tick, {"motor": pending}), plain.step(tick, {"motor": pending})
        assert same(a, b), f"tick {tick}"
        for name in ("qpos", "qvel", "act", "qacc_warmstart"):
            assert getattr(fast.world.data, name).tobytes() == getattr(plain.world.data, name).tobytes()
        msg = next(script, None) if a else None
        pending = [msg] if msg is not None else []
    assert int(fast.world.model.opt.disableflags) == flags  # restored after every step


def test_pipeline_frames_share_nothing_with_its_buffers() -> None:
    from sim.sensors import SensorPipeline, SensorSpec, SensorSuite

    world = GripWorld(WORLDS_DIR / "grip.xml")
    suites = [SensorSuite(), SensorSuite(vision=SensorSpec(delay_ticks=3), joints=SensorSpec(noise_std=0.01))]
    for suite in suites:
        pipe = SensorPipeline(suite, np.random.default_rng(0))
        reading = world.sensors()
        pipe.observe(reading)
        first = pipe.emit()
        assert same(first["vision"], reading["vision"]) and first["vision"] is not reading["vision"]
        first["vision"]["objects"].clear()
        first["touch"]["left"] = 99.0
        again = pipe.emit()
        assert same(again["vision"], reading["vision"]) and again["touch"] == reading["touch"]


def test_copy_of_a_reading_equals_deepcopy() -> None:
    import copy

    from sim.sensors import _copy

    reading = GripWorld(WORLDS_DIR / "grip.xml").sensors()
    reading["extra"] = [None, True, 3, "s", (1.0, [2.0]), np.float64(-0.0)]
    copied = _copy(reading)
    assert copied == copy.deepcopy(reading) and copied is not reading
    assert copied["vision"]["objects"][0] is not reading["vision"]["objects"][0]
    assert copied["extra"][4][1] is not reading["extra"][4][1]  # anything else goes through deepcopy
