"""What a replay's loop returns (`RunResult`) and why a run stopped early (`StopCode`,
`Divergence`): one set of codes and words for the Python and the compiled loop."""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import IntEnum
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Array, Vector
from rtcli.core.control.parameters import ACTUATOR_OF, PARAMETER_NAMES, PARAMETER_UNITS
from rtcli.core.control.regressors import PathRegressors
from rtcli.core.control.schedule import Schedule
from rtcli.core.control.seraji import AdaptationLaw
from rtcli.core.paths.trajectory import CONTROL_DOF_NAMES

MOTORS: tuple[str, str] = ("rotation_motor", "arm")
"""The axis a motor's stop is reported on: [rotation motor, arm motor]."""
RUNAWAY_FACTOR = 2.0
"""A model voltage (stored table plus the adapted part) beyond this × the amplifier's
limit is runaway adaptation: no motor could follow it."""


class StopCode(IntEnum):
    """Why a loop stopped before the end of its schedule (`_loop.c`'s ``STOP_*``)."""

    NONE = 0
    NON_FINITE_STATE = 1
    OUT_OF_STROKE = 2
    ERROR_BOUND = 3
    NON_FINITE_VOLTAGE = 4
    RUNAWAY_VOLTAGE = 5
    PARAMETER_BOUND = 6


@dataclass(frozen=True)
class Stop:
    """A loop's stop: the first sample it did not run (complete: the schedule's N), the
    code, an index (a control DOF of [φm, φ, x], a motor [rotation, arm] or a parameter,
    as the code says) and a value (the arm's position, the error, the voltage or the
    parameter's value)."""

    sample: int
    code: StopCode = StopCode.NONE
    index: int = 0
    value: float = 0.0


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


def divergence_of(
    stop: Stop, t: Array, bounds: Bounds, voltage_limit: Vector, law: AdaptationLaw | None
) -> Divergence | None:
    """The Divergence of a stop (None for a complete run): t (N,) the schedule's times."""
    code, i, value = stop.code, stop.index, stop.value
    if code == StopCode.NONE:
        return None
    time = float(t[stop.sample])
    if code == StopCode.NON_FINITE_STATE:
        return Divergence(time, CONTROL_DOF_NAMES[i], "the state is no longer a finite number")
    if code == StopCode.OUT_OF_STROKE:
        return Divergence(time, "arm", out_of_stroke(value, bounds))
    if code == StopCode.ERROR_BOUND:
        return Divergence(time, CONTROL_DOF_NAMES[i], error_beyond(i, value, bounds))
    if code == StopCode.NON_FINITE_VOLTAGE:
        return Divergence(time, MOTORS[i], "the voltage is not finite")
    if code == StopCode.RUNAWAY_VOLTAGE:
        return Divergence(time, MOTORS[i], runaway_voltage(i, value, float(voltage_limit[i])))
    assert law is not None
    return Divergence(time, MOTORS[int(ACTUATOR_OF[i])], parameter_beyond(i, value, law))


def table_beyond_limits(result: RunResult, voltage_limit: Vector) -> RunResult:
    """The run, marked diverged when the table its adaptation leaves would need more than
    an amplifier's limit somewhere (no replay could follow it, and no robot should be
    given it): a divergence at the run's end, the table it ran kept instead."""
    if result.divergence is not None or result.samples == 0:
        return result
    peak = np.abs(result.next_schedule.u_stored).max(axis=0)
    beyond = np.flatnonzero(peak > voltage_limit * (1.0 + 1e-9))
    if beyond.size == 0:
        return result
    motor = int(beyond[0])
    name = ("rotation motor", "arm motor")[motor]
    why = (
        f"the adapted stored voltages reach {peak[motor]:.1f} V on the {name}, beyond its "
        f"±{voltage_limit[motor]:g} V amplifier limit: a table no replay could follow (the "
        "table the run started from is kept)"
    )
    marked = replace(result, divergence=Divergence(float(result.t[-1]), MOTORS[motor], why))
    return marked


def out_of_stroke(x: float, bounds: Bounds) -> str:
    """Why a run stopped when the carriage left the stroke (x in m)."""
    return f"arm at {x:+.3f} m, outside [{bounds.x_min:+.3f}, {bounds.x_max:+.3f}] m"


def error_beyond(axis: int, error: float, bounds: Bounds) -> str:
    """Why a run stopped when the tracking error of a control DOF (index into [φm, φ, x])
    left its bound."""
    unit = "m" if axis == 2 else "rad"
    limit = float(bounds.max_error[axis])
    return f"tracking error {error:+.3g} {unit} beyond {limit:g} {unit}"


def runaway_voltage(actuator: int, value: float, limit: float) -> str:
    """Why a run stopped when the adapted model voltage of a motor ran away."""
    motor = ("rotation motor", "arm motor")[actuator]
    return (
        f"runaway adaptation: the {motor}'s model voltage reached {value:+.1f} V, beyond "
        f"{RUNAWAY_FACTOR:g} × its ±{limit:g} V amplifier limit"
    )


def parameter_beyond(i: int, value: float, law: AdaptationLaw) -> str:
    """Why a run stopped when parameter i reached `value`, outside [lower, upper]."""
    name = PARAMETER_NAMES[i]
    return (
        f"runaway adaptation: {name} reached {value:.4g} {PARAMETER_UNITS[name]}, outside "
        f"its physical bounds [{law.lower[i]:.4g}, {law.upper[i]:.4g}]"
    )


@dataclass(frozen=True)
class RunResult:
    """Per sample k < `samples` (the run may have stopped early):

    q_true, q_measured, dq_measured, e, de: (K, 3) of [φm, φ, x] (e against the desired
    path as the controller held it, the motor path moved by the adaptation included, and
    the encoders' readings); e_true, de_true (K, 3): the same errors of the true positions
    and velocities (what the simulation knows and the encoders do not show);
    u_feedforward, u_feedback, u_command, u_applied: (K, 2) V (u_applied acts from t_k +
    the computation delay); saturated: (K, 2) bool; update_times (U,) s and
    parameter_history (U, P): the parameter sets and when each took effect (the initial
    set at 0 first; an update computed at sample k acts from k + 1; the run's last block
    ends a sample early, so that every set acts within the run); final_parameters (P,) the
    last set; schedule and regressors: what was replayed (no regressors for a run that
    adapts nothing); stop: how the loop ended, divergence its explanation (None: complete);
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
    e_true: Array
    de_true: Array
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
    stop: Stop
    divergence: Divergence | None

    @cached_property
    def next_schedule(self) -> Schedule:
        """The table the next replay starts from (computed when first asked for): a run
        that diverged leaves the table it ran, nothing its adaptation made of it."""
        if self.divergence is not None:
            return self.schedule
        return self.schedule.adapted(self.regressors, self.final_parameters)

    @property
    def samples(self) -> int:
        """Samples actually run."""
        return int(self.t.shape[0])

    @property
    def stored_voltage(self) -> Array:
        """(N, 2) V: the stored table the next replay starts from."""
        return self.next_schedule.u_stored
