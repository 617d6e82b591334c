"""The model parameters' regressors along a desired path: the voltage per unit of each
parameter on [rotation motor, arm motor], and how the payload moves the desired motor path
(the gear train's windup); the paper's control law at one instant (rtcli.core.control.seraji
says what each regressor is)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtcli.core.arrays import Array, Vector
from rtcli.core.control.parameters import (
    FEEDBACK_GAINS,
    GAIN_ACTUATOR,
    GAIN_SIGNAL,
    MODEL_COUNT,
    MODEL_PARAMETERS,
    PARAMETER_NAMES,
    PAYLOAD,
)
from rtcli.core.paths.trajectory import zero_order_hold_average

# --------------------------------------------------------------------------- regressors


@dataclass(frozen=True)
class PathConstants:
    """What the regressors need from the control model: gear ratio i^R, spindle ratio i^T
    (rad/m), R/Kt of [rotation motor, arm motor] (V/(N m)), the payload's radius offset l
    (m: the payload sits at x + l), the motor-side windup per unit table torque 1/|K_φφm|
    (rad/(N m)), and the speeds of [φm, x] over which F's direction of motion is smoothed
    (m/s, rad/s)."""

    gear_ratio: float
    spindle_ratio: float
    volts_per_torque: Vector
    tip_offset: float
    motor_windup: float
    friction_speed: Vector


@dataclass(frozen=True)
class PathRegressors:
    """The model parameters' regressors along a desired path of N samples.

    voltage (N, M, 2), M = `MODEL_COUNT`: V per unit parameter on [rotation motor, arm motor]
    at t_k, the signals the adaptation law multiplies R with (`held` the part the
    zero-order hold applies); windup, windup_rate, windup_acceleration (N, W): how each of
    the `PATH_PARAMETERS` moves the desired motor angle φm_d and its rates, the gear
    train's windup (only the payload does: rad per kg; no other parameter moves it).
    """

    voltage: Array
    windup: Array
    windup_rate: Array
    windup_acceleration: Array

    def held(self) -> Array:
        """(N, M, 2) the voltage regressors averaged over [t_k, t_k+1) like the stored
        voltages (computed when asked: a long path's would be as large as `voltage`)."""
        return zero_order_hold_average(self.voltage)

    def held_at(self, k: int) -> Array:
        """(M, 2) row k of `held()`, the same numbers."""
        v = self.voltage
        row = v[k] if k == v.shape[0] - 1 else 0.5 * (v[k] + v[k + 1])
        return np.asarray(row, dtype=np.float64)


def direction_of_motion(dq_d: Array, friction_speed: Vector | None) -> Array:
    """σ (N, 2) = tanh(q̇_d / v) of [φm, x] (an exact sign when `friction_speed` is None)."""
    moving = dq_d[:, [0, 2]]
    if friction_speed is None:
        return np.asarray(np.sign(moving), dtype=np.float64)
    return np.asarray(np.tanh(moving / friction_speed), dtype=np.float64)


def paper_regressors(q_d: Array, dq_d: Array, ddq_d: Array, friction_speed: Vector | None) -> Array:
    """(N, M, 2) the voltage regressors of eq. 13's eleven model parameters (the payload's
    and the table friction's columns left 0), from the desired path q_d, dq_d, ddq_d
    (N, 3) of [φm, φ, x]."""
    phi = np.zeros((q_d.shape[0], MODEL_COUNT, 2))
    sigma = direction_of_motion(dq_d, friction_speed)
    columns = {
        "a_r": (0, ddq_d[:, 0]), "b1_r": (0, dq_d[:, 0]), "b2_r": (0, dq_d[:, 1]),
        "c1_r": (0, q_d[:, 0]), "c2_r": (0, q_d[:, 1]), "f_r": (0, sigma[:, 0]),
        "a_t": (1, ddq_d[:, 2]), "b1_t": (1, dq_d[:, 2]), "b2_t": (1, dq_d[:, 1] ** 2),
        "c_t": (1, q_d[:, 2]), "f_t": (1, sigma[:, 1]),
    }  # fmt: skip
    for name, (actuator, values) in columns.items():
        phi[:, PARAMETER_NAMES.index(name), actuator] = values
    return phi


def path_regressors(
    q_d: Array, dq_d: Array, ddq_d: Array, t: Array, theta: Vector, constants: PathConstants
) -> PathRegressors:
    """The regressors of every model parameter along the desired path q_d, dq_d, ddq_d
    (N, 3) of [φm, φ, x] at times t (N,), for both structures (each adapts its own);
    θ (P,) the parameters the path's table was computed with.

    The payload's: the table torque per kg τ = (x_d + l)² φ̈_d + 2 (x_d + l) ẋ_d φ̇_d (its
    inertia and Coriolis torque, rigid motion) winds the gear train up by the motor-side
    ψ = τ / |K_φφm|, which the desired motor path must add; it costs the rotation motor
    the windup's spring force (R/Kt) τ / i^R plus what moving the motor by ψ costs (its
    inertia and back-EMF/viscous terms, a_r ψ̈ + b1_r ψ̇: without the back-EMF of the
    windup rate the regressor misses a quarter of the payload's voltage), and the arm
    motor (R/Kt) / i^T · (ẍ_d − (x_d + l) φ̇_d²).
    """
    phi = paper_regressors(q_d, dq_d, ddq_d, constants.friction_speed)
    radius = q_d[:, 2] + constants.tip_offset
    table_torque = radius**2 * ddq_d[:, 1] + 2.0 * radius * dq_d[:, 2] * dq_d[:, 1]
    windup = constants.motor_windup * table_torque[:, None]  # (N, W): the payload's
    windup_rate, windup_acceleration = _derivatives(windup, t)
    k_r, k_t = constants.volts_per_torque
    a_r, b1_r = theta[PARAMETER_NAMES.index("a_r")], theta[PARAMETER_NAMES.index("b1_r")]
    phi[:, PAYLOAD, 0] = (
        k_r * table_torque / constants.gear_ratio
        + a_r * windup_acceleration[:, 0]
        + b1_r * windup_rate[:, 0]
    )
    carriage_force = ddq_d[:, 2] - radius * dq_d[:, 1] ** 2
    phi[:, PAYLOAD, 1] = k_t * carriage_force / constants.spindle_ratio
    return PathRegressors(phi, windup, windup_rate, windup_acceleration)


def _derivatives(y: Array, t: Array) -> tuple[Array, Array]:
    if y.shape[0] < 3:
        return np.zeros_like(y), np.zeros_like(y)
    dy = np.asarray(np.gradient(y, t, axis=0, edge_order=2), dtype=np.float64)
    ddy = np.asarray(np.gradient(dy, t, axis=0, edge_order=2), dtype=np.float64)
    return dy, ddy


def paper_effort(
    theta: Vector, q_d: Vector, dq_d: Vector, ddq_d: Vector, e: Vector, de: Vector
) -> Vector:
    """u (2,) of the paper's law at one instant, A q̈_d + B q̇_d + C q_d + F sign(q̇_d) +
    Kp e + Kd ė, with θ (P,) (the payload unused): the position loops of a moving setpoint
    (`rtcli teach`); each argument a 3-vector of [φm, φ, x]."""
    phi = paper_regressors(q_d[None, :], dq_d[None, :], ddq_d[None, :], None)[0]
    u = phi.T @ theta[MODEL_PARAMETERS]
    return np.asarray(u + feedback_effort(theta[FEEDBACK_GAINS], e, de), dtype=np.float64)


def feedback_effort(gains: Vector, e: Vector, de: Vector) -> Vector:
    """u_PD (2,) = Kp e + Kd ė with eq. 15's structure; gains (6,) in `FEEDBACK_GAINS` order."""
    signals = np.concatenate([e, de])
    u = np.zeros(2)
    np.add.at(u, GAIN_ACTUATOR, gains * signals[GAIN_SIGNAL])
    return u
