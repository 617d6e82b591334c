"""The 7 ms controller board against the continuous plant: replay, adaptive or not.

Every sample k (t_k = k Ts) the controller reads the encoders (quantized) and tachos
(noisy), forms e = q_d − q, ė = q̇_d − q̇ for q = [φm, φ, x], computes

    u = u_stored + (θ − θ_stored)·regressor  +  Kp e + Kd ė     (rtcli.core.seraji)

clips it to the amplifier limits and holds it until t_{k+1} (zero-order hold) while the
plant is integrated across the sample (`rtcli.core.plant.etd2_step`). The adaptive
loop accumulates the integral laws every sample and changes the parameters every N
samples. A state beyond a physical bound or a non-finite number stops the run at once.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rtcli.core.chain import Vector
from rtcli.core.computed_torque import zero_order_hold_average
from rtcli.core.plant import Plant
from rtcli.core.seraji import (
    ERROR_SIGNALS,
    FEEDBACK_GAINS,
    MODEL_PARAMETERS,
    AdaptationLaw,
    clamp_feedback_gains,
    control_effort,
    signal_vector,
)

Array = NDArray[np.float64]
AXES: tuple[str, str, str] = ("rotation_motor", "turntable", "arm")


@dataclass(frozen=True)
class Sensors:
    """Encoder resolutions of [φm, φ, x] (rad, rad, m; 0: exact) and the tacho noise of
    [rotation motor, arm motor] (rad/s RMS; 0: none). The controller reads the rotation
    motor's tacho; the turntable's and the arm's rates come from their encoders."""

    resolution: Vector
    tacho_noise: Vector

    def quantize(self, y: Vector) -> Vector:
        """Encoder readings of exact positions y (3,)."""
        exact = self.resolution <= 0.0
        step = np.where(exact, 1.0, self.resolution)
        return np.asarray(np.where(exact, y, np.round(y / step) * step), dtype=np.float64)


@dataclass(frozen=True)
class Schedule:
    """What the controller replays, at the sample times t (N,): desired states (N, 3) of
    [φm, φ, x], the stored voltages (N, 2) and the parameters θ_stored (17,) they were
    computed with."""

    t: Array
    q_d: Array
    dq_d: Array
    ddq_d: Array
    u_stored: Array
    parameters: Array

    def head(self, samples: int) -> Schedule:
        """The first `samples` of the schedule (a shorter path, for studies)."""
        cut = slice(0, samples)
        return Schedule(
            self.t[cut],
            self.q_d[cut],
            self.dq_d[cut],
            self.ddq_d[cut],
            self.u_stored[cut],
            self.parameters,
        )


@dataclass(frozen=True)
class Bounds:
    """Physical bounds; leaving them means the run diverged."""

    x_min: float
    x_max: float
    max_error: Vector  # (3,) |e| beyond which the loop is lost, rad, rad, m


@dataclass(frozen=True)
class Divergence:
    """Where and why a run stopped: time (s), axis name, explanation."""

    time: float
    axis: str
    reason: str


@dataclass(frozen=True)
class RunResult:
    """Per sample k < `samples` (the run may have stopped early):

    q_true, q_measured, dq_measured, e, de: (K, 3) of [φm, φ, x];
    u_feedforward, u_feedback, u_command, u_applied: (K, 2) V; saturated: (K, 2) bool;
    update_times (U,) s and parameter_history (U, 17): the parameter sets and when each took
    effect (the initial set at 0 first; an update computed at sample k acts from k + 1);
    final_parameters (17,); stored_voltage (N, 2): the stored table plus the model part of
    the final parameters along the whole path, the table the next replay starts from.
    """

    t: Array
    q_true: Array
    q_measured: Array
    dq_measured: Array
    e: Array
    de: Array
    u_feedforward: Array
    u_feedback: Array
    u_command: Array
    u_applied: Array
    saturated: NDArray[np.bool_]
    update_times: Array
    parameter_history: Array
    final_parameters: Array
    stored_voltage: Array
    divergence: Divergence | None

    @property
    def samples(self) -> int:
        """Samples actually run."""
        return int(self.t.shape[0])


