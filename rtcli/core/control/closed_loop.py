"""The 7 ms controller board against the continuous plant: replay, adaptive or not.

Every sample k (t_k = k Ts) the controller reads the encoders (quantized) and the tacho
(noisy) (`rtcli.core.control.sensors`), forms e = q_d − q, ė = q̇_d − q̇ for
q = [φm, φ, x], computes

    u = u_stored + Σ_p Δθ_p φ_p(t_k)  +  Kp e + Kd ė        (rtcli.core.control.seraji)

clips it to the amplifier limits, and the amplifier holds it from t_k + τ, τ the board's
computation delay (`rtcli.core.control.sample_hold`), while the plant is integrated
across the sample. The adaptive loop accumulates the integral laws every sample and
changes the parameters every N samples; a parameter that moves the desired motor path
(the payload's windup) moves it from then on. A state beyond a physical bound, a
non-finite number, or runaway adaptation (a model voltage beyond twice the amplifier's
limit, or an adapted parameter leaving its physical bounds when the law does not project)
stops the run at once.

This is the readable loop; `rtcli.core.control.compiled_loop` runs `_loop.c`. Both
perform the same operations in the same order (`_loop.c`'s header says how), so that they
give the same numbers to the bit: every sum here runs from its first term to its last
(`ordered_dot`, never a BLAS product), and the scalar parts are Python floats, which are
IEEE doubles as C's are. `tests/core/control/test_twin_loops.py` holds them to that.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.control.loop_inputs import LoopInputs
from rtcli.core.control.parameters import (
    GAIN_ACTUATOR,
    GAIN_SIGNAL,
    MODEL_COUNT,
    PATH_COLUMN_OF,
    PATH_PARAMETERS,
)
from rtcli.core.control.run_result import RUNAWAY_FACTOR, RunResult, Stop, StopCode, divergence_of
from rtcli.core.control.sample_hold import Hold, SampleStep, lookahead
from rtcli.core.control.sensors import read_sensors
from rtcli.core.control.seraji import AdaptationLaw

Progress = Callable[[int, int], None]
"""Called with (samples done, samples in all) as a replay goes."""
ERROR_ORDER = (1, 2, 0)
"""The order in which the error bounds are checked: turntable, arm, rotation motor."""


def is_update(k: int, samples: int, every: int) -> bool:
    """Whether the parameters change after sample k: every N samples, the last block cut
    short at the last sample but one, so that every set acts within the run."""
    return k < samples - 1 and ((k + 1) % every == 0 or k == samples - 2)


def _dot(a: list[float], b: list[float]) -> float:
    """`_loop.c`'s dot: Σ a[c] b[c] from the first term."""
    acc = a[0] * b[0]
    for c in range(1, len(a)):
        acc += a[c] * b[c]
    return acc


def _greater(a: float, b: float) -> float:
    """`_loop.c`'s greater (Python's max: the first when they compare equal)."""
    return b if b > a else a


def _lesser(a: float, b: float) -> float:
    """`_loop.c`'s lesser (Python's min: the first when they compare equal)."""
    return b if b < a else a


