"""The closed loop of `rtcli.core.control.closed_loop.run`, compiled: `_loop.c`.

Same controller, same adaptation law, same ETD2 step as the Python code, in C with
explicit loops over arrays: a replay of the four-wave path then costs 2-3 ms instead of
0.25 s (fixed gains) to 0.4 s (adaptive). The Python `closed_loop.run` stays the readable reference;
`tests/core/control/test_compiled_loop.py` holds the two to the same numbers. Used by
`rtcli.core.control.replay` when the plant is stepped by the exponential integrator.

The C file is compiled once per machine into rtcli's cache (`loop_build`) and loaded
with ctypes: a process pays a few milliseconds to load it. Without a compiler the Python
loop runs instead (`unavailable_reason` says why).
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable
from typing import Any

import numpy as np

from rtcli.core.control import loop_build
from rtcli.core.control.closed_loop import (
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
from rtcli.core.control.seraji import (
    GAIN_ACTUATOR,
    MODEL_COUNT,
    PAYLOAD,
    AdaptationLaw,
    PathRegressors,
)
from rtcli.core.mechanics.plant import GRID_SPACING, Plant, StepTables

CHUNK = 256
"""Samples per compiled call; the progress callback runs between calls."""


_INT, _REAL, _POINTER = ctypes.c_int64, ctypes.c_double, ctypes.c_void_p
_FIELDS = (
    # the plant and its tables
    ("n", _INT), ("s", _INT), ("xi", _INT), ("grid", _INT), ("frictions", _INT),
    ("measured", _POINTER), ("motor_column", _POINTER), ("inductance", _POINTER),
    ("voltage_limit", _POINTER), ("x_grid0", _REAL), ("spacing", _REAL),
    ("phi", _POINTER), ("phi1", _POINTER), ("phi2", _POINTER), ("inverse_mass", _POINTER),
    ("drift", _POINTER), ("stiffness_dx", _POINTER), ("mass_dx", _POINTER),
    ("directions", _POINTER), ("levels", _POINTER), ("speeds", _POINTER),
    # sensors, schedule, regressors, settings
    ("resolution", _POINTER), ("tacho_noise", _POINTER),
    ("samples", _INT), ("models", _INT), ("count", _INT),
    ("t", _POINTER), ("q_d", _POINTER), ("dq_d", _POINTER), ("u_stored", _POINTER),
    ("voltage", _POINTER), ("windup", _POINTER), ("windup_rate", _POINTER),
    ("windup_moves", _INT), ("payload", _INT), ("ts", _REAL), ("feedforward", _INT),
    ("x_min", _REAL), ("x_max", _REAL), ("max_error", _POINTER), ("runaway", _REAL),
    # the adaptation
    ("adaptive", _INT), ("n_adapted", _INT), ("n_moving", _INT), ("windup_weight", _REAL),
    ("gain", _POINTER), ("adapted", _POINTER), ("moving", _POINTER), ("reference", _POINTER),
    ("normalized", _INT), ("projected", _INT), ("lower", _POINTER), ("upper", _POINTER),
    ("dead_zone", _POINTER), ("p2", _POINTER), ("p3", _POINTER), ("actuator_map", _POINTER),
    ("sigma", _POINTER), ("proportional_ratio", _REAL), ("update_every", _INT),
    ("gain_actuator", _POINTER), ("theta_stored", _POINTER),
    # state carried between calls
    ("z", _POINTER), ("previous_e", _POINTER), ("theta", _POINTER), ("integral", _POINTER),
    ("delta", _POINTER), ("history", _POINTER), ("update_times", _POINTER),
    ("updates", _POINTER), ("scratch", _POINTER),
    # outputs
    ("out_q_true", _POINTER), ("out_q_meas", _POINTER), ("out_dq_meas", _POINTER),
    ("out_e", _POINTER), ("out_de", _POINTER), ("out_ff", _POINTER), ("out_fb", _POINTER),
    ("out_cmd", _POINTER), ("out_applied", _POINTER), ("status", _POINTER),
)  # fmt: skip
"""The members of `_loop.c`'s `Loop`, in its order."""


class _Loop(ctypes.Structure):
    _fields_ = _FIELDS


@functools.cache
def _library() -> tuple[ctypes.CDLL | None, str]:
    """The compiled loop, its entry points typed and its struct checked, or None and why
    not (`loop_build.library`)."""
    loaded, reason = loop_build.library()
    if loaded is None:
        return None, reason
    loaded.rtcli_loop.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64]
    loaded.rtcli_loop.restype = None
    loaded.rtcli_loop_size.restype = ctypes.c_int64
    if loaded.rtcli_loop_size() != ctypes.sizeof(_Loop):
        return None, f"the compiled loop in {loop_build.cache_folder()} does not match this rtcli"
    return loaded, ""


def available() -> bool:
    """True when the compiled loop can run here (it is then used)."""
    return _library()[0] is not None


def unavailable_reason() -> str:
    """Why the compiled loop cannot run here ("" when it can)."""
    return _library()[1]


