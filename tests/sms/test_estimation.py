"""The estimation process of chapter 5: eta (Eq. 17-18), the modified Kalman filter (Eq. 12-14, 16, 19),
the memory of errors and its persistence, and the SMS estimating, stopping and remembering."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.sms.core import SmsCore, SmsParams
from services.sms.estimation import (
    EstimationParams,
    Estimator,
    InternalModel,
    ServoModel,
    eta,
    load_levers,
    load_motion,
    vertical_levers,
)
from services.sms.kinematics import Arm
from services.sms.memory import ErrorMemory, SensoryMotorMemory


# ----------------------------------------------------------------------------- eta, Eq. 17-18
def test_eta_is_one_with_no_errors_and_spans_half_to_one_and_a_half():
    assert eta(0, 0) == 1.0  # "the value of eta is 1.0, which is considered the default" (line 1154)
    assert eta(100, 0) == pytest.approx(1 / (1 + math.exp(-6.0)) + 0.5)  # t = 1: steady, near 1.5
    assert eta(100, 100) == pytest.approx(1 / (1 + math.exp(6.0)) + 0.5)  # t = -1: switching, near 0.5
    assert eta(10, 5) == pytest.approx(1.0)  # t = 0
    assert 1.49 < eta(30, 0) < 1.5 and 0.5 < eta(30, 30) < 0.51
    values = [eta(30, s) for s in range(31)]
    assert all(a > b for a, b in zip(values, values[1:], strict=False))  # more switches, less learning
    assert eta(10, 0, theta=0.0) == 1.0  # theta tunes the effect of t
    with pytest.raises(ValueError, match="n >= 0"):
        eta(-1, 0)


# ----------------------------------------------------------------------------- the memory of errors
def test_the_memory_counts_errors_and_switches_of_their_sign():
    memory = ErrorMemory()
    for error in (0.002, 0.001, -0.003, -0.001, 0.004):
        memory = memory.after(error)
    assert (memory.n, memory.s, memory.type) == (5, 2, 1)  # + + - - +: two switches
    assert memory.after(0.0) == memory  # an error of 0 has no type
    assert memory.after(float("nan")) == memory
    assert ErrorMemory().after(-0.001) == ErrorMemory(1, 0, -1)  # the first error is no switch


def test_the_memory_of_errors_persists_in_sensory_motor_memory(tmp_path):
    path = tmp_path / "sms.sqlite"
    memory = SensoryMotorMemory(path)
    memory.remember_error("lift", 0.001)
    memory.remember_error("lift", -0.001)
    memory.close()  # a process killed after the commit keeps it too (WAL, full sync; tests/sms/test_memory.py)
    again = SensoryMotorMemory(path)
    assert again.errors("lift") == ErrorMemory(2, 1, -1)
    assert again.errors("grip") == ErrorMemory()
    again.forget_errors("lift")
    assert again.errors("lift") == ErrorMemory()


# ----------------------------------------------------------------------------- the modified Kalman filter
def reference(x, p, u, z, q, r, eta_value):
    """Eq. 12-14, 16 and 19 written out, per joint (A = B = C = 1)."""
    x_minus = x + u  # Eq. 12
    p = p + q  # Eq. 13
    k = p / (p + r)  # Eq. 14
    x = x_minus + eta_value * k * (z - x_minus)  # Eq. 19
    return x, (1 - k) * p, k  # Eq. 16


@pytest.mark.parametrize("eta_value", [1.0, 0.5, 1.5])
def test_the_estimator_is_eq_12_to_19_on_a_known_linear_system(eta_value):
    rng = np.random.default_rng(3)
    params = EstimationParams(kind="memory", sensor_noise=0.01, model_noise=0.002, initial_uncertainty=0.005)
    q, r = params.model_noise**2, params.sensor_noise**2
    true = np.array([0.1, 1.6, 1.4])
    est = Estimator(params, tuple(true), eta_value)
    x, p = true.copy(), np.full(3, params.initial_uncertainty**2)
    errors, raw = [], []
    u_prev = np.zeros(3)
    for _ in range(200):
        z = true + rng.normal(0, params.sensor_noise, 3)
        got = np.array(est.step(tuple(z)))
        x, p, k = reference(x, p, u_prev, z, q, r, eta_value)
        np.testing.assert_allclose(got, x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(est.gain, k, rtol=1e-9)  # K unscaled by eta (Eq. 14)
        np.testing.assert_allclose(est.kf.P.diagonal(), p, rtol=1e-9)  # Eq. 16
        errors.append(got - true)
        raw.append(z - true)
        u = rng.normal(0, 0.01, 3)  # the commanded motion, sent now, seen by the model one step later
        est.commanded(tuple(u))
        true = true + u + rng.normal(0, params.model_noise, 3)
        u_prev = u
    if eta_value <= 1.0:  # with its designed gain or less, the filter beats the raw senses
        assert np.std(errors[50:]) < 0.8 * np.std(raw[50:])


def test_with_eta_one_it_is_filterpy_s_own_kalman_filter():
    from filterpy.kalman import KalmanFilter

    rng = np.random.default_rng(5)
    params = EstimationParams(kind="kalman", sensor_noise=0.01, model_noise=0.003)
    est = Estimator(params, (0.0, 0.0, 0.0))
    kf = KalmanFilter(dim_x=3, dim_z=3, dim_u=3)
    kf.F, kf.B, kf.H = np.eye(3), np.eye(3), np.eye(3)
    kf.x, kf.P = np.zeros((3, 1)), np.zeros((3, 3))
    kf.Q, kf.R = np.eye(3) * 0.003**2, np.eye(3) * 0.01**2
    u = np.zeros(3)
    for _ in range(100):
        z = rng.normal(0, 0.05, 3)
        kf.predict(u=u.reshape(3, 1))
        kf.update(z.reshape(3, 1))
        np.testing.assert_allclose(est.step(tuple(z)), kf.x.ravel(), atol=1e-12)
        u = rng.normal(0, 0.01, 3)
        est.commanded(tuple(u))


def test_plain_kalman_ignores_eta_and_none_dead_reckons():
    start = (0.1, 1.6, 1.4)
    plain = Estimator(EstimationParams(kind="kalman"), start, eta_value=1.5)
    assert plain.eta == 1.0
    none = Estimator(EstimationParams(kind="none"), start)
    none.commanded((0.01, 0.0, -0.01))
    assert none.step((9.0, 9.0, 9.0)) == pytest.approx((0.11, 1.6, 1.39))  # the senses are not used
    with pytest.raises(ValueError, match="kind: expected one of none, kalman, memory"):
        EstimationParams(kind="ekf").check()


def test_the_believed_load_pulls_each_joint_by_its_lever():
    arm = Arm(0.155, 0.135)
    pose = (0.3, 1.6, math.pi - 1.9)
    motion = load_motion(arm, pose, 0.2, (5.0, 4.0, 2.0), 0.01)
    assert motion[0] == pytest.approx(0.01 * 0.2 * 9.81 * arm.distance(pose[0], pose[2]) / 5.0)
    assert motion[1] == pytest.approx(0.01 * 0.2 * 9.81 * 0.135 * math.sin(pose[2]) / 4.0)
    assert motion[2] == 0.0
    assert load_motion(arm, pose, 0.4, (5.0, 4.0, 2.0), 0.01)[0] == pytest.approx(2 * motion[0])


# ----------------------------------------------------------------------------- the SMS estimating
def lift_sms(tmp_path=None, **overrides) -> SmsCore:
    params = SmsParams(
        period=10,
        phase=2,
        networks=["lift.toml"],
        templates={"lift": "lift"},
        stop_actions=["stop"],
        drive="velocity",
        step=0.008,
        believed_load=0.2,
        estimation=EstimationParams(kind="memory"),
        **overrides,
    )
    return SmsCore(params, seed=0, store_dir=tmp_path)


class Msg:
    def __init__(self, tick: int, body: dict) -> None:
        self.tick, self.body = tick, body


def frame(tick: int, joints, seen: float | None = None, squeezed: bool = True) -> Msg:
    values = {"joint1": joints[0], "joint2": joints[1], "joint3": joints[2], "aperture": 0.024}
    values["beam"] = 0.0 if squeezed else -1.0
    if seen is not None:
        values["feedback_hand_z"] = seen
    return Msg(tick, {"values": values, "frame_tick": tick})


def behavior(action: str, bid: str = "b1") -> Msg:
    return Msg(0, {"id": bid, "action": action, "bindings": {}})


def test_the_sms_lifts_from_its_estimate_stops_and_remembers_the_error(tmp_path):
    sms = lift_sms(tmp_path)
    joints = (0.35, 1.55, math.pi - 1.9)
    out = sms.step(2, {"dorsal": [frame(0, joints)], "behavior": [behavior("lift")]})
    assert out["estimate"][0]["estimation"] == "memory" and out["estimate"][0]["eta"] == 1.0
    speeds = []
    for k in range(1, 8):
        out = sms.step(2 + 10 * k, {"dorsal": [frame(10 * k, joints)]})
        speeds.append([c["value"] for c in out["motor"][0]["commands"] if c["motor"].startswith("joint")])
        assert out["estimate"][0]["frame_tick"] == 10 * k
    assert all(len(s) == 3 for s in speeds) and any(abs(v) > 0 for v in speeds[-1])  # rad/s once held 3 steps
    est = sms.running("lift").estimator
    assert est is not None and est.gain[0] > 0  # the senses correct it
    # the stop, with the hand shown 2 mm below where the SMS believes it: a positive error is remembered
    believed = sms._hand(est.state)[1]
    out = sms.step(82, {"dorsal": [frame(80, joints, seen=believed - 0.002)], "behavior": [behavior("stop", "b2")]})
    stop = out["estimate"][0]["stop"]
    assert stop["error"] == pytest.approx(sms._hand(est.state)[1] - (believed - 0.002))
    assert stop["memory"] == {"n": 1, "s": 0, "type": 1}
    assert out["motor"][0]["module"] == "stop"  # velocity drive: zero speeds, once
    assert [c["value"] for c in out["motor"][0]["commands"]] == [0.0, 0.0, 0.0]
    assert "motor" not in sms.step(92, {"dorsal": [frame(90, joints)]})
    sms.stop()
    again = lift_sms(tmp_path)  # a new process: the memory survived, and sets eta for the next lift
    again.step(2, {"dorsal": [frame(0, joints)], "behavior": [behavior("lift")]})
    assert again.running("lift").eta == pytest.approx(eta(1, 0))


def test_only_a_core_that_estimates_imports_the_kalman_filter():
    """filterpy (and scipy.stats under it) costs half a second of start-up: a grip SMS, which
    dead-reckons, never imports it; a lift SMS does, when it is built, not at its first lift."""
    import subprocess
    import sys

    from services.runtime.paths import ROOT

    code = (
        "import sys\n"
        "from services.runtime.declarations import build, read\n"
        "from services.sms.core import SmsCore\n"
        "from services.runtime.paths import ROOT\n"
        "for scenario in ('grip', 'lift'):\n"
        "    table = read(ROOT / 'scenarios' / f'{scenario}.toml').get('sms', {})\n"
        "    SmsCore(build(SmsCore.Params, table, scenario, 'sms'), 0)\n"
        "    print(scenario, 'filterpy' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    assert out.split("\n")[:2] == ["grip False", "lift True"], out


# ----------------------------------------------------------------------------- the internal model's servos
GAINS = (5.0, 4.0, 2.0)


def test_the_plain_internal_model_is_the_command_plus_the_believed_load():
    arm, pose = Arm(0.155, 0.135), (0.3, 1.6, math.pi - 1.9)
    model = InternalModel(arm, ServoModel(), GAINS, 0.01, 0.2)
    command = np.array([0.001, -0.002, 0.008])
    np.testing.assert_array_equal(model.motion(command, pose, True), command + load_motion(arm, pose, 0.2, GAINS, 0.01))
    np.testing.assert_array_equal(model.motion(command, pose, False), command)


def test_inertia_makes_a_step_of_speed_lag_and_damping_makes_it_droop():
    arm, pose = Arm(0.155, 0.135), (0.3, 1.6, math.pi - 1.9)
    command = np.array([0.002, -0.004, 0.008])  # rad a 10 ms step
    lagging = InternalModel(arm, ServoModel(inertia=(0.03, 0.015, 0.007)), GAINS, 0.01, 0.0)
    moves = np.array([lagging.motion(command, pose, False) for _ in range(30)])
    assert np.all(np.abs(moves[0]) < np.abs(command))  # the first step lags the command
    np.testing.assert_allclose(moves[-1], command, rtol=1e-6)  # then the servo is at speed
    lag = np.array([0.03, 0.015, 0.007]) / np.array(GAINS)  # s, I / kv
    np.testing.assert_allclose(30 * command - moves.sum(axis=0), command / 0.01 * lag, rtol=1e-3)  # lost: speed x T
    damped = InternalModel(arm, ServoModel(damping=(0.1, 0.1, 0.1)), GAINS, 0.01, 0.0)
    np.testing.assert_allclose(damped.motion(command, pose, False), command * np.array(GAINS) / (np.array(GAINS) + 0.1))


def test_the_tilted_hand_s_levers_are_the_world_s():
    """With the hand's angle in them, the levers are what MuJoCo's Jacobian gives the held box's centre."""
    import mujoco

    from sim.world import ArmDrive, build_model

    model = build_model("sim/worlds/grip.xml", None, ArmDrive(drive="velocity", gravity_compensation=True))
    data = mujoco.MjData(model)
    arm = Arm(SmsParams().arm1, SmsParams().arm2)
    joints = ("joint1", "joint2", "joint3")
    dofs = [model.jnt_dofadr[model.joint(j).id] for j in joints]
    for tilt in (0.0, 0.03, -0.05):
        pose = (0.8, math.pi - 0.8 - 1.03 + tilt, 1.03)  # the lift's start pose, the hand tilted by `tilt`
        for joint, angle in zip(joints, pose, strict=True):
            data.qpos[model.jnt_qposadr[model.joint(joint).id]] = angle
        mujoco.mj_forward(model, data)
        body, centre = model.jnt_bodyid[model.joint("joint3").id], 0.188
        frame, origin = data.xmat[body].reshape(3, 3), data.xpos[body]
        if tilt == 0.0:  # the box's centre, straight below joint3, fixed in the hand's frame
            below = data.xanchor[model.joint("joint3").id] + np.array([0.0, 0.0, -centre])
            local = frame.T @ (below - origin)
        point = origin + frame @ local
        jacp = np.zeros((3, model.nv))
        mujoco.mj_jac(model, data, jacp, None, point, body)
        levers, _ = load_levers(arm, pose, centre)
        np.testing.assert_allclose(levers, -jacp[2, dofs], atol=2e-4)  # generalised gravity force / (m g)
        if tilt == 0.0:
            np.testing.assert_allclose(levers, vertical_levers(arm, pose), atol=2e-4)
    with pytest.raises(ValueError, match="servos.inertia: expected three finite numbers >= 0"):
        EstimationParams(servos=ServoModel(inertia=(0.1, -1.0, 0.0))).check()