class LawRun:
    """The adaptation law during one run (`_loop.c`'s `adapt`): the integral and the
    parameters θ (P) as Python floats, the model part's change Δθ of the moving ones, the
    parameter history."""

    def __init__(self, inputs: LoopInputs, law: AdaptationLaw) -> None:
        self.law = law
        self.adapted = inputs.adapted.tolist()
        self.moving = inputs.moving.tolist()
        self.path_columns = [int(PATH_COLUMN_OF[p]) for p in self.moving]  # -1: none
        self.gain = np.ascontiguousarray(law.gain[np.ix_(inputs.adapted, inputs.adapted)])
        self.stored = inputs.schedule.parameters.astype(np.float64).tolist()
        self.sigma = inputs.leakage.tolist()
        self.lower, self.upper = law.lower.tolist(), law.upper.tolist()
        self.reference = law.reference.tolist()
        self.dead_zone = law.dead_zone.tolist()
        self.p2, self.p3 = law.p2.tolist(), law.p3.tolist()
        self.actuator_map = law.actuator_map.tolist()
        self.integral = list(self.stored)
        self.theta = list(self.stored)
        self.delta = [0.0] * MODEL_COUNT
        regressors = inputs.regressors
        assert regressors is not None
        self.voltage = regressors.voltage[:, inputs.moving]  # (N, m, 2)
        self.windup = regressors.windup
        self.ts = inputs.sample_time
        self.update_times = [0.0]
        self.history = [list(self.theta)]

    def projected(self, p: int, value: float) -> float:
        """`_loop.c`'s `projected`: inside the bounds when the law projects; a feedback
        gain non-negative in any case."""
        if self.law.projected:
            return _lesser(_greater(value, self.lower[p]), self.upper[p])
        if p >= MODEL_COUNT and value < 0.0:
            return 0.0
        return value

    def step(
        self, k: int, e: list[float], de: list[float], signals: list[float], t_next: float
    ) -> Stop | None:
        """The integral at sample k and, at an update, θ acting from t_next (s); a Stop when
        an adapted parameter leaves its bounds (signals: [e, ė])."""
        law = self.law
        e_dz = []
        for value, zone in zip(e, self.dead_zone, strict=True):
            beyond = abs(value) - zone
            e_dz.append((1.0 if value > 0.0 else -1.0) * beyond if beyond > 0.0 else 0.0)
        r = []
        for p2, p3 in zip(self.p2, self.p3, strict=True):
            terms = [p2[c] * e_dz[c] + p3[c] * de[c] for c in range(3)]
            r.append(terms[0] + terms[1] + terms[2])
        r_u = [_dot(row, r) for row in self.actuator_map]
        w = [0.0] * len(self.stored)
        norm = 1.0
        windup = self.windup[k].tolist()
        for i, (v0, v1) in enumerate(self.voltage[k].tolist()):
            learning = v0
            column = self.path_columns[i]
            if column >= 0:
                learning += law.windup_weight * windup[column]
            p = self.moving[i]
            w[p] = learning * r_u[0] + v1 * r_u[1]
            if law.normalized:
                ref = self.reference[p]
                norm += (learning * learning + v1 * v1) / (ref * ref)
        for p in self.moving:
            w[p] /= norm
        for g, (actuator, index) in enumerate(zip(GAIN_ACTUATOR, GAIN_SIGNAL, strict=True)):
            signal = signals[index]
            w[MODEL_COUNT + g] = r_u[actuator] * signal
            if law.normalized:
                ratio = signal / self.reference[MODEL_COUNT + g]
                w[MODEL_COUNT + g] /= 1.0 + ratio * ratio
        w_adapted = np.array([w[p] for p in self.adapted])
        step_w = np.add.accumulate(self.gain * w_adapted, axis=1)[:, -1].tolist()
        integral, stored, ts = self.integral, self.stored, self.ts
        for i, p in enumerate(self.adapted):
            leak = self.sigma[p] * (integral[p] - stored[p])
            integral[p] = self.projected(p, integral[p] + ts * (step_w[i] - leak))
        samples = self.voltage.shape[0]
        if not is_update(k, samples, law.update_every):
            return None
        for i, p in enumerate(self.adapted):
            value = self.projected(p, integral[p] + law.proportional_ratio * step_w[i])
            if not self.lower[p] <= value <= self.upper[p]:
                return Stop(k + 1, StopCode.PARAMETER_BOUND, p, value)
            self.theta[p] = value
        self.history.append(list(self.theta))
        for p in self.moving:
            self.delta[p] = self.theta[p] - stored[p]
        self.update_times.append(t_next)
        return None


class _Record:
    """The rows a run records, sample by sample (lists: faster than numpy rows)."""

    def __init__(self) -> None:
        self.rows: dict[str, list[list[float]]] = {
            name: [] for name in ("q", "y", "dy", "e", "de", "e_true", "de_true",
                                  "ff", "fb", "cmd", "applied")
        }  # fmt: skip

    def arrays(self, samples: int) -> dict[str, Array]:
        """(samples, 3) or (samples, 2) arrays of the rows."""
        width = {"ff": 2, "fb": 2, "cmd": 2, "applied": 2}
        return {
            name: np.array(rows, dtype=np.float64).reshape(samples, width.get(name, 3))
            for name, rows in self.rows.items()
        }


