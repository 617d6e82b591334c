"""The closed loop of `rtcli.core.control.closed_loop.run`, compiled: `_loop.c`.

Same controller, same adaptation law, same ETD2 step as the Python code, the same
operations in the same order (`_loop.c`'s header), so the same numbers to the bit: a
replay of the four-wave path costs 1–3 ms here instead of 0.3–0.5 s. Used by
`rtcli.core.control.replay` when the plant is stepped by the exponential integrator.

The C file is compiled once per machine into rtcli's cache (`loop_build`) and loaded with
ctypes: a process pays a few milliseconds to load it. Its two structs are described here
field by field (`_PLANT_FIELDS`, `_LOOP_FIELDS`) and checked against the library's own
layout (`rtcli_layout`: each field's name and offset) before anything is called. The
plant's part (its tables) is built once per plant and delay and shared by its runs.
Without a compiler the Python loop runs instead (`unavailable_reason` says why).
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable
from typing import Any

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.control import loop_build
from rtcli.core.control.loop_inputs import LoopInputs
from rtcli.core.control.parameters import (
    GAIN_ACTUATOR,
    GAIN_SIGNAL,
    MODEL_COUNT,
    PATH_COLUMN_OF,
    PATH_PARAMETERS,
)
from rtcli.core.control.run_result import (
    RUNAWAY_FACTOR,
    RunResult,
    Stop,
    StopCode,
    divergence_of,
)
from rtcli.core.control.sample_hold import HeldSteps
from rtcli.core.mechanics.plant import GRID_SPACING, Plant

CHUNK = 256
"""Samples per compiled call; the progress callback runs between calls."""

_INT, _REAL, _POINTER = ctypes.c_int64, ctypes.c_double, ctypes.c_void_p
_PLANT_FIELDS = (
    ("n", _INT), ("s", _INT), ("xi", _INT), ("grid", _INT), ("frictions", _INT),
    ("measured", _POINTER), ("motor_column", _POINTER), ("inductance", _POINTER),
    ("voltage_limit", _POINTER), ("x_grid", _POINTER), ("spacing", _REAL), ("hold", _INT),
    ("lead", _REAL), ("phi_a", _POINTER), ("phi1_a", _POINTER), ("phi2_a", _POINTER),
    ("phi_b", _POINTER), ("phi1_b", _POINTER), ("phi2_b", _POINTER),
    ("inverse_mass", _POINTER), ("drift", _POINTER), ("stiffness_dx", _POINTER),
    ("mass_dx", _POINTER), ("directions", _POINTER), ("levels", _POINTER),
    ("speeds", _POINTER),
)  # fmt: skip
"""The members of `_loop.c`'s `Plant`, in its order."""
_LOOP_FIELDS = (
    ("plant", _POINTER), ("resolution", _POINTER), ("tacho_noise", _POINTER),
    ("samples", _INT), ("ts", _REAL), ("t", _POINTER), ("q_d", _POINTER),
    ("dq_d", _POINTER), ("u_stored", _POINTER), ("feedforward", _INT), ("models", _INT),
    ("paths", _INT), ("voltage", _POINTER), ("windup", _POINTER),
    ("windup_rate", _POINTER), ("path_parameters", _POINTER), ("path_column_of", _POINTER),
    ("x_min", _REAL), ("x_max", _REAL), ("max_error", _POINTER),
    ("runaway", _REAL), ("gains", _INT), ("gain_actuator", _POINTER),
    ("gain_signal", _POINTER), ("adaptive", _INT), ("count", _INT), ("n_adapted", _INT),
    ("n_moving", _INT), ("n_path_moving", _INT), ("windup_weight", _REAL),
    ("gain", _POINTER), ("adapted", _POINTER), ("moving", _POINTER),
    ("path_moving", _POINTER), ("reference", _POINTER), ("normalized", _INT),
    ("projected", _INT),
    ("lower", _POINTER), ("upper", _POINTER), ("dead_zone", _POINTER), ("p2", _POINTER),
    ("p3", _POINTER), ("actuator_map", _POINTER), ("sigma", _POINTER),
    ("proportional_ratio", _REAL), ("update_every", _INT), ("theta_stored", _POINTER),
    ("z", _POINTER), ("previous_e", _POINTER), ("previous_u", _POINTER),
    ("theta", _POINTER), ("integral", _POINTER), ("delta", _POINTER),
    ("history", _POINTER), ("update_times", _POINTER), ("updates", _POINTER),
    ("scratch", _POINTER), ("out_q_true", _POINTER), ("out_q_meas", _POINTER),
    ("out_dq_meas", _POINTER), ("out_e", _POINTER), ("out_de", _POINTER),
    ("out_e_true", _POINTER), ("out_de_true", _POINTER), ("out_ff", _POINTER),
    ("out_fb", _POINTER), ("out_cmd", _POINTER), ("out_applied", _POINTER),
    ("status", _POINTER),
)  # fmt: skip
"""The members of `_loop.c`'s `Loop`, in its order."""
_OUTPUTS = ("q_true", "q_meas", "dq_meas", "e", "de", "e_true", "de_true")
_VOLTAGES = ("ff", "fb", "cmd", "applied")


