"""Learning between real runs: the next stored voltages and control parameters from a
rosbag2 recording of an exported goal (`rtcli learn`), ready for the next export."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from os import PathLike
from typing import Any

from rtcli.api import arguments
from rtcli.api.display import Shown
from rtcli.api.results import Run, Voltages
from rtcli.core.control.identification import PayloadIdentification, identify_payload_of_run
from rtcli.core.control.run_result import StopCode
from rtcli.core.errors import InvalidInputError
from rtcli.core.ros2_control.joint_mapping import JOINT_NAMES
from rtcli.core.ros2_control.learning import learn as learn_from
from rtcli.core.study.statistics import rms
from rtcli.io.recorded_files import recording_of_goal
from rtcli.io.robot_files import StoredControl
from rtcli.io.run_summary import arm_constants, delay_lag


@dataclass(frozen=True, eq=False, repr=False)
class Learnt(Shown):
    """What `learn` made of a recording: the next voltages (`next`, a `Voltages` to export
    or replay), how much of the path the recording covered (`samples` joint states over
    `covered` s of `duration` s), its RMS errors as the encoders showed them (`rms` per
    axis, rad or m) and the payload identified from it (`payload`)."""

    next: Voltages
    samples: int
    covered: float
    duration: float
    rms: dict[str, float]
    payload: PayloadIdentification

    def headline(self) -> str:
        found = self.payload
        mass = (f"payload {found.payload:.1f} ± {found.uncertainty:.1f} kg" if found.identified
                else "payload not identified")  # fmt: skip
        return (
            f"learnt from {self.samples} joint states over {self.covered:.3g} s of the "
            f"{self.duration:.3g} s path; {mass}"
        )

    def summary(self) -> str:
        lines = [repr(self), f"next: {self.next!r}"]
        lines += [f"RMS {axis}: {value:.3g}" for axis, value in self.rms.items()]
        return "\n".join(lines)


def _goal_voltages(goal: Any) -> Voltages:
    """The voltages a goal was exported from: a voltages file's, or a run's next table."""
    from rtcli.api.inputs import read

    if isinstance(goal, Voltages | Run):
        source: Any = goal
    else:
        source = read(arguments.path("goal", goal))
    if isinstance(source, Run):
        return source.next
    if not isinstance(source, Voltages):
        raise InvalidInputError(
            f"{goal}: is a {type(source).__name__} file, not the voltages or run file a goal "
            "is exported from"
        )
    return source


def learn(
    recording: str | PathLike[str],
    *,
    goal: str | PathLike[str] | Voltages | Run,
    structure: str | None = None,
    update_every: int | None = None,
    adaptation_scale: float | None = None,
    joint_names: Any = JOINT_NAMES,
) -> Learnt:
    """The next stored voltages and control parameters from a rosbag2 recording of an
    exported goal's run (`goal`: the voltages or run file `rtcli export` was given): the
    law `replay --adaptive` runs on-line, driven off-line by the recorded errors
    (`rtcli.core.ros2_control.learning`); `structure`, `update_every`, `adaptation_scale`
    override the profile's adaptation as `replay`'s do.

    Example: ``rtcli.learn("recording", goal="run.mcap").next.to_mcap("next.mcap")``
    """
    from rtcli.api.replaying import settings_of

    path = arguments.path("recording", recording)
    settings = settings_of(
        structure=structure, update_every=update_every, adaptation_scale=adaptation_scale
    )
    names = tuple(arguments.texts("joint_names", joint_names))
    if len(names) != 2:
        raise arguments.wrong_type("joint_names", joint_names, "two joint names")
    voltages = _goal_voltages(goal)
    profile = voltages.profile.profile
    schedule = voltages.schedule()
    run = recording_of_goal(path, profile, schedule, (names[0], names[1])).run
    arguments.check_replay_settings(profile, settings)
    lesson = learn_from(profile, schedule, run.t, run.e, run.de, settings)
    if lesson.stop.code != StopCode.NONE:
        raise InvalidInputError(
            f"{path}: the law's parameters left their bounds learning from it (at "
            f"{schedule.t[min(lesson.stop.sample, schedule.samples - 1)]:.3g} s): nothing "
            "safe to hand the robot",
            hint="learn more slowly: --adaptation-scale 0.5",
        )
    after = schedule.adapted(lesson.regressors, lesson.final_parameters)
    stored = StoredControl(after.t, after.q_d, after.dq_d, after.ddq_d, after.u_stored,
                           after.parameters)  # fmt: skip
    options = {
        "recording": str(path),
        "structure": structure or "",
        "update_every": "" if update_every is None else str(update_every),
        "adaptation_scale": "" if adaptation_scale is None else repr(adaptation_scale),
    }
    next_voltages = dataclasses.replace(
        voltages, stored=stored, generation=voltages.generation + 1, command="rtcli.learn",
        options=options,
    )  # fmt: skip
    path_trajectory = voltages.path.trajectory
    payload = identify_payload_of_run(
        path_trajectory.t, path_trajectory.q, path_trajectory.dq, path_trajectory.ddq, run.t,
        run.u_applied[:, 1], delay_lag(profile), arm_constants(profile),
    )  # fmt: skip
    errors = rms(run.e)
    return Learnt(
        next=next_voltages,
        samples=int(run.t.shape[0]),
        covered=float(run.t[-1] - run.t[0]),
        duration=float(schedule.t[-1]),
        rms={
            "turntable": float(errors[1]),
            "arm": float(errors[2]),
            "rotation_motor": float(errors[0]),
        },
        payload=payload,
    )