def run(inputs: LoopInputs, step: SampleStep, progress: Progress | None = None) -> RunResult:
    """Replay `inputs.schedule` on its plant, adaptive when `inputs.law` is given; `step`
    advances the plant across one sample with the delay (`sample_hold.exponential_sample`,
    or `reference_sample`)."""
    plant, schedule, regressors = inputs.plant, inputs.schedule, inputs.regressors
    n, N = plant.n, schedule.samples
    measured = list(plant.measured)
    limits = plant.motors.voltage_limit.tolist()
    resolution = inputs.sensors.resolution.tolist()
    noise = inputs.tacho_noise.tolist()
    ts = inputs.sample_time
    motor_column = plant.model.input_matrix[:, 0].tolist()
    bounds = inputs.bounds
    x_min, x_max, max_error = bounds.x_min, bounds.x_max, bounds.max_error.tolist()
    law = LawRun(inputs, inputs.law) if inputs.law is not None else None
    theta = law.theta if law is not None else schedule.parameters.astype(np.float64).tolist()
    delta = law.delta if law is not None else [0.0] * MODEL_COUNT
    moving = inputs.moving.tolist()
    held = regressors.voltage[:, inputs.moving] if regressors is not None else None
    path_moving = [(int(w), PATH_PARAMETERS[w]) for w in inputs.path_moving]
    windup = regressors.windup if path_moving and regressors is not None else None
    windup_rate = regressors.windup_rate if path_moving and regressors is not None else None
    hold, lead = inputs.hold, inputs.lead
    offsets = inputs.law_offsets
    record = _Record()
    rows = record.rows
    stop = Stop(N)
    z = inputs.initial_state.astype(np.float64).copy()
    previous_e: list[float] | None = None
    previous_u = np.zeros(2)
    for k in range(N):
        q_d, dq_d = schedule.q_d[k].tolist(), schedule.dq_d[k].tolist()
        if windup is not None and windup_rate is not None:
            shift, shift_rate = windup[k].tolist(), windup_rate[k].tolist()
            for column, p in path_moving:
                q_d[0] += shift[column] * delta[p]
                dq_d[0] += shift_rate[column] * delta[p]
        state = z.tolist()
        q_now = [state[i] for i in measured]
        dq_now = [state[n + i] for i in measured]
        motor_speed = _dot(motor_column, state[n : 2 * n]) + noise[k]
        reading = read_sensors(resolution, q_now, q_d, dq_d[0], motor_speed, previous_e, ts)
        e, de = reading.e, reading.de
        previous_e = e

        problem = _state_problem(k, state, q_now, e, x_min, x_max, max_error)
        if problem is not None:
            stop = problem
            break
        u_ff = [0.0, 0.0]
        if inputs.feedforward:
            u_ff = _feedforward(schedule.u_stored, held, k, hold, lead, moving, delta)
        signals = e + de
        u_fb = [0.0, 0.0]
        for g, (actuator, index) in enumerate(zip(GAIN_ACTUATOR, GAIN_SIGNAL, strict=True)):
            u_fb[actuator] += theta[MODEL_COUNT + g] * signals[index]
        u = [0.0, 0.0]
        command = [u_ff[0] + u_fb[0], u_ff[1] + u_fb[1]]
        for a in range(2):
            if not math.isfinite(command[a]):
                stop = Stop(k, StopCode.NON_FINITE_VOLTAGE, a)
                break
            if abs(u_ff[a]) > RUNAWAY_FACTOR * limits[a]:
                stop = Stop(k, StopCode.RUNAWAY_VOLTAGE, a, u_ff[a])
                break
            u[a] = _lesser(_greater(command[a], -limits[a]), limits[a])
        if stop.code != StopCode.NONE:
            break
        rows["q"].append(q_now)
        rows["y"].append(reading.y)
        rows["e"].append(e)
        rows["de"].append(de)
        rows["e_true"].append([d - q for d, q in zip(q_d, q_now, strict=True)])
        rows["de_true"].append([d - q for d, q in zip(dq_d, dq_now, strict=True)])
        rows["dy"].append([d - r for d, r in zip(dq_d, de, strict=True)])
        rows["ff"].append(u_ff)
        rows["fb"].append(u_fb)
        rows["cmd"].append(command)
        rows["applied"].append(u)

        if law is not None and k < N - 1:  # the last sample's lesson would act on no sample
            if offsets is not None:
                e = [a + b for a, b in zip(e, offsets[0][k].tolist(), strict=True)]
                de = [a + b for a, b in zip(de, offsets[1][k].tolist(), strict=True)]
                signals = e + de
            problem = law.step(k, e, de, signals, float(schedule.t[k + 1]))
            if problem is not None:
                stop = problem
                break
        applied = np.array(u)
        z = step(z, previous_u, applied)
        previous_u = applied
        if progress is not None and (k % 64 == 0 or k == N - 1):
            progress(k + 1, N)
    return _result(inputs, stop, record, law)


