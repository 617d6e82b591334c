"""Learning between runs: the adaptation law of `rtcli replay --adaptive`, driven off-line
by a run's recorded errors along the path, giving the next stored voltages and control
parameters.

On-line, the law's parameters change the voltages within the run, and the errors it
integrates shrink as they do; that closed loop is what makes its gains safe. A recorded
run's errors cannot answer the law's changes: integrated as they are, a run's worth of
them overshoots many times over (measured: the payload parameter swinging between 8 and
60 kg from run to run on four waves at 50 kg). So the law runs off-line in a closed loop
of its own, around the robot's *control model* (the 3-DOF model the table came from, at
the payload the table assumes; not the robot, which the learner does not know): the
error it reads is the recorded one plus what its own changes would have changed,

    e_law = e_recorded + (e_model, adapting − e_model, fixed)

the two model runs replayed with ideal sensors over the same table, one adapting, one
not. With no change the law reads exactly the recorded errors; with a change it reads
them corrected by the model's answer to it, as on-line it reads the robot's. The law is
the one `replay --adaptive` runs (`closed_loop`'s `LawRun`, fed `law_offsets`); the
model only needs to answer the law's changes roughly right (its sign and size), as an
iterative-learning controller's does.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.control.computed_torque import control_model
from rtcli.core.control.parameters import PAYLOAD
from rtcli.core.control.regressors import PathRegressors
from rtcli.core.control.replay import (
    ReplaySettings,
    loop_inputs,
    regressors_of,
    replay,
    run_loop,
)
from rtcli.core.control.run_result import Stop, StopCode, table_beyond_limits
from rtcli.core.control.schedule import Schedule
from rtcli.core.errors import InvalidInputError
from rtcli.core.mechanics.plant import Motors, Plant
from rtcli.core.profile import Profile

MIN_COVERAGE = 0.5
"""A run that reached less of its path than this share teaches nothing."""


@dataclass(frozen=True, eq=False)
class Lesson:
    """What the law learnt from a run: the parameter sets (U, P) and when each took
    effect on the path (U,) s, the last set (P,), the regressors it used, the samples of
    the path it learnt from, and its stop (a parameter leaving its bounds)."""

    parameter_history: Array
    update_times: Array
    final_parameters: Array
    regressors: PathRegressors
    samples: int
    stop: Stop

    def next_schedule(self, schedule: Schedule) -> Schedule:
        """The table the next run starts from; the run's own when the law stopped."""
        if self.stop.code != StopCode.NONE:
            return schedule
        return schedule.adapted(self.regressors, self.final_parameters)


def learn(
    profile: Profile, schedule: Schedule, t: Array, e: Array, de: Array,
    settings: ReplaySettings,
) -> Lesson:  # fmt: skip
    """The law of `settings` (its structure, N, scale; adaptive is implied) driven by a
    run's errors e, ė (M, 3) of [φm, φ, x] at times t (M,) s on the path (the encoders'
    errors against the schedule's desired path, as the board forms them)."""
    if t.shape[0] < 2 or not np.all(np.diff(t) > 0.0):
        raise InvalidInputError("the run's times must be at least two, strictly increasing")
    if not (np.isfinite(e).all() and np.isfinite(de).all()):
        raise InvalidInputError("the run's errors are not finite numbers: nothing to learn")
    reached = int(np.searchsorted(schedule.t, t[-1], side="right"))
    if reached < MIN_COVERAGE * schedule.samples:
        raise InvalidInputError(
            f"the run reached {t[-1]:.3g} s of its {schedule.t[-1]:.3g} s path: too little "
            "to learn from"
        )
    part = schedule if reached == schedule.samples else schedule.head(reached)
    model = Plant(
        control_model(profile, float(schedule.parameters[PAYLOAD]), schedule.model_error),
        Motors.of(profile),
    )
    fixed = ReplaySettings(
        ideal_sensors=True, feedforward=settings.feedforward, compiled=False,
        computation_delay=settings.computation_delay,
    )  # fmt: skip
    adaptive = dataclasses.replace(
        fixed, adaptive=True, structure=settings.structure, update_every=settings.update_every,
        adaptation_scale=settings.adaptation_scale,
    )  # fmt: skip
    without = replay(profile, part, fixed, plant=model)
    if without.divergence is not None:
        raise InvalidInputError(
            f"the control model itself does not follow the path ({without.divergence.reason}"
            f" at {without.divergence.time:.3g} s): nothing to learn against"
        )
    on_path = part.t
    recorded = [np.column_stack([np.interp(on_path, t, a[:, c]) for c in range(3)])
                for a in (e, de)]  # fmt: skip
    offsets = (recorded[0] - without.e, recorded[1] - without.de)
    inputs = dataclasses.replace(loop_inputs(profile, part, adaptive, model), law_offsets=offsets)
    learnt = table_beyond_limits(run_loop(inputs, adaptive, None), model.motors.voltage_limit)
    assert learnt.regressors is not None
    stop = learnt.stop
    if learnt.divergence is not None and stop.code == StopCode.NONE:
        stop = Stop(reached, StopCode.RUNAWAY_VOLTAGE)
    return Lesson(
        parameter_history=learnt.parameter_history,
        update_times=learnt.update_times,
        final_parameters=learnt.final_parameters.copy(),
        regressors=regressors_of(profile, schedule),
        samples=reached,
        stop=stop,
    )
