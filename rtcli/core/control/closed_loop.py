"""The 7 ms controller board against the continuous plant: replay, adaptive or not.

Every sample k (t_k = k Ts) the controller reads the encoders (quantized) and tachos
(noisy), forms e = q_d − q, ė = q̇_d − q̇ for q = [φm, φ, x], computes

    u = u_stored + Σ_p Δθ_p φ_p(t_k)  +  Kp e + Kd ė        (rtcli.core.control.seraji)

clips it to the amplifier limits and holds it until t_{k+1} (zero-order hold) while the
plant is integrated across the sample (`rtcli.core.mechanics.plant.etd2_step`). The adaptive
loop accumulates the integral laws every sample and changes the parameters every N
samples; a parameter that moves the desired motor path (the payload's windup) moves it
from then on. A state beyond a physical bound, a non-finite number, or runaway
adaptation (a model voltage beyond twice the amplifier's limit, or a parameter leaving
its physical bounds when the law does not project) stops the run at once.

This is the readable reference; `rtcli.core.control.compiled_loop` runs the same numbers
compiled, and `tests/core/control/test_compiled_loop.py` holds the two together.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Array, Vector
from rtcli.core.control.seraji import (
    ACTUATOR_OF,
    FEEDBACK_GAINS,
    MODEL_COUNT,
    MODEL_PARAMETERS,
    PARAMETER_COUNT,
    PARAMETER_NAMES,
    PARAMETER_UNITS,
    PAYLOAD,
    AdaptationLaw,
    PathRegressors,
    feedback_effort,
)
from rtcli.core.mechanics.plant import Plant
from rtcli.core.paths.trajectory import zero_order_hold_average

AXES: tuple[str, str, str] = ("rotation_motor", "turntable", "arm")
RUNAWAY_FACTOR = 2.0
"""A model voltage (stored table plus the adapted part) beyond this × the amplifier's
limit is runaway adaptation: no motor could follow it."""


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


@dataclass(frozen=True, eq=False)
class Schedule:
    """What the controller replays, at the sample times t (N,): desired states (N, 3) of
    [φm, φ, x], the stored voltages (N, 2), the parameters θ_stored (P,) they were
    computed with, and the relative error of the control model they came from
    (`--model-error`: the windup the controller expects is the model's). Compared and
    hashed by identity (its regressors are cached per schedule); never change its arrays
    in place."""

    t: Array
    q_d: Array
    dq_d: Array
    ddq_d: Array
    u_stored: Array
    parameters: Array
    model_error: float = 0.0

    def head(self, samples: int) -> Schedule:
        """The first `samples` of the schedule (a shorter path, for studies)."""
        cut = slice(0, samples)
        return replace(
            self,
            t=self.t[cut],
            q_d=self.q_d[cut],
            dq_d=self.dq_d[cut],
            ddq_d=self.ddq_d[cut],
            u_stored=self.u_stored[cut],
        )

    def adapted(self, regressors: PathRegressors | None, theta: Vector) -> Schedule:
        """The table the next replay starts from: the model part of θ (P,) folded into the
        stored voltages and the desired motor path, θ its parameters (`regressors` may be
        None if the model part is θ_stored's)."""
        delta = (theta - self.parameters)[MODEL_PARAMETERS]
        if not delta.any():
            return replace(self, parameters=theta)
        if regressors is None:
            raise ValueError("the model parameters changed: their regressors are needed")
        q_d, dq_d, ddq_d = self.q_d.copy(), self.dq_d.copy(), self.ddq_d.copy()
        q_d[:, 0] += regressors.windup * delta[PAYLOAD]
        dq_d[:, 0] += regressors.windup_rate * delta[PAYLOAD]
        ddq_d[:, 0] += regressors.windup_acceleration * delta[PAYLOAD]
        moved = np.flatnonzero(delta)  # the held regressors of these only: (N, moved, 2)
        held = zero_order_hold_average(regressors.voltage[:, moved])
        u = self.u_stored + np.einsum("kpa,p->ka", held, delta[moved])
        return replace(self, q_d=q_d, dq_d=dq_d, ddq_d=ddq_d, u_stored=u, parameters=theta)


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

    q_true, q_measured, dq_measured, e, de: (K, 3) of [φm, φ, x] (e against the desired
    path as the controller held it, the motor path moved by the adaptation included);
    u_feedforward, u_feedback, u_command, u_applied: (K, 2) V; saturated: (K, 2) bool;
    update_times (U,) s and parameter_history (U, P): the parameter sets and when each
    took effect (the initial set at 0 first; an update computed at sample k acts from
    k + 1; the run's last block ends a sample early, so that every set acts within the
    run); final_parameters (P,) the last set; schedule and regressors: what was replayed
    (no regressors for a run that adapts nothing);
    next_schedule: the table the next replay starts from (the stored voltages and the
    desired motor path with the model part of the final parameters folded in,
    `Schedule.adapted`).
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
    schedule: Schedule
    regressors: PathRegressors | None
    divergence: Divergence | None

    @cached_property
    def next_schedule(self) -> Schedule:
        """The table the next replay starts from (computed when first asked for)."""
        return self.schedule.adapted(self.regressors, self.final_parameters)

    @property
    def samples(self) -> int:
        """Samples actually run."""
        return int(self.t.shape[0])

    @property
    def stored_voltage(self) -> Array:
        """(N, 2) V: the stored table the next replay starts from."""
        return self.next_schedule.u_stored


Step = Callable[[Vector, Vector], Vector]
"""Advance the plant's state one sample with the voltages held: (z, u) → z⁺."""


def leakage_rates(law: AdaptationLaw) -> Vector:
    """σ (P,): the law's leakage of each parameter, 1/s."""
    rates = np.full(PARAMETER_COUNT, law.leakage)
    rates[FEEDBACK_GAINS] = law.gain_leakage
    return rates


def is_update(k: int, samples: int, every: int) -> bool:
    """Whether the parameters change after sample k: every N samples, the last block cut
    short at the last sample but one, so that every set acts within the run."""
    return k < samples - 1 and ((k + 1) % every == 0 or k == samples - 2)


def run(
    plant: Plant,
    step: Step,
    schedule: Schedule,
    regressors: PathRegressors | None,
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
    tables, or `reference_step`); `regressors` are the model parameters' along the path
    (None without `law`: then no model parameter moves).
    """
    n = plant.n
    N = schedule.t.shape[0]
    measured = list(plant.measured)
    limit = plant.motors.voltage_limit
    ts = float(schedule.t[1] - schedule.t[0]) if N > 1 else 1.0
    motor_column = plant.model.input_matrix[:, 0]
    sigma = leakage_rates(law) if law is not None else np.zeros(PARAMETER_COUNT)
    theta_stored = schedule.parameters.copy()
    theta = theta_stored.copy()
    integral = theta.copy()
    delta = np.zeros(MODEL_COUNT)

    out = {k: np.zeros((N, 3)) for k in ("q_true", "q_measured", "dq_measured", "e", "de")}
    volts = {k: np.zeros((N, 2)) for k in ("ff", "fb", "cmd", "applied")}
    update_times = [0.0]
    history = [theta.copy()]
    divergence: Divergence | None = None

    z = initial_state.copy()
    previous_e = np.zeros(3)
    tacho_noise = sensors.tacho_noise[0] * rng.standard_normal(N)
    k_done = N
    for k in range(N):
        q_now = z[measured]
        y = sensors.quantize(q_now)
        q_d = schedule.q_d[k].copy()
        motor_rate = schedule.dq_d[k, 0]
        if regressors is not None:
            q_d[0] += float(regressors.windup[k] * delta[PAYLOAD])
            motor_rate += float(regressors.windup_rate[k] * delta[PAYLOAD])
        e = q_d - y
        # Error rates: the rotation motor's from its tacho. The turntable has no tacho, and
        # the arm motor's tacho sees the motor, not the carriage (the ball screw's
        # compliance lies between): their rates are the backward differences of their
        # encoder errors. Differencing the encoder alone would lag q̇_d by half a sample,
        # a bias ∝ q̈_d that the adaptation would integrate.
        motor_speed = float(motor_column @ z[n : 2 * n]) + float(tacho_noise[k])
        de = (e - previous_e) / ts if k > 0 else np.zeros(3)
        de[0] = motor_rate - motor_speed
        previous_e = e

        why = _diverged(z, q_now, e, bounds)
        if why is not None:
            divergence = Divergence(float(schedule.t[k]), *why)
            k_done = k
            break

        u_ff = schedule.u_stored[k].copy() if feedforward else np.zeros(2)
        if feedforward and regressors is not None:
            u_ff += regressors.held_at(k).T @ delta
        u_fb = feedback_effort(theta[FEEDBACK_GAINS], e, de)
        u_cmd = u_ff + u_fb
        why = _voltage_problem(u_ff, u_cmd, limit)
        if why is not None:
            divergence = Divergence(float(schedule.t[k]), *why)
            k_done = k
            break
        u = np.clip(u_cmd, -limit, limit)

        out["q_true"][k], out["q_measured"][k] = q_now, y
        out["dq_measured"][k] = np.array([motor_rate, *schedule.dq_d[k, 1:]]) - de
        out["e"][k], out["de"][k] = e, de
        volts["ff"][k], volts["fb"][k], volts["cmd"][k], volts["applied"][k] = u_ff, u_fb, u_cmd, u

        if law is not None and k < N - 1:  # the last sample's lesson would act on no sample
            assert regressors is not None
            r_u = law.error_signal(e, de)
            w = law.integrand(r_u, regressors.voltage[k], float(regressors.windup[k]), e, de)
            integral = law.project(integral + ts * (w - sigma * (integral - theta_stored)))
            if is_update(k, N, law.update_every):
                theta = law.project(integral + law.proportional_ratio * w)
                why = _parameter_problem(theta, law)
                if why is not None:
                    divergence = Divergence(float(schedule.t[k + 1]), *why)
                    k_done = k + 1
                    break
                delta = (theta - theta_stored)[MODEL_PARAMETERS]
                update_times.append(float(schedule.t[k + 1]))
                history.append(theta.copy())

        z = step(z, u)
        if progress is not None and (k % 64 == 0 or k == N - 1):
            progress(k + 1, N)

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
        saturated=volts["applied"][sl] != volts["cmd"][sl],
        update_times=np.array(update_times),
        parameter_history=np.array(history),
        final_parameters=theta.copy(),
        schedule=schedule,
        regressors=regressors,
        divergence=divergence,
    )


def _voltage_problem(u_ff: Vector, u_cmd: Vector, limit: Vector) -> tuple[str, str] | None:
    """(motor, reason) when the commanded voltage is not finite or the model voltage runs
    away, else None."""
    for a, motor in enumerate(("rotation_motor", "arm")):
        if not math.isfinite(float(u_cmd[a])):
            return (motor, "the voltage is not finite")
        if abs(float(u_ff[a])) > RUNAWAY_FACTOR * float(limit[a]):
            return (motor, runaway_voltage(a, float(u_ff[a]), float(limit[a])))
    return None


def runaway_voltage(actuator: int, value: float, limit: float) -> str:
    """Why a run stopped when the adapted model voltage of a motor ran away."""
    motor = ("rotation motor", "arm motor")[actuator]
    return (
        f"runaway adaptation: the {motor}'s model voltage reached {value:+.1f} V, beyond "
        f"{RUNAWAY_FACTOR:g} × its ±{limit:g} V amplifier limit"
    )


def _parameter_problem(theta: Vector, law: AdaptationLaw) -> tuple[str, str] | None:
    """(axis, reason) when a parameter left its physical bounds (a law that projects
    never lets one), else None."""
    outside = ~((theta >= law.lower) & (theta <= law.upper))  # NaN is outside too
    if not outside.any():
        return None
    return parameter_beyond(int(np.argmax(outside)), theta, law)


def parameter_beyond(i: int, theta: Vector, law: AdaptationLaw) -> tuple[str, str]:
    """(axis, reason) for parameter i outside [lower, upper]."""
    name = PARAMETER_NAMES[i]
    axis = ("rotation_motor", "arm")[ACTUATOR_OF[i]]
    return (
        axis,
        f"runaway adaptation: {name} reached {theta[i]:.4g} {PARAMETER_UNITS[name]}, outside "
        f"its physical bounds [{law.lower[i]:.4g}, {law.upper[i]:.4g}]",
    )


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