def desired_signals(schedule: Schedule, friction_speed: Vector | None) -> Array:
    """(N, 18) signals of the desired path at the sample times, errors zero."""
    zeros = np.zeros(3)
    return np.array(
        [
            signal_vector(
                schedule.q_d[k], schedule.dq_d[k], schedule.ddq_d[k], zeros, zeros, friction_speed
            )
            for k in range(schedule.t.shape[0])
        ]
    )


def path_signals(schedule: Schedule, friction_speed: Vector | None) -> Array:
    """(N, 18) signals of the desired path (errors zero), held like the stored voltages:
    the mean over each sample [t_k, t_k+1), so that Δθ · signal adds to u_stored in phase."""
    return zero_order_hold_average(desired_signals(schedule, friction_speed))


def regressor_voltage(
    schedule: Schedule, delta_model: Vector, friction_speed: Vector | None
) -> Array:
    """(N, 2): the voltage that a change of the 11 model parameters adds along the path."""
    delta = np.zeros(17)
    delta[MODEL_PARAMETERS] = delta_model
    held = path_signals(schedule, friction_speed)
    return np.array([control_effort(delta, held[k]) for k in range(held.shape[0])])


Step = Callable[[Vector, Vector], Vector]
"""Advance the plant's state one sample with the voltages held: (z, u) → z⁺."""