class _Arrays:
    """The numpy arrays behind a `_Loop`'s pointers, kept alive as long as it is used."""

    def __init__(self) -> None:
        self.kept: list[np.ndarray] = []

    def real(self, values: Any) -> int:
        array = np.ascontiguousarray(values, dtype=np.float64)
        self.kept.append(array)
        return int(array.ctypes.data)

    def index(self, values: Any) -> int:
        array = np.ascontiguousarray(values, dtype=np.int64)
        self.kept.append(array)
        return int(array.ctypes.data)

    def out(self, array: np.ndarray) -> int:
        """A pointer to `array` itself, which the loop writes (contiguous, float64/int64)."""
        assert array.flags.c_contiguous and array.dtype in (np.float64, np.int64)
        self.kept.append(array)
        return int(array.ctypes.data)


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
    """`rtcli.core.control.closed_loop.run` with the plant stepped by `etd2_step`, compiled (see
    `available`)."""
    library = _library()[0]
    if library is None:
        raise RuntimeError(unavailable_reason())
    model = plant.model
    n = plant.n
    N = schedule.t.shape[0]
    theta_stored = schedule.parameters.astype(np.float64).copy()
    count = theta_stored.shape[0]
    update_every = law.update_every if law is not None else 1
    max_updates = 2 + N // update_every if law is not None else 1
    history = np.zeros((max_updates, count))
    history[0] = theta_stored
    update_times = np.zeros(max_updates)
    updates = np.ones(1, dtype=np.int64)
    z = initial_state.astype(np.float64).copy()
    s = z.shape[0]
    theta = theta_stored.copy()
    integral = theta_stored.copy()
    delta = np.zeros(MODEL_COUNT)
    previous_e = np.zeros(3)
    adapted = np.zeros(0, dtype=np.int64) if law is None else np.flatnonzero(law.adapted)
    moving = adapted[adapted < MODEL_COUNT]
    scratch = np.zeros(4 * s + 4 * n + 2 * count + adapted.shape[0])
    outputs = [np.zeros((N, 3)) for _ in range(5)] + [np.zeros((N, 2)) for _ in range(4)]
    status = np.zeros(4)
    tacho_noise = sensors.tacho_noise[0] * rng.standard_normal(N)
    frictions = model.friction_levels.shape[0]
    keep = _Arrays()
    real, index, out = keep.real, keep.index, keep.out
    loop = _Loop(
        n=n, s=s, xi=model.x_index, grid=tables.phi.shape[0], frictions=frictions,
        measured=index(plant.measured), motor_column=real(model.input_matrix[:, 0]),
        inductance=real(plant.motors.inductance),
        voltage_limit=real(plant.motors.voltage_limit),
        x_grid0=float(tables.x_grid[0]), spacing=GRID_SPACING,
        phi=real(tables.phi), phi1=real(tables.phi1), phi2=real(tables.phi2),
        inverse_mass=real(tables.inverse_mass), drift=real(tables.drift),
        stiffness_dx=real(tables.stiffness_dx), mass_dx=real(tables.mass_dx),
        directions=real(model.friction_directions if frictions else np.zeros((0, n))),
        levels=real(model.friction_levels), speeds=real(model.friction_velocities),
        resolution=real(sensors.resolution), tacho_noise=real(tacho_noise),
        samples=N, models=MODEL_COUNT, count=count,
        t=real(schedule.t), q_d=real(schedule.q_d), dq_d=real(schedule.dq_d),
        u_stored=real(schedule.u_stored),
        voltage=real(np.zeros(0) if regressors is None else regressors.voltage),
        windup=real(np.zeros(0) if regressors is None else regressors.windup),
        windup_rate=real(np.zeros(0) if regressors is None else regressors.windup_rate),
        windup_moves=int(bool(np.any(moving == PAYLOAD))), payload=PAYLOAD,
        ts=float(schedule.t[1] - schedule.t[0]) if N > 1 else 1.0,
        feedforward=int(feedforward), x_min=bounds.x_min, x_max=bounds.x_max,
        max_error=real(bounds.max_error), runaway=RUNAWAY_FACTOR,
        adaptive=int(law is not None), n_adapted=adapted.shape[0], n_moving=moving.shape[0],
        windup_weight=0.0 if law is None else law.windup_weight,
        gain=real(np.zeros(0) if law is None else law.gain[np.ix_(adapted, adapted)]),
        adapted=index(adapted), moving=index(moving),
        reference=real(np.ones(count) if law is None else law.reference),
        normalized=int(law is not None and law.normalized),
        projected=int(law is not None and law.projected),
        lower=real(np.full(count, -np.inf) if law is None else law.lower),
        upper=real(np.full(count, np.inf) if law is None else law.upper),
        dead_zone=real(np.zeros(3) if law is None else law.dead_zone),
        p2=real(np.zeros((3, 3)) if law is None else law.p2),
        p3=real(np.zeros((3, 3)) if law is None else law.p3),
        actuator_map=real(np.zeros((2, 3)) if law is None else law.actuator_map),
        sigma=real(np.zeros(count) if law is None else leakage_rates(law)),
        proportional_ratio=0.0 if law is None else law.proportional_ratio,
        update_every=update_every, gain_actuator=index(GAIN_ACTUATOR),
        theta_stored=real(theta_stored),
        z=out(z), previous_e=out(previous_e), theta=out(theta), integral=out(integral),
        delta=out(delta), history=out(history), update_times=out(update_times),
        updates=out(updates), scratch=out(scratch),
        out_q_true=out(outputs[0]), out_q_meas=out(outputs[1]), out_dq_meas=out(outputs[2]),
        out_e=out(outputs[3]), out_de=out(outputs[4]), out_ff=out(outputs[5]),
        out_fb=out(outputs[6]), out_cmd=out(outputs[7]), out_applied=out(outputs[8]),
        status=out(status),
    )  # fmt: skip
    k_done = N
    divergence: Divergence | None = None
    for k0 in range(0, N, CHUNK):
        k1 = min(k0 + CHUNK, N)
        library.rtcli_loop(ctypes.byref(loop), k0, k1)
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