class _PlantStruct(ctypes.Structure):
    _fields_ = _PLANT_FIELDS


class _LoopStruct(ctypes.Structure):
    _fields_ = _LOOP_FIELDS


def layout_problem(library: ctypes.CDLL) -> str:
    """ "" when the library's structs are this module's, field by field (names, offsets,
    sizes), else what differs."""
    function = library.rtcli_layout
    function.restype = ctypes.c_int64
    function.argtypes = [
        ctypes.c_int64,
        ctypes.POINTER(ctypes.POINTER(ctypes.c_int64)),
        ctypes.POINTER(ctypes.c_char_p),
    ]
    for which, (c_name, struct) in enumerate((("Plant", _PlantStruct), ("Loop", _LoopStruct))):
        offsets = ctypes.POINTER(ctypes.c_int64)()
        names = ctypes.c_char_p()
        count = int(function(which, ctypes.byref(offsets), ctypes.byref(names)))
        raw = ctypes.string_at(names, _names_length(names, count)).split(b"\0")[:count]
        theirs = [(name.decode(), int(offsets[i])) for i, name in enumerate(raw)]
        ours = [(field[0], getattr(struct, field[0]).offset) for field in struct._fields_]
        if theirs != ours or int(offsets[count]) != ctypes.sizeof(struct):
            differ = next(
                (f"{a} against {b}" for a, b in zip(theirs, ours, strict=False) if a != b), ""
            )
            return f"the compiled loop's {c_name} is not this rtcli's ({differ or 'its size'})"
    return ""


def _names_length(names: ctypes.c_char_p, count: int) -> int:
    """The bytes of `count` NUL-ended names at `names`."""
    address = ctypes.cast(names, ctypes.c_void_p).value
    assert address is not None
    length = 0
    for _ in range(count):
        length += len(ctypes.string_at(address + length)) + 1
    return length


@functools.cache
def _library() -> tuple[ctypes.CDLL | None, str]:
    """The compiled loop, its entry point typed and its structs checked, or None and why
    not (`loop_build.library`)."""
    loaded, reason = loop_build.library()
    if loaded is None:
        return None, reason
    problem = layout_problem(loaded)
    if problem:
        return None, f"{problem} ({loop_build.cache_folder()})"
    loaded.rtcli_loop.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64]
    loaded.rtcli_loop.restype = None
    return loaded, ""


def available() -> bool:
    """True when the compiled loop can run here (it is then used)."""
    return _library()[0] is not None


def unavailable_reason() -> str:
    """Why the compiled loop cannot run here ("" when it can)."""
    return _library()[1]


class _Arrays:
    """The numpy arrays behind a struct's pointers, kept alive as long as it is used."""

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