def _feedforward(
    u_stored: Array, held: Array | None, k: int, hold: Hold, lead: float, moving: list[int],
    delta: list[float],
) -> list[float]:  # fmt: skip
    """The stored voltages (2) the board feeds forward at sample k: its table read τ ahead
    (`lookahead`), with the moving parameters' change Δθ times their regressors."""
    samples = u_stored.shape[0]
    following = min(k + 1, samples - 1)
    stored, stored_next = u_stored[k].tolist(), u_stored[following].tolist()
    rates, rates_next = _held(held, k, samples), _held(held, following, samples)
    u_ff = [0.0, 0.0]
    for a in range(2):
        acc = lookahead(hold, lead, stored[a], stored_next[a])
        for i, p in enumerate(moving):
            acc += lookahead(hold, lead, rates[i][a], rates_next[i][a]) * delta[p]
        u_ff[a] = acc
    return u_ff


def _held(held: Array | None, k: int, samples: int) -> list[list[float]]:
    """(m, 2) the moving parameters' voltage regressors held over [t_k, t_k+1) (the
    zero-order hold's average, as `PathRegressors.held`)."""
    if held is None or held.shape[1] == 0:
        return []
    if k == samples - 1:
        rows: list[list[float]] = held[k].tolist()
        return rows
    return [
        [0.5 * (a0 + b0), 0.5 * (a1 + b1)]
        for (a0, a1), (b0, b1) in zip(held[k].tolist(), held[k + 1].tolist(), strict=True)
    ]


def _state_problem(
    k: int,
    state: list[float],
    q_now: list[float],
    e: list[float],
    x_min: float,
    x_max: float,
    max_error: list[float],
) -> Stop | None:
    """`_loop.c`'s checks of the state: a Stop when it is not finite, the carriage beyond
    the stroke or an error beyond its bound (turntable, arm, rotation motor), else None."""
    total = state[0]
    for value in state[1:]:
        total += value
    if not math.isfinite(total):
        bad = [i for i in range(3) if not math.isfinite(q_now[i])]
        return Stop(k, StopCode.NON_FINITE_STATE, bad[0] if bad else 0)
    x = q_now[2]
    if not x_min <= x <= x_max:
        return Stop(k, StopCode.OUT_OF_STROKE, 2, x)
    for i in ERROR_ORDER:
        if abs(e[i]) > max_error[i]:
            return Stop(k, StopCode.ERROR_BOUND, i, e[i])
    return None


def _result(inputs: LoopInputs, stop: Stop, record: _Record, law: LawRun | None) -> RunResult:
    """The RunResult of the samples before the stop."""
    schedule = inputs.schedule
    done = len(record.rows["q"])
    o = record.arrays(done)
    initial = schedule.parameters.astype(np.float64)
    history = np.array(law.history) if law is not None else initial[None, :].copy()
    return RunResult(
        t=schedule.t[:done].copy(),
        q_true=o["q"],
        q_measured=o["y"],
        dq_measured=o["dy"],
        e=o["e"],
        de=o["de"],
        e_true=o["e_true"],
        de_true=o["de_true"],
        u_feedforward=o["ff"],
        u_feedback=o["fb"],
        u_command=o["cmd"],
        u_applied=o["applied"],
        saturated=o["applied"] != o["cmd"],
        update_times=np.array(law.update_times) if law is not None else np.zeros(1),
        parameter_history=history,
        final_parameters=history[-1].copy(),
        schedule=schedule,
        regressors=inputs.regressors,
        stop=stop,
        divergence=divergence_of(
            stop, schedule.t, inputs.bounds, inputs.plant.motors.voltage_limit, inputs.law
        ),
    )
