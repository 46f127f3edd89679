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
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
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


def load_motion(arm: Arm, pose: Pose, mass: float, gains: tuple[float, float, float], dt: float) -> np.ndarray:
    """The joint motion (rad) a held mass adds in one step of velocity drive: dt m g r_i / kv_i.

    r_1 is Eq. 2's Distance (joint1 to joint3, the grip centre straight below joint3), r_2 the
    part of it beyond joint2, r_3 = 0 (the hand vertical).
    """
    a1, _, a3 = pose
    r1 = arm.distance(a1, a3)
    r2 = arm.arm2 * math.sin(a3)
    torques = mass * GRAVITY * np.array([r1, r2, 0.0])
    return dt * torques / np.asarray(gains, dtype=float)


def kalman_filter_class() -> Any:
    """filterpy's KalmanFilter, imported on first use (see the module docstring)."""
    return importlib.import_module("filterpy.kalman").KalmanFilter


class Estimator:
    """One plan's estimate of the joints: filterpy's Kalman filter with eta on the correction.

    With ``kind = "none"`` there is no filter: the state is dead-reckoned from the commands alone.
    """

    def __init__(self, params: EstimationParams, start: Pose, eta_value: float = 1.0) -> None:
        """Start at the sensed joints `start`; eta is fixed for the plan (read once, line 1199)."""
        self.params = params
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

    def step(self, sensed: Pose | None, load: np.ndarray | None = None) -> Pose:
        """Predict from the delayed efference copy (plus the believed load), correct from `sensed`."""
        u = self.fifo + (0.0 if load is None else load)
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