@functools.lru_cache(maxsize=64)
def _plant_struct(plant: Plant, steps: HeldSteps) -> tuple[_PlantStruct, _Arrays]:
    """The plant's part of the loop, built once per plant and held steps (the arrays kept
    alive with it)."""
    model = plant.model
    first, second = steps.first, steps.second if steps.second is not None else steps.first
    frictions = model.friction_levels.shape[0]
    keep = _Arrays()
    real, index = keep.real, keep.index
    struct = _PlantStruct(
        n=plant.n, s=plant.state_size, xi=model.x_index, grid=first.phi.shape[0],
        frictions=frictions, measured=index(plant.measured),
        motor_column=real(model.input_matrix[:, 0]), inductance=real(plant.motors.inductance),
        voltage_limit=real(plant.motors.voltage_limit), x_grid=real(first.x_grid),
        spacing=GRID_SPACING, hold=int(steps.hold), lead=steps.lead,
        phi_a=real(first.phi), phi1_a=real(first.phi1), phi2_a=real(first.phi2),
        phi_b=real(second.phi), phi1_b=real(second.phi1), phi2_b=real(second.phi2),
        inverse_mass=real(first.inverse_mass), drift=real(first.drift),
        stiffness_dx=real(first.stiffness_dx), mass_dx=real(first.mass_dx),
        directions=real(model.friction_directions if frictions else np.zeros((0, plant.n))),
        levels=real(model.friction_levels), speeds=real(model.friction_velocities),
    )  # fmt: skip
    return struct, keep


class _State:
    """What one run's loop writes: its state between calls and its outputs."""

    def __init__(self, inputs: LoopInputs) -> None:
        schedule, law = inputs.schedule, inputs.law
        N, P = schedule.samples, schedule.parameters.shape[0]
        every = law.update_every if law is not None else 1
        updates = 2 + N // every if law is not None else 1
        self.history = np.zeros((updates, P))
        self.history[0] = schedule.parameters
        self.update_times = np.zeros(updates)
        self.updates = np.ones(1, dtype=np.int64)
        self.z = inputs.initial_state.astype(np.float64).copy()
        self.theta = schedule.parameters.astype(np.float64).copy()
        self.integral = self.theta.copy()
        self.delta = np.zeros(MODEL_COUNT)
        self.previous = np.zeros(3 + 2)  # e (3), u (2)
        s, n = inputs.plant.state_size, inputs.plant.n
        self.scratch = np.zeros(4 * s + 4 * n + 2 * P + inputs.adapted.shape[0])
        self.outputs = {name: np.zeros((N, 3)) for name in _OUTPUTS}
        self.voltages = {name: np.zeros((N, 2)) for name in _VOLTAGES}
        self.status = np.zeros(4)


def _loop_struct(
    inputs: LoopInputs, plant: _PlantStruct, state: _State
) -> tuple[_LoopStruct, _Arrays]:
    """The run's part of the loop, pointing at `plant` and `state`."""
    schedule, regressors, law, bounds = (
        inputs.schedule,
        inputs.regressors,
        inputs.law,
        inputs.bounds,
    )
    adapted, moving = inputs.adapted, inputs.moving
    P = schedule.parameters.shape[0]
    keep = _Arrays()
    real, index, out = keep.real, keep.index, keep.out
    none = np.zeros(0)
    outputs, voltages = state.outputs, state.voltages
    struct = _LoopStruct(
        plant=ctypes.addressof(plant), resolution=real(inputs.sensors.resolution),
        tacho_noise=real(inputs.tacho_noise), samples=schedule.samples,
        ts=inputs.sample_time, t=real(schedule.t), q_d=real(schedule.q_d),
        dq_d=real(schedule.dq_d), u_stored=real(schedule.u_stored),
        feedforward=int(inputs.feedforward), models=MODEL_COUNT, paths=len(PATH_PARAMETERS),
        voltage=real(none if regressors is None else regressors.voltage),
        windup=real(none if regressors is None else regressors.windup),
        windup_rate=real(none if regressors is None else regressors.windup_rate),
        path_parameters=index(PATH_PARAMETERS), path_column_of=index(PATH_COLUMN_OF),
        x_min=bounds.x_min, x_max=bounds.x_max, max_error=real(bounds.max_error),
        runaway=RUNAWAY_FACTOR, gains=GAIN_ACTUATOR.shape[0],
        gain_actuator=index(GAIN_ACTUATOR), gain_signal=index(GAIN_SIGNAL),
        adaptive=int(law is not None), count=P, n_adapted=adapted.shape[0],
        n_moving=moving.shape[0], n_path_moving=inputs.path_moving.shape[0],
        windup_weight=0.0 if law is None else law.windup_weight,
        gain=real(none if law is None else law.gain[np.ix_(adapted, adapted)]),
        adapted=index(adapted), moving=index(moving), path_moving=index(inputs.path_moving),
        reference=real(np.ones(P) if law is None else law.reference),
        normalized=int(law is not None and law.normalized),
        projected=int(law is not None and law.projected),
        lower=real(np.full(P, -np.inf) if law is None else law.lower),
        upper=real(np.full(P, np.inf) if law is None else law.upper),
        dead_zone=real(np.zeros(3) if law is None else law.dead_zone),
        p2=real(np.zeros((3, 3)) if law is None else law.p2),
        p3=real(np.zeros((3, 3)) if law is None else law.p3),
        actuator_map=real(np.zeros((2, 3)) if law is None else law.actuator_map),
        sigma=real(inputs.leakage),
        proportional_ratio=0.0 if law is None else law.proportional_ratio,
        update_every=law.update_every if law is not None else 1,
        theta_stored=real(schedule.parameters),
        z=out(state.z), previous_e=out(state.previous[:3]), previous_u=out(state.previous[3:]),
        theta=out(state.theta), integral=out(state.integral), delta=out(state.delta),
        history=out(state.history), update_times=out(state.update_times),
        updates=out(state.updates), scratch=out(state.scratch),
        out_q_true=out(outputs["q_true"]), out_q_meas=out(outputs["q_meas"]),
        out_dq_meas=out(outputs["dq_meas"]), out_e=out(outputs["e"]), out_de=out(outputs["de"]),
        out_e_true=out(outputs["e_true"]), out_de_true=out(outputs["de_true"]),
        out_ff=out(voltages["ff"]), out_fb=out(voltages["fb"]), out_cmd=out(voltages["cmd"]),
        out_applied=out(voltages["applied"]), status=out(state.status),
    )  # fmt: skip
    return struct, keep


