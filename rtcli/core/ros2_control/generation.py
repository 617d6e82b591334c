"""One replay under a joint_trajectory_controller and what the law learns from it: a
generation of `rtcli replay --controller jtc`, as export → run → record → learn is one
on the real robot."""

from __future__ import annotations

import dataclasses

from rtcli.core.control.closed_loop import Progress
from rtcli.core.control.replay import ReplaySettings, plant_of
from rtcli.core.control.run_result import RunResult, StopCode, table_beyond_limits
from rtcli.core.control.schedule import Schedule
from rtcli.core.profile import Profile
from rtcli.core.ros2_control.jtc_loop import JtcSettings, replay_jtc
from rtcli.core.ros2_control.learning import learn


def replay_and_learn(
    profile: Profile,
    schedule: Schedule,
    settings: ReplaySettings,
    jtc: JtcSettings,
    progress: Progress | None = None,
) -> RunResult:
    """The run under the JTC, with the parameters the law learnt from its errors as its
    parameter history (so that its next table is the learnt one); a run that diverged,
    or whose lesson left the parameters' bounds, keeps the table it ran."""
    run = replay_jtc(profile, schedule, settings, jtc, progress)
    if run.divergence is not None:
        return run
    lesson = learn(profile, schedule, run.t, run.e, run.de, settings)
    if lesson.stop.code != StopCode.NONE:
        return run
    learnt = dataclasses.replace(
        run,
        parameter_history=lesson.parameter_history,
        update_times=lesson.update_times,
        final_parameters=lesson.final_parameters,
        regressors=lesson.regressors,
    )
    limits = plant_of(profile, settings.plant, settings.load).motors.voltage_limit
    return table_beyond_limits(learnt, limits)