def run(
    plant: Plant,
    step: Step,
    schedule: Schedule,
    initial_state: Vector,
    sensors: Sensors,
    bounds: Bounds,
    law: AdaptationLaw | None,
    rng: np.random.Generator,
    feedforward: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> RunResult:
    """Replay `schedule` on `plant` from `initial_state`; adaptive when `law` is given.

    `step` integrates the plant across one sample of the schedule (`etd2_step` with its
    tables, or `reference_step`).
    """
    n = plant.n
    N = schedule.t.shape[0]
    measured = plant.measured
    limit = plant.motors.voltage_limit
    ts = float(schedule.t[1] - schedule.t[0]) if N > 1 else 1.0

    friction_speed = law.friction_speed if law is not None else None
    instant = desired_signals(schedule, friction_speed)
    held = zero_order_hold_average(instant)
    # Without the stored voltages the model part never reaches the motors: adapting the
    # model parameters then learns nothing true, so only the feedback gains adapt.
    adapting = np.ones(17)
    if not feedforward:
        adapting[MODEL_PARAMETERS] = 0.0
    theta_stored = schedule.parameters.copy()
    theta = theta_stored.copy()
    integral = theta.copy()
    model_delta, gains = _split(theta, theta_stored)

    out = {k: np.zeros((N, 3)) for k in ("q_true", "q_measured", "dq_measured", "e", "de")}
    volts = {k: np.zeros((N, 2)) for k in ("ff", "fb", "cmd", "applied")}
    saturated = np.zeros((N, 2), dtype=bool)
    update_times = [0.0]
    history = [theta.copy()]
    divergence: Divergence | None = None

    z = initial_state.copy()
    previous_e = np.zeros(3)
    tacho_noise = sensors.tacho_noise[0] * rng.standard_normal(N)
    k_done = N
    for k in range(N):
        q_now = z[list(measured)]
        y = sensors.quantize(q_now)
        e = schedule.q_d[k] - y
        # Error rates: the rotation motor's from its tacho. The turntable has no tacho, and
        # the arm motor's tacho sees the motor, not the carriage (the ball screw's
        # compliance lies between): their rates are the backward differences of their
        # encoder errors. Differencing the encoder alone would lag q̇_d by half a sample,
        # a bias ∝ q̈_d that the adaptation would integrate.
        motor_speed = float(plant.model.input_matrix[:, 0] @ z[n : 2 * n])
        motor_speed += float(tacho_noise[k])
        de = (e - previous_e) / ts if k > 0 else np.zeros(3)
        de[0] = schedule.dq_d[k][0] - motor_speed
        dy = schedule.dq_d[k] - de
        previous_e = e

        why = _diverged(z, q_now, e, bounds)
        if why is not None:
            divergence = Divergence(float(schedule.t[k]), *why)
            k_done = k
            break

        signals = instant[k].copy()
        signals[ERROR_SIGNALS] = np.concatenate([e, de])
        u_ff = (
            schedule.u_stored[k] + control_effort(model_delta, held[k])
            if feedforward
            else np.zeros(2)
        )
        u_fb = control_effort(gains, signals)
        u_cmd = u_ff + u_fb
        if not np.all(np.isfinite(u_cmd)):
            motor = "rotation_motor" if not math.isfinite(float(u_cmd[0])) else "arm"
            divergence = Divergence(float(schedule.t[k]), motor, "the voltage is not finite")
            k_done = k
            break
        u = np.clip(u_cmd, -limit, limit)

        out["q_true"][k], out["q_measured"][k], out["dq_measured"][k] = q_now, y, dy
        out["e"][k], out["de"][k] = e, de
        volts["ff"][k], volts["fb"][k], volts["cmd"][k], volts["applied"][k] = u_ff, u_fb, u_cmd, u
        saturated[k] = u != u_cmd

        if law is not None:
            w = adapting * law.gains * law.integrand(e, de, signals)
            integral += ts * (w - law.leakage * (integral - theta_stored))
            integral = clamp_feedback_gains(integral)
            if (k + 1) % law.update_every == 0:
                theta = clamp_feedback_gains(integral + law.proportional_ratio * w)
                model_delta, gains = _split(theta, theta_stored)
                update_times.append(float(schedule.t[k]) + ts)
                history.append(theta.copy())

        z = step(z, u)
        if progress is not None and (k % 64 == 0 or k == N - 1):
            progress(k + 1, N)

    final = theta.copy()
    delta_model = (final - theta_stored)[MODEL_PARAMETERS]
    stored = schedule.u_stored + regressor_voltage(schedule, delta_model, friction_speed)
    sl = slice(0, k_done)
    return RunResult(
        t=schedule.t[sl].copy(),
        q_true=out["q_true"][sl],
        q_measured=out["q_measured"][sl],
        dq_measured=out["dq_measured"][sl],
        e=out["e"][sl],
        de=out["de"][sl],
        u_feedforward=volts["ff"][sl],
        u_feedback=volts["fb"][sl],
        u_command=volts["cmd"][sl],
        u_applied=volts["applied"][sl],
        saturated=saturated[sl],
        update_times=np.array(update_times),
        parameter_history=np.array(history),
        final_parameters=final,
        stored_voltage=stored,
        divergence=divergence,
    )


def _split(theta: Vector, theta_stored: Vector) -> tuple[Vector, Vector]:
    """θ as (the change of the 11 model parameters since the stored table, with zero gains;
    the 6 feedback gains, with zero model parameters), each (17,) for `control_effort`."""
    model_delta = np.zeros(17)
    model_delta[MODEL_PARAMETERS] = (theta - theta_stored)[MODEL_PARAMETERS]
    gains = np.zeros(17)
    gains[FEEDBACK_GAINS] = theta[FEEDBACK_GAINS]
    return model_delta, gains


def _diverged(z: Vector, q_now: Vector, e: Vector, bounds: Bounds) -> tuple[str, str] | None:
    """(axis, reason) when the state left its bounds, else None."""
    if not math.isfinite(float(z.sum())):
        bad = [AXES[i] for i in range(3) if not math.isfinite(float(q_now[i]))]
        return (bad[0] if bad else "rotation_motor", "the state is no longer a finite number")
    x = float(q_now[2])
    if not bounds.x_min <= x <= bounds.x_max:
        return ("arm", out_of_stroke(x, bounds))
    for i in (1, 2, 0):
        if abs(float(e[i])) > float(bounds.max_error[i]):
            return (AXES[i], error_beyond(i, float(e[i]), bounds))
    return None


def out_of_stroke(x: float, bounds: Bounds) -> str:
    """Why a run stopped when the carriage left the stroke (x in m)."""
    return f"arm at {x:+.3f} m, outside [{bounds.x_min:+.3f}, {bounds.x_max:+.3f}] m"


def error_beyond(axis: int, error: float, bounds: Bounds) -> str:
    """Why a run stopped when the tracking error of axis (index of AXES) left its bound."""
    unit = "m" if axis == 2 else "rad"
    limit = float(bounds.max_error[axis])
    return f"tracking error {error:+.3g} {unit} beyond {limit:g} {unit}"
