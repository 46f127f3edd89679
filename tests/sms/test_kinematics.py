"""The arm's moves of chapter 4 (Eq. 1-9) as properties over reachable poses."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services.sms.kinematics import A_FORWARD_DOWN, MOVES, STEP, Arm, back_forth, move, toward, up_down, vertical

ARM = Arm(0.155, 0.135)
EPS = 1e-9

# A region where every move of one STEP stays reachable (checked in test_the_region_is_reachable):
# joint1 leaning forward 0.3-1.2 rad, joint3 0.5-1.5 rad, so joint2 = pi - a1 - a3 lies in (0.44, 2.35).
a1s = st.floats(0.3, 1.2)
a3s = st.floats(0.5, 1.5)
poses = st.builds(vertical, a1s, a3s)
fast = settings(max_examples=150, deadline=None)


def distance(pose) -> float:
    return ARM.distance(pose[0], pose[2])


def height(pose) -> float:
    return ARM.height(pose[0], pose[2])


def eq1(pose) -> float:
    return abs(sum(pose) - math.pi)


@fast
@given(poses, poses)
def test_eq1_holds_after_every_move(pose, home):
    for name in MOVES:
        after = move(ARM, pose, name, home)
        assert len(after) == 3
        assert eq1(after) < EPS, name


@fast
@given(poses)
def test_the_region_is_reachable(pose):
    assert up_down(ARM, pose, +STEP) is not None
    assert up_down(ARM, pose, -STEP) is not None
    assert back_forth(ARM, pose, +STEP) is not None
    assert back_forth(ARM, pose, -STEP) is not None
    assert back_forth(ARM, pose, +STEP, A_FORWARD_DOWN) is not None


@fast
@given(poses)
def test_lift_keeps_distance_and_raises_the_hand(pose):
    after = move(ARM, pose, "lift", pose)
    assert after[2] == pytest.approx(pose[2] + STEP, abs=EPS)  # Eq. 4
    assert abs(distance(after) - distance(pose)) < EPS  # Eq. 3
    assert height(after) > height(pose)


@fast
@given(poses)
def test_descend_keeps_distance_and_lowers_the_hand(pose):
    after = move(ARM, pose, "descend", pose)
    assert after[2] == pytest.approx(pose[2] - STEP, abs=EPS)  # Eq. 5
    assert abs(distance(after) - distance(pose)) < EPS  # Eq. 3
    assert height(after) < height(pose)


@fast
@given(poses)
def test_extend_and_back_keep_height(pose):
    extended = move(ARM, pose, "extend", pose)
    backed = move(ARM, pose, "back", pose)
    assert extended[2] == pytest.approx(pose[2] + STEP, abs=EPS)
    assert backed[2] == pytest.approx(pose[2] - STEP, abs=EPS)
    assert abs(height(extended) - height(pose)) < EPS  # Eq. 7
    assert abs(height(backed) - height(pose)) < EPS
    assert extended != pose and backed != pose


@fast
@given(poses)
def test_moves_of_opposite_sense_undo_each_other(pose):
    for there, back in (("lift", "descend"), ("descend", "lift"), ("extend", "back"), ("back", "extend")):
        again = move(ARM, move(ARM, pose, there, pose), back, pose)
        assert again == pytest.approx(pose, abs=1e-9), (there, back)


@fast
@given(poses)
def test_forward_down_scales_height(pose):
    after = move(ARM, pose, "forward_down", pose)
    assert after[2] == pytest.approx(pose[2] + STEP, abs=EPS)
    assert abs(height(after) - A_FORWARD_DOWN * height(pose)) < EPS  # Eq. 8-9
    assert A_FORWARD_DOWN == 0.95


@fast
@given(poses, poses)
def test_home_moves_a1_and_a2_by_at_most_a_step_and_converges(pose, home):
    current = pose
    steps = math.ceil(max(abs(home[0] - pose[0]), abs(home[1] - pose[1])) / STEP)
    for _ in range(steps):
        after = move(ARM, current, "home", home)
        assert abs(after[0] - current[0]) <= STEP + EPS
        assert abs(after[1] - current[1]) <= STEP + EPS
        # never moves away from home, joint by joint
        assert abs(home[0] - after[0]) <= abs(home[0] - current[0]) + EPS
        assert abs(home[1] - after[1]) <= abs(home[1] - current[1]) + EPS
        current = after
    assert current == pytest.approx(home, abs=1e-9)
    assert move(ARM, current, "home", home) == pytest.approx(home, abs=1e-9)  # and stays there


@fast
@given(poses)
def test_stay_keeps_the_pose(pose):
    assert move(ARM, pose, "stay", pose) == pose


def test_toward_with_a_custom_step():
    assert toward((0.0, 1.0, math.pi - 1.0), (1.0, 0.0, math.pi - 1.0), step=0.5) == pytest.approx(
        (0.5, 0.5, math.pi - 1.0)
    )


@pytest.mark.parametrize(
    ("pose", "name"),
    [
        (vertical(0.0, 1.0), "back"),  # arm1 straight up: Height cannot grow past arm1
        (vertical(0.0, 2.0), "back"),
        (vertical(math.pi / 2, 2.0), "lift"),  # arm1 horizontal: Distance cannot grow past arm1
        (vertical(math.pi / 2, 1.0), "descend"),
    ],
)
def test_an_unreachable_move_leaves_the_pose_unchanged(pose, name):
    da3 = {"back": -STEP, "lift": +STEP, "descend": -STEP}[name]
    solver = back_forth if name == "back" else up_down
    assert solver(ARM, pose, da3) is None
    assert move(ARM, pose, name, pose) == pose


@fast
@given(st.floats(0.5, 2.6))
def test_back_from_an_upright_arm_is_never_reachable(a3):
    pose = vertical(0.0, a3)
    assert move(ARM, pose, "back", pose) == pose


def test_an_unknown_move_raises_key_error():
    pose = vertical(0.6, 1.0)
    with pytest.raises(KeyError, match="unknown move 'jump'"):
        move(ARM, pose, "jump", pose)
    with pytest.raises(KeyError):
        move(ARM, pose, "", pose)


def test_moves_are_the_documented_seven():
    assert MOVES == ("lift", "descend", "extend", "back", "forward_down", "home", "stay")


# ----------------------------------------------------------------------------- in the world's frame
def _world():
    from sim.core import SimCore, SimParams

    return SimCore(SimParams()).world.geometry


@fast
@given(st.floats(0.18, 0.30), st.floats(0.0, 0.10))
def test_forward_and_slightly_down_goes_forward_and_down_wherever_the_hand_works(x, z):
    """Line 916, "going forward and slightly downward to skim the surface", with Eq. 8-9 (lines 844-857).

    The fingertips' world position, from the world's own geometry, for every hand-down pose
    of the grip workspace (tips x 0.18-0.30 m, z 0-0.10 m, the floor included): one forward-down
    step takes them forward and down by (1 - A) x Height, Height > 0 (joint3 above joint1).
    """
    from sim.kinematics import ik_hand_down, tip_position

    g = _world()
    arm = Arm(g.arm1L, g.arm2L)
    pose = ik_hand_down(g, x, z)
    assert arm.height(pose[0], pose[2]) > 0
    after = move(arm, pose, "forward_down", pose)
    (x0, z0), (x1, z1) = tip_position(g, pose[0], pose[2]), tip_position(g, after[0], after[2])
    assert x1 > x0 + 0.003  # forward, at least 3 mm a step
    assert z1 < z0  # and down
    assert z0 - z1 == pytest.approx((1 - A_FORWARD_DOWN) * arm.height(pose[0], pose[2]), abs=1e-9)
    if z <= 0.02:  # skimming the surface: slightly down, at least twice as far forward as down
        assert z0 - z1 < 0.5 * (x1 - x0)
