"""The SMS's estimation process (Dong 2016, ch. 5, Fig. 17): an internal model corrected by the senses.

The estimated state is the arm's joints 1-3 (rad). Each SMS step:

- *prediction* (the internal model, Eq. 12-13): x- = A x + B u with A = B = I, where u is the
  efference copy of the joint motion commanded one step earlier (a FIFO of length one: "a
  one-step delay between the motor commands and the current sensory data", line 1183) plus the
  motion the model believes the held load adds (``load_motion``); P = P + Q;
- *correction* (Eq. 14, 16, 19): K = P / (P + R); x = x- + eta K (Cz - x-) with C = I and z the
  sensed joints; P = (1 - K) P. eta is the learning rate that the memory of errors gives
  (``eta`` below, Eq. 17-18); it is 1 in a plain Kalman filter.

The filter itself is filterpy's ``KalmanFilter``, imported only by a core that estimates
(``kind`` "kalman" or "memory"): filterpy pulls in scipy.stats, half a second of start-up that
the grip, push and priming SMS, and every rejoin of theirs, need not pay. eta is applied to the
correction it makes:
after ``update(z)`` has set x to x- + K (z - x-) (and P to (I - K) P (I - K)' + K R K', equal to
Eq. 16's (1 - K) P for this gain), x is set to x- + eta (x - x-). So K and P follow Eq. 14 and 16
with the gain unscaled, and only the state moves by eta times the correction (Eq. 19).

The load model: a velocity-driven joint whose servo force is kv (u - v) settles, under a
load torque tau, at v = u + tau / kv. A mass m held at the grip centre (below joint3, the hand
vertical) pulls on joint i with tau_i = m g r_i, r_i the horizontal distance from joint i to the
grip centre (positive ahead of the joint, with the joints' axes the world's y). The internal
model knows its motors' gains and believes the mass it holds (``believed_load``); a different
real mass is what makes it err, one way for a heavier object and the other for a lighter one.

That load model is the chapter's: a servo that reaches its speed at once (A = B = I), frictionless
joints, the hand taken as vertical (no pull on joint3). Even at the believed mass, the world's arm
differs from it in three ways, and the internal model can be given each (``ServoModel``, off by
default) to measure its share of the error: the joints' inertia (a servo of gain kv takes
I / kv to reach a new speed: acceleration), their viscous damping (the speed droops to
kv / (kv + b) of the command), and the hand's tilt, which pulls on joint3 and shifts the other
levers.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .kinematics import Arm, Pose

GRAVITY = 9.81  # m/s^2
THETA = 6.0  # Eq. 17, "set to 6.0 by default"
ESTIMATIONS = ("none", "kalman", "memory")


def eta(n: int, s: int, theta: float = THETA) -> float:
    """Eq. 17-18: eta = 1 / (1 + exp(-theta t)) + 0.5, t = 1 - 2 s / n (t = 0 when n = 0).

    n errors remembered, s switches of their sign: a steady environment (few switches) gives
    eta near 1.5, a rapidly switching one near 0.5; no errors yet gives the default 1.0.
    """
    if n < 0 or s < 0:
        raise ValueError(f"eta: expected n >= 0 and s >= 0, got n={n}, s={s}")
    t = 0.0 if n == 0 else 1.0 - 2.0 * s / n
    return 1.0 / (1.0 + math.exp(-theta * t)) + 0.5


@dataclass(frozen=True)
class ServoModel:
    """What the internal model knows of the velocity servos beyond their gains (all off: the chapter's model).

    ``inertia`` (kg m^2, joints 1-3, the arm alone; the believed load adds m d^2, d its distance from
    the joint): the servo reaches a new speed with time constant I / (kv + b), so a step's motion
    lags the command (acceleration). ``damping`` (N m s/rad): the joints' viscous friction, which
    the servo works against. ``tilt``: the load's levers from all three joints, the hand's angle
    included (the chapter takes the hand as vertical, which leaves joint3 unloaded);
    ``load_centre`` is then the held object's centre's distance from joint3 along the hand.
    """

    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)  # kg m^2, joints 1-3 without the load (0: no acceleration)
    damping: tuple[float, float, float] = (0.0, 0.0, 0.0)  # N m s/rad, the joints' viscous damping
    tilt: bool = False  # true: the load's levers take the hand's angle (joint3 loaded)
    load_centre: float = 0.188  # m, joint3 to the held box's centre (the lift's start pose; sim/worlds/arm.xml)

    @property
    def plain(self) -> bool:
        """True for the chapter's model: instant, frictionless servos and a vertical hand."""
        return not (any(self.inertia) or any(self.damping) or self.tilt)

    def check(self) -> None:
        """Reject values the servos cannot have, naming the key."""
        for name in ("inertia", "damping"):
            value = getattr(self, name)
            if len(value) != 3 or not all(isinstance(v, int | float) and math.isfinite(v) and v >= 0 for v in value):
                raise ValueError(f"servos.{name}: expected three finite numbers >= 0, got {value!r}")
        if not isinstance(self.tilt, bool):
            raise ValueError(f"servos.tilt: expected true or false, got {self.tilt!r}")
        if not (isinstance(self.load_centre, int | float) and 0 <= self.load_centre < 1):
            raise ValueError(f"servos.load_centre: expected a distance in [0, 1) m, got {self.load_centre!r}")


@dataclass(frozen=True)
class EstimationParams:
    """How the SMS estimates its arm's joints.

    ``kind``: "none" (online control dead-reckons from the commands, as without an estimation
    process), "kalman" (Eq. 12-16, eta = 1), "memory" (Eq. 19, eta from the memory of errors).
    ``sensor_noise`` is what the model takes the joint sensors' noise to be (R = its square);
    ``model_noise`` the internal model's per-step uncertainty (Q = its square), a calibrated
    value (the chapter gives none): small, so the model is trusted and its errors show, as in
    Wolpert et al. (1995); ``initial_uncertainty`` is P at the start of a plan (0: the joints
    sensed then are taken as the start).
    """

    kind: str = "none"  # "none" (dead reckoning from the commands), "kalman" (eta = 1) or "memory" (Eq. 19)
    sensor_noise: float = math.radians(0.1)  # rad, std of each sensed joint (ch. 5: 0.1 degree)
    model_noise: float = 1e-4  # rad per step, std of the internal model's prediction (calibrated)
    initial_uncertainty: float = 0.0  # rad, std of the estimate when a plan starts
    theta: float = THETA  # Eq. 17
    servos: ServoModel = field(default_factory=lambda: ServoModel())  # what the internal model knows of the joints

    def check(self) -> None:
        """Reject settings the filter cannot run with, naming the key."""
        if self.kind not in ESTIMATIONS:
            raise ValueError(f"kind: expected one of {', '.join(ESTIMATIONS)}, got {self.kind!r}")
        for name in ("sensor_noise", "model_noise", "initial_uncertainty", "theta"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: expected a finite number >= 0, got {value!r}")
        if self.sensor_noise == 0 and self.initial_uncertainty == 0 and self.model_noise == 0:
            raise ValueError("sensor_noise: expected a positive noise somewhere (R = P = Q = 0 leaves K undefined)")
        self.servos.check()


def load_motion(arm: Arm, pose: Pose, mass: float, gains: tuple[float, float, float], dt: float) -> np.ndarray:
    """The joint motion (rad) a held mass adds in one step of velocity drive: dt m g r_i / kv_i.

    r_1 is Eq. 2's Distance (joint1 to joint3, the grip centre straight below joint3), r_2 the
    part of it beyond joint2, r_3 = 0 (the hand vertical).
    """
    torques = mass * GRAVITY * vertical_levers(arm, pose)
    return dt * torques / np.asarray(gains, dtype=float)


def vertical_levers(arm: Arm, pose: Pose) -> np.ndarray:
    """The held object's horizontal levers from joints 1-3 with the hand vertical (m): r_3 = 0."""
    a1, _, a3 = pose
    return np.array([arm.distance(a1, a3), arm.arm2 * math.sin(a3), 0.0])


def load_levers(arm: Arm, pose: Pose, centre: float) -> tuple[np.ndarray, np.ndarray]:
    """The held object's horizontal levers r_i and squared distances d_i^2 from joints 1-3, hand tilt included.

    Joint1 is the origin; link1 points at a1 from the vertical, link2 at a1 + a2, the hand at
    a1 + a2 + a3 (pi: straight down, where r_3 = 0 and r_1, r_2 are ``load_motion``'s).
    """
    a1, a2, a3 = pose
    links = (
        arm.arm1 * np.array([math.sin(a1), math.cos(a1)]),
        arm.arm2 * np.array([math.sin(a1 + a2), math.cos(a1 + a2)]),
        centre * np.array([math.sin(a1 + a2 + a3), math.cos(a1 + a2 + a3)]),
    )
    load = links[0] + links[1] + links[2]
    joints = (np.zeros(2), links[0], links[0] + links[1])
    offsets = [load - j for j in joints]
    return np.array([o[0] for o in offsets]), np.array([o @ o for o in offsets])


class InternalModel:
    """The SMS's belief about its velocity servos: a step's joint motion from its command and load.

    Each joint i: I_i v' = kv_i (u_i - v_i) - b_i v_i + tau_i, u the commanded speed (the
    efference copy over dt), tau the believed load's torque m g r_i. Over a step with u and tau
    held, v relaxes towards v_ss = (kv u + tau) / (kv + b) with time constant T = I / (kv + b);
    the motion is v_ss dt + (v0 - v_ss) T (1 - exp(-dt / T)). With I = b = 0 and the hand
    vertical it is ``load_motion``'s u dt + dt tau / kv, computed the same way.
    """

    def __init__(
        self, arm: Arm, servos: ServoModel, gains: tuple[float, float, float], dt: float, believed_load: float
    ) -> None:
        """A model at rest (a plan starts with the arm still)."""
        self.arm, self.servos, self.dt, self.mass = arm, servos, dt, believed_load
        self.gains = np.asarray(gains, dtype=float)
        self.velocity = np.zeros(3)

    def motion(self, command: np.ndarray, pose: Pose, loaded: bool) -> np.ndarray:
        """The joint motion (rad) of one step commanded `command` (rad) from `pose`, carrying the load if `loaded`."""
        carried = loaded and self.mass > 0.0
        s = self.servos
        if s.plain:
            return command + (load_motion(self.arm, pose, self.mass, tuple(self.gains), self.dt) if carried else 0.0)
        torque, inertia = np.zeros(3), np.asarray(s.inertia, dtype=float)
        if carried:
            levers, squared = load_levers(self.arm, pose, s.load_centre)
            if not s.tilt:
                levers = vertical_levers(self.arm, pose)
            torque = self.mass * GRAVITY * levers
            inertia = inertia + self.mass * squared
        resist = self.gains + np.asarray(s.damping, dtype=float)
        settled = (self.gains * command / self.dt + torque) / resist
        if not inertia.any():
            self.velocity = settled
            return settled * self.dt
        lag = inertia / resist
        decay = np.exp(-self.dt / np.where(lag > 0, lag, 1.0))
        decay = np.where(lag > 0, decay, 0.0)
        moved = settled * self.dt + (self.velocity - settled) * lag * (1.0 - decay)
        self.velocity = settled + (self.velocity - settled) * decay
        return moved


def kalman_filter_class() -> Any:
    """filterpy's KalmanFilter, imported on first use (see the module docstring)."""
    return importlib.import_module("filterpy.kalman").KalmanFilter


class Estimator:
    """One plan's estimate of the joints: filterpy's Kalman filter with eta on the correction.

    With ``kind = "none"`` there is no filter: the state is dead-reckoned from the commands alone.
    """

    def __init__(
        self, params: EstimationParams, start: Pose, eta_value: float = 1.0, model: InternalModel | None = None
    ) -> None:
        """Start at the sensed joints `start`; eta is fixed for the plan (read once, line 1199).

        `model` turns the efference copy into the motion predicted (velocity drive); without it
        the prediction is the copy itself (position servos reach their targets).
        """
        self.params = params
        self.model = model
        self.eta = float(eta_value) if params.kind == "memory" else 1.0
        self.x = np.asarray(start, dtype=float).reshape(3, 1)
        self.kf: Any = None
        if params.kind != "none":
            self.kf = kalman_filter_class()(dim_x=3, dim_z=3, dim_u=3)
            self.kf.x = self.x
            self.kf.F = np.eye(3)  # A
            self.kf.B = np.eye(3)  # B
            self.kf.H = np.eye(3)  # C
            self.kf.P = np.eye(3) * params.initial_uncertainty**2
            self.kf.Q = np.eye(3) * params.model_noise**2
            self.kf.R = np.eye(3) * params.sensor_noise**2
        self.fifo = np.zeros(3)  # the efference copy waiting one step
        self.predicted = self.state

    @property
    def state(self) -> Pose:
        """The current estimate of joints 1-3."""
        x = (self.x if self.kf is None else self.kf.x).ravel()
        return (float(x[0]), float(x[1]), float(x[2]))

    @property
    def gain(self) -> tuple[float, float, float]:
        """The Kalman gain's diagonal at the last correction (Eq. 14); zeros without a filter."""
        if self.kf is None or self.kf.K.shape != (3, 3):
            return (0.0, 0.0, 0.0)
        k = np.diag(self.kf.K)
        return (float(k[0]), float(k[1]), float(k[2]))

    def step(self, sensed: Pose | None, loaded: bool = False) -> Pose:
        """Predict from the delayed efference copy through the internal model, correct from `sensed`."""
        u = self.fifo if self.model is None else self.model.motion(self.fifo, self.state, loaded)
        if self.kf is None:
            self.x = self.x + u.reshape(3, 1)  # dead reckoning: the commands alone
            self.predicted = self.state
            return self.state
        self.kf.predict(u=u.reshape(3, 1))  # Eq. 12-13
        self.predicted = self.state
        if sensed is not None:
            prior = self.kf.x.copy()
            self.kf.update(np.asarray(sensed, dtype=float).reshape(3, 1))  # Eq. 14, 15, 16
            self.kf.x = prior + self.eta * (self.kf.x - prior)  # Eq. 19 in place of Eq. 15
            self.kf.x_post = self.kf.x.copy()
        return self.state

    def commanded(self, motion: Pose | np.ndarray) -> None:
        """The efference copy of this step's commanded joint motion (rad), used at the next step."""
        self.fifo = np.asarray(motion, dtype=float).reshape(3)
