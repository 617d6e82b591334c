"""The closed loop of `rtcli.core.closed_loop.run`, compiled with numba.

Same controller, same adaptation law, same ETD2 step as the Python code, written with
explicit loops over arrays so that numba compiles it to machine code: a replay of the
four-wave path then costs milliseconds instead of a quarter of a second. The Python
`closed_loop.run` stays the readable reference; `tests/core/test_compiled_loop.py` holds
the two to the same numbers. Used by `rtcli.core.replay` when numba is installed and the
plant is stepped by the exponential integrator.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np

from rtcli.core.closed_loop import (
    AXES,
    RUNAWAY_FACTOR,
    Bounds,
    Divergence,
    RunResult,
    Schedule,
    Sensors,
    error_beyond,
    leakage_rates,
    out_of_stroke,
    parameter_beyond,
    runaway_voltage,
)
from rtcli.core.plant import GRID_SPACING, Plant, StepTables
from rtcli.core.seraji import GAIN_ACTUATOR, MODEL_COUNT, PAYLOAD, AdaptationLaw, PathRegressors

CHUNK = 256
"""Samples per compiled call; the progress callback runs between calls."""

F = TypeVar("F", bound=Callable[..., Any])

try:
    import numba

    _njit: Any = numba.njit(cache=True, error_model="numpy")
except ImportError:  # the Python loop of closed_loop.run is used instead
    _njit = None


def _jit(function: F) -> F:
    """numba.njit(cache=True) where numba is installed; the function itself elsewhere."""
    return cast(F, _njit(function)) if _njit is not None else function


def available() -> bool:
    """True when numba is installed (the compiled loop is then used)."""
    return _njit is not None


@_jit
def _remainder(
    j: int,
    z: Any,
    n: int,
    xi: int,
    x_grid0: float,
    spacing: float,
    inverse_mass: Any,
    drift: Any,
    stiffness_dx: Any,
    mass_dx: Any,
    directions: Any,
    levels: Any,
    speeds: Any,
    g: Any,
    work: Any,
) -> None:
    """`rtcli.core.plant.remainder` into g (s,), using work (4 n,) as scratch."""
    dx = z[xi] - (x_grid0 + spacing * j)
    spring = work[0:n]
    inertia = work[n : 2 * n]
    nonlinear = work[2 * n : 3 * n]
    for r in range(n):
        a = 0.0
        b = 0.0
        for c in range(n):
            a += stiffness_dx[j, r, c] * z[c]
            b += mass_dx[j, r, c] * z[n + c]
        spring[r] = a
        inertia[r] = b
    qkq = 0.0
    vmv = 0.0
    for r in range(n):
        qkq += z[r] * spring[r]
        vmv += z[n + r] * inertia[r]
    dxdot = z[n + xi]
    for r in range(n):
        nonlinear[r] = -dx * spring[r] - dxdot * inertia[r]
    nonlinear[xi] += 0.5 * (vmv - qkq)
    for f in range(levels.shape[0]):
        v = 0.0
        for c in range(n):
            v += directions[f, c] * z[n + c]
        force = levels[f] * (math.tanh(v / speeds[f]) if speeds[f] > 0.0 else np.sign(v))
        for c in range(n):
            nonlinear[c] -= directions[f, c] * force
    for r in range(g.shape[0]):
        g[r] = 0.0
    s = z.shape[0]
    for r in range(n):
        acc = 0.0
        for c in range(n):
            acc += inverse_mass[j, r, c] * nonlinear[c]
        d = 0.0
        for c in range(s):
            d += drift[j, r, c] * z[c]
        g[n + r] = acc - dx * d


@_jit
def _chunk(
    k0: int,
    k1: int,
    # plant and its tables
    n: int,
    xi: int,
    measured: Any,
    motor_column: Any,
    inductance: Any,
    voltage_limit: Any,
    x_grid0: float,
    spacing: float,
    phi: Any,
    phi1: Any,
    phi2: Any,
    inverse_mass: Any,
    drift: Any,
    stiffness_dx: Any,
    mass_dx: Any,
    directions: Any,
    levels: Any,
    speeds: Any,
    # sensors, schedule, regressors, settings
    resolution: Any,
    tacho_noise: Any,
    q_d: Any,
    dq_d: Any,
    u_stored: Any,
    voltage: Any,
    windup: Any,
    windup_rate: Any,
    windup_moves: bool,
    ts: float,
    t: Any,
    feedforward: bool,
    x_min: float,
    x_max: float,
    max_error: Any,
    runaway: float,
    # adaptation
    adaptive: bool,
    windup_weight: float,
    gain: Any,  # Γ of the adapted parameters only (A, A)
    adapted: Any,
    moving: Any,
    reference: Any,
    normalized: bool,
    lower: Any,
    upper: Any,
    projected: bool,
    dead_zone: Any,
    p2: Any,
    p3: Any,
    actuator_map: Any,
    sigma: Any,
    proportional_ratio: float,
    update_every: int,
    gain_actuator: Any,
    theta_stored: Any,
    # state carried between chunks
    z: Any,
    previous_e: Any,
    theta: Any,
    delta: Any,
    integral: Any,
    history: Any,
    update_times: Any,
    updates: Any,
    # outputs
    out_q_true: Any,
    out_q_meas: Any,
    out_dq_meas: Any,
    out_e: Any,
    out_de: Any,
    out_ff: Any,
    out_fb: Any,
    out_cmd: Any,
    out_applied: Any,
    status: Any,
) -> None:
    """Samples k0..k1-1 of the loop; status = [k_done, code, index, value] on a stop."""
    s = z.shape[0]
    samples = t.shape[0]
    models = voltage.shape[1]
    g0 = np.empty(s)
    g1 = np.empty(s)
    forced = np.empty(s)
    predicted = np.empty(s)
    work = np.empty(4 * n)
    q_now = np.empty(3)
    y = np.empty(3)
    e = np.empty(3)
    de = np.empty(3)
    e_dz = np.empty(3)
    sig = np.empty(6)
    u_ff = np.empty(2)
    u_fb = np.empty(2)
    u = np.empty(2)
    count = theta.shape[0]
    w = np.empty(count)
    step_w = np.zeros(count)
    w_adapted = np.empty(adapted.shape[0])
    r = np.empty(3)
    r_u = np.empty(2)
    for k in range(k0, k1):
        path_offset = 0.0
        rate_offset = 0.0
        if windup_moves:
            path_offset = windup[k] * delta[PAYLOAD]
            rate_offset = windup_rate[k] * delta[PAYLOAD]
        for i in range(3):
            q_now[i] = z[measured[i]]
            y[i] = (
                q_now[i]
                if resolution[i] <= 0.0
                else np.round(q_now[i] / resolution[i]) * resolution[i]
            )
            e[i] = q_d[k, i] - y[i]
        e[0] += path_offset
        motor_speed = tacho_noise[k]
        for c in range(n):
            motor_speed += motor_column[c] * z[n + c]
        for i in range(3):
            de[i] = (e[i] - previous_e[i]) / ts if k > 0 else 0.0
        de[0] = dq_d[k, 0] + rate_offset - motor_speed
        for i in range(3):
            previous_e[i] = e[i]

        # stops: 1 non-finite state, 2 arm out of the stroke, 3 error bound, 4 non-finite
        # voltage, 5 runaway model voltage, 6 a parameter beyond its bounds
        total = 0.0
        for c in range(s):
            total += z[c]
        if not math.isfinite(total):
            status[0], status[1], status[2] = k, 1, 0
            return
        if not (x_min <= q_now[2] <= x_max):
            status[0], status[1], status[2], status[3] = k, 2, 2, q_now[2]
            return
        for i in (1, 2, 0):
            if abs(e[i]) > max_error[i]:
                status[0], status[1], status[2], status[3] = k, 3, i, e[i]
                return

        for i in range(3):
            sig[i] = e[i]
            sig[3 + i] = de[i]
        for a in range(2):
            u_ff[a] = 0.0
            u_fb[a] = 0.0
        if feedforward:
            for a in range(2):
                acc = u_stored[k, a]
                for i in range(moving.shape[0]):
                    p = moving[i]
                    held = (
                        voltage[k, p, a]
                        if k == samples - 1
                        else 0.5 * (voltage[k, p, a] + voltage[k + 1, p, a])
                    )  # the zero-order hold's average, as `PathRegressors.held`
                    acc += held * delta[p]
                u_ff[a] = acc
        for g in range(6):
            u_fb[gain_actuator[g]] += theta[models + g] * sig[g]
        for a in range(2):
            command = u_ff[a] + u_fb[a]
            if not math.isfinite(command):
                status[0], status[1], status[2] = k, 4, a
                return
            if abs(u_ff[a]) > runaway * voltage_limit[a]:
                status[0], status[1], status[2], status[3] = k, 5, a, u_ff[a]
                return
            u[a] = min(max(command, -voltage_limit[a]), voltage_limit[a])
            out_ff[k, a], out_fb[k, a], out_cmd[k, a], out_applied[k, a] = (
                u_ff[a],
                u_fb[a],
                command,
                u[a],
            )
        for i in range(3):
            out_q_true[k, i] = q_now[i]
            out_q_meas[k, i] = y[i]
            out_e[k, i] = e[i]
            out_de[k, i] = de[i]
        out_dq_meas[k, 0] = dq_d[k, 0] + rate_offset - de[0]
        out_dq_meas[k, 1] = dq_d[k, 1] - de[1]
        out_dq_meas[k, 2] = dq_d[k, 2] - de[2]

        if adaptive and k < samples - 1:
            for i in range(3):
                beyond = abs(e[i]) - dead_zone[i]
                e_dz[i] = (1.0 if e[i] > 0.0 else -1.0) * beyond if beyond > 0.0 else 0.0
            for i in range(3):
                acc = 0.0
                for c in range(3):
                    acc += p2[i, c] * e_dz[c] + p3[i, c] * de[c]
                r[i] = acc
            for a in range(2):
                acc = 0.0
                for c in range(3):
                    acc += actuator_map[a, c] * r[c]
                r_u[a] = acc
            norm = 1.0
            for i in range(moving.shape[0]):
                p = moving[i]
                learning = voltage[k, p, 0]
                if p == PAYLOAD:
                    learning += windup_weight * windup[k]
                w[p] = learning * r_u[0] + voltage[k, p, 1] * r_u[1]
                if normalized:
                    size = learning**2 + voltage[k, p, 1] ** 2
                    norm += size / reference[p] ** 2
            for i in range(moving.shape[0]):
                w[moving[i]] /= norm
            for g in range(6):
                w[models + g] = r_u[gain_actuator[g]] * sig[g]
                if normalized:
                    w[models + g] /= 1.0 + (sig[g] / reference[models + g]) ** 2
            for j in range(adapted.shape[0]):
                w_adapted[j] = w[adapted[j]]
            for i in range(adapted.shape[0]):
                acc = 0.0
                for j in range(adapted.shape[0]):
                    acc += gain[i, j] * w_adapted[j]
                step_w[adapted[i]] = acc
            for i in range(adapted.shape[0]):
                p = adapted[i]
                w[p] = step_w[p]
                value = integral[p] + ts * (w[p] - sigma[p] * (integral[p] - theta_stored[p]))
                if projected:
                    value = min(max(value, lower[p]), upper[p])
                elif p >= models and value < 0.0:
                    value = 0.0
                integral[p] = value
            last = k == samples - 2
            if (k + 1) % update_every == 0 or last:
                for i in range(adapted.shape[0]):
                    p = adapted[i]
                    value = integral[p] + proportional_ratio * w[p]
                    if projected:
                        value = min(max(value, lower[p]), upper[p])
                    elif p >= models and value < 0.0:
                        value = 0.0
                    if not (lower[p] <= value <= upper[p]):
                        status[0], status[1], status[2], status[3] = k + 1, 6, p, value
                        return
                    theta[p] = value
                for p in range(count):
                    history[updates[0], p] = theta[p]
                for i in range(moving.shape[0]):
                    delta[moving[i]] = theta[moving[i]] - theta_stored[moving[i]]
                update_times[updates[0]] = t[k + 1]
                updates[0] += 1

        # the plant across the sample: ETD2RK, as rtcli.core.plant.etd2_step
        jj = int(np.round((z[xi] - x_grid0) / spacing))
        jj = min(max(jj, 0), phi.shape[0] - 1)
        _remainder(
            jj, z, n, xi, x_grid0, spacing, inverse_mass, drift, stiffness_dx, mass_dx,
            directions, levels, speeds, g0, work,
        )  # fmt: skip
        # the remainder g acts on the accelerations only, the voltages on the currents:
        # `forced` is zero on the positions, g1 − g0 outside the accelerations
        for c in range(s):
            forced[c] = g0[c]
        forced[2 * n] = u[0] / inductance[0]
        forced[2 * n + 1] = u[1] / inductance[1]
        for row in range(s):
            acc = 0.0
            for c in range(s):
                acc += phi[jj, row, c] * z[c]
            for c in range(n, s):
                acc += phi1[jj, row, c] * forced[c]
            predicted[row] = acc
        _remainder(
            jj, predicted, n, xi, x_grid0, spacing, inverse_mass, drift, stiffness_dx,
            mass_dx, directions, levels, speeds, g1, work,
        )  # fmt: skip
        for row in range(s):
            acc = predicted[row]
            for c in range(n, 2 * n):
                acc += phi2[jj, row, c] * (g1[c] - g0[c])
            z[row] = acc
    status[0] = k1


def run_compiled(
    plant: Plant,
    tables: StepTables,
    schedule: Schedule,
    regressors: PathRegressors | None,
    initial_state: np.ndarray,
    sensors: Sensors,
    bounds: Bounds,
    law: AdaptationLaw | None,
    rng: np.random.Generator,
    feedforward: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> RunResult:
    """`rtcli.core.closed_loop.run` with the plant stepped by `etd2_step`, compiled."""
    kernel: Callable[..., None] = _chunk  # 73 array and scalar arguments
    model = plant.model
    n = plant.n
    N = schedule.t.shape[0]
    ts = float(schedule.t[1] - schedule.t[0]) if N > 1 else 1.0
    theta_stored = schedule.parameters.astype(np.float64).copy()
    count = theta_stored.shape[0]
    update_every = law.update_every if law is not None else 1
    max_updates = 2 + N // update_every if law is not None else 1
    history = np.zeros((max_updates, count))
    history[0] = theta_stored
    update_times = np.zeros(max_updates)
    updates = np.ones(1, dtype=np.int64)
    z = initial_state.astype(np.float64).copy()
    theta = theta_stored.copy()
    integral = theta_stored.copy()
    delta = np.zeros(MODEL_COUNT)
    tacho_noise = sensors.tacho_noise[0] * rng.standard_normal(N)
    outputs = [np.zeros((N, 3)) for _ in range(5)] + [np.zeros((N, 2)) for _ in range(4)]
    status = np.zeros(4)
    zero_row = np.zeros((0, n))
    directions = model.friction_directions if model.friction_levels.size else zero_row
    fixed = (
        n,
        model.x_index,
        np.array(plant.measured, dtype=np.int64),
        np.ascontiguousarray(model.input_matrix[:, 0]),
        plant.motors.inductance.astype(np.float64),
        plant.motors.voltage_limit.astype(np.float64),
        float(tables.x_grid[0]),
        GRID_SPACING,
        tables.phi,
        tables.phi1,
        tables.phi2,
        tables.inverse_mass,
        tables.drift,
        tables.stiffness_dx,
        tables.mass_dx,
        np.ascontiguousarray(directions, dtype=np.float64),
        model.friction_levels.astype(np.float64),
        model.friction_velocities.astype(np.float64),
        sensors.resolution.astype(np.float64),
        tacho_noise,
        np.ascontiguousarray(schedule.q_d, dtype=np.float64),
        np.ascontiguousarray(schedule.dq_d, dtype=np.float64),
        np.ascontiguousarray(schedule.u_stored, dtype=np.float64),
        np.zeros((0, MODEL_COUNT, 2))
        if regressors is None
        else np.ascontiguousarray(regressors.voltage),
        np.zeros(0) if regressors is None else np.ascontiguousarray(regressors.windup),
        np.zeros(0) if regressors is None else np.ascontiguousarray(regressors.windup_rate),
        law is not None and bool(law.adapted[PAYLOAD]),
        ts,
        np.ascontiguousarray(schedule.t, dtype=np.float64),
        feedforward,
        bounds.x_min,
        bounds.x_max,
        bounds.max_error.astype(np.float64),
        RUNAWAY_FACTOR,
        law is not None,
        0.0 if law is None else law.windup_weight,
        np.zeros((0, 0)) if law is None else _adapted_gain(law),
        np.zeros(0, dtype=np.int64) if law is None else np.flatnonzero(law.adapted),
        np.zeros(0, dtype=np.int64) if law is None else np.flatnonzero(law.adapted[:MODEL_COUNT]),
        np.ones(count) if law is None else law.reference.astype(np.float64),
        False if law is None else law.normalized,
        np.full(count, -np.inf) if law is None else law.lower.astype(np.float64),
        np.full(count, np.inf) if law is None else law.upper.astype(np.float64),
        False if law is None else law.projected,
        np.zeros(3) if law is None else law.dead_zone.astype(np.float64),
        np.zeros((3, 3)) if law is None else law.p2,
        np.zeros((3, 3)) if law is None else law.p3,
        np.zeros((2, 3)) if law is None else law.actuator_map,
        np.zeros(count) if law is None else leakage_rates(law),
        0.0 if law is None else law.proportional_ratio,
        update_every,
        GAIN_ACTUATOR.astype(np.int64),
        theta_stored,
    )
    k_done = N
    divergence: Divergence | None = None
    previous_e = np.zeros(3)
    for k0 in range(0, N, CHUNK):
        k1 = min(k0 + CHUNK, N)
        kernel(
            k0, k1, *fixed, z, previous_e, theta, delta, integral, history, update_times,
            updates, *outputs, status,
        )  # fmt: skip
        if int(status[0]) < k1:
            k_done = int(status[0])
            divergence = _divergence(status, schedule, theta, law, bounds, plant)
            break
        if progress is not None:
            progress(k1, N)
    used = int(updates[0])
    final = history[used - 1].copy()
    sl = slice(0, k_done)
    q_true, q_meas, dq_meas, e, de, ff, fb, cmd, applied = (o[sl] for o in outputs)
    return RunResult(
        t=schedule.t[sl].copy(),
        q_true=q_true,
        q_measured=q_meas,
        dq_measured=dq_meas,
        e=e,
        de=de,
        u_feedforward=ff,
        u_feedback=fb,
        u_command=cmd,
        u_applied=applied,
        saturated=applied != cmd,
        update_times=update_times[:used].copy(),
        parameter_history=history[:used],  # a view: no second copy of a long history
        final_parameters=final,
        schedule=schedule,
        regressors=regressors,
        divergence=divergence,
    )


def _adapted_gain(law: AdaptationLaw) -> np.ndarray:
    """Γ restricted to the adapted parameters (A, A), contiguous: the kernel's product."""
    adapted = np.flatnonzero(law.adapted)
    return np.ascontiguousarray(law.gain[np.ix_(adapted, adapted)])


def _divergence(
    status: np.ndarray,
    schedule: Schedule,
    theta: np.ndarray,
    law: AdaptationLaw | None,
    bounds: Bounds,
    plant: Plant,
) -> Divergence:
    """The Divergence of the Python loop for a stop code of the compiled one."""
    k, code, index, value = int(status[0]), int(status[1]), int(status[2]), float(status[3])
    time = float(schedule.t[k])
    if code == 1:
        return Divergence(time, "rotation_motor", "the state is no longer a finite number")
    if code == 2:
        return Divergence(time, "arm", out_of_stroke(value, bounds))
    if code == 3:
        return Divergence(time, AXES[index], error_beyond(index, value, bounds))
    motor = "rotation_motor" if index == 0 else "arm"
    if code == 4:
        return Divergence(time, motor, "the voltage is not finite")
    if code == 5:
        limit = float(plant.motors.voltage_limit[index])
        return Divergence(time, motor, runaway_voltage(index, value, limit))
    assert law is not None
    values = theta.copy()
    values[index] = value
    return Divergence(time, *parameter_beyond(index, values, law))