def run_compiled(
    inputs: LoopInputs, steps: HeldSteps, progress: Callable[[int, int], None] | None = None
) -> RunResult:
    """`rtcli.core.control.closed_loop.run` with the plant stepped by the exponential
    integrator's `steps`, compiled (see `available`)."""
    library = _library()[0]
    if library is None:
        raise RuntimeError(unavailable_reason())
    if inputs.law_offsets is not None:
        raise ValueError("the compiled loop takes no law offsets; run closed_loop.run")
    plant_struct, _plant_arrays = _plant_struct(inputs.plant, steps)
    state = _State(inputs)
    loop, _kept = _loop_struct(inputs, plant_struct, state)
    N = inputs.schedule.samples
    status = state.status
    for k0 in range(0, N, CHUNK):
        k1 = min(k0 + CHUNK, N)
        library.rtcli_loop(ctypes.byref(loop), k0, k1)
        if int(status[0]) < k1:
            break
        if progress is not None:
            progress(k1, N)
    stop = Stop(int(status[0]), StopCode(int(status[1])), int(status[2]), float(status[3]))
    return _result(inputs, state, stop)


def _result(inputs: LoopInputs, state: _State, stop: Stop) -> RunResult:
    """The RunResult of the samples before the stop."""
    schedule = inputs.schedule
    used = int(state.updates[0])
    sl = slice(0, stop.sample)
    o: dict[str, Array] = {name: array[sl] for name, array in state.outputs.items()}
    v: dict[str, Array] = {name: array[sl] for name, array in state.voltages.items()}
    return RunResult(
        t=schedule.t[sl].copy(),
        q_true=o["q_true"],
        q_measured=o["q_meas"],
        dq_measured=o["dq_meas"],
        e=o["e"],
        de=o["de"],
        e_true=o["e_true"],
        de_true=o["de_true"],
        u_feedforward=v["ff"],
        u_feedback=v["fb"],
        u_command=v["cmd"],
        u_applied=v["applied"],
        saturated=v["applied"] != v["cmd"],
        update_times=state.update_times[:used].copy(),
        parameter_history=state.history[:used],  # a view: no second copy of a long history
        final_parameters=state.history[used - 1].copy(),
        schedule=schedule,
        regressors=inputs.regressors,
        stop=stop,
        divergence=divergence_of(
            stop, schedule.t, inputs.bounds, inputs.plant.motors.voltage_limit, inputs.law
        ),
    )
