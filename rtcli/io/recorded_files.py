"""Recordings of a real robot's runs (rosbag2 bags of an exported goal) read with the goal
they ran: the run on its path (`recording_of_goal`), and as the `FileData` that `report`,
`compare` and `plot` read of rtcli's own run files (`recording_data`).

A recording is a bag folder (``metadata.yaml`` and its ``.mcap``), or an ``.mcap`` that is
not rtcli's and holds /joint_states (`is_recording`). Its goal is the voltages or run file
that `rtcli export` was given (a run file's stored table is its next one: the one
exported). The two are tied by the goal's identifier: the bag's ``rtcli.goal`` custom
data, or the goal the recording holds; a recording of another goal is refused.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rtcli.core.control.replay import STROKE_OVERRUN
from rtcli.core.control.schedule import Schedule
from rtcli.core.errors import InvalidInputError
from rtcli.core.profile import Profile
from rtcli.core.ros2_control.goal import Goal, Recording, goal_of
from rtcli.core.ros2_control.joint_mapping import (
    JOINT_NAMES,
    EffortUnit,
    JointMapping,
    TurntableState,
)
from rtcli.core.ros2_control.jtc_loop import default_update_rate
from rtcli.core.ros2_control.recorded_run import RecordedRun, recorded_run
from rtcli.io.mcap import read_mcap
from rtcli.io.robot_files import RunRecord, metadata_model_error, read_stored_control
from rtcli.io.rosbag2.recording import JOINT_STATES, read_recording
from rtcli.io.run_summary import FileData, load_contents

RECORDING = "recording"
"""The kind of a recording's data, and its metadata record: goal (the identifier),
controller, effort, turntable_state, table_encoder ("true": the table's own encoder was
recorded; "false": φ is the motor's, referred to the table)."""


def is_recording(path: Path) -> bool:
    """Whether `path` is a recording rather than an rtcli file: a bag folder (one with a
    metadata.yaml), or an MCAP file without rtcli's metadata that holds /joint_states."""
    if path.is_dir():
        return (path / "metadata.yaml").exists()
    if path.suffix != ".mcap" or not path.is_file():
        return False
    contents = read_mcap(path)
    return "rtcli" not in contents.metadata and contents.has_topic(JOINT_STATES)


@dataclass(frozen=True, eq=False)
class RecordingOfGoal:
    """A recording with the goal it ran: the mapping the goal was exported with, its
    identifier, the recording and the run it was on the goal's path."""

    mapping: JointMapping
    identifier: str
    recording: Recording
    run: RecordedRun


def recording_of_goal(
    path: Path, profile: Profile, schedule: Schedule, joint_names: tuple[str, str] = JOINT_NAMES
) -> RecordingOfGoal:
    """The recording at `path` of the goal exported from `schedule` on `profile`'s robot."""
    bounds = np.array([
        [profile.rotation.angle_min, profile.rotation.angle_max],
        [profile.arm.stroke_min - STROKE_OVERRUN, profile.arm.stroke_max + STROKE_OVERRUN],
    ])  # fmt: skip
    recording = read_recording(
        path, joint_names, sample_time=1.0 / default_update_rate(profile), bounds=bounds
    )
    mapping = _mapping_of(profile, schedule, recording, joint_names, path)
    try:
        run = recorded_run(recording, schedule, mapping)
    except InvalidInputError as error:
        raise InvalidInputError(f"{path}: {error.message}", hint=error.hint) from None
    return RecordingOfGoal(mapping, goal_of(schedule, mapping).identifier(), recording, run)


def _mapping_of(
    profile: Profile, schedule: Schedule, recording: Recording, joint_names: tuple[str, str],
    path: Path,
) -> JointMapping:  # fmt: skip
    """The mapping the recorded goal was exported with: the one whose goal of the schedule
    has the recording's identifier (or equals the goal it recorded)."""
    wanted = recording.custom_data.get("rtcli.goal")
    for effort in EffortUnit:
        for state in TurntableState:
            mapping = JointMapping.of(profile, effort, state, joint_names)
            candidate = goal_of(schedule, mapping)
            if wanted is not None and candidate.identifier() == wanted:
                return mapping
            if wanted is None and recording.goal is not None and _same(recording.goal, candidate):
                return mapping
    if wanted is None and recording.goal is None:
        raise InvalidInputError(
            f"{path}: carries no goal identifier (no rtcli.goal custom data, no recorded "
            "goal): rtcli cannot tell which goal it ran",
            hint="record with --custom-data rtcli.goal=<id> (export.txt gives it) or record "
            "the controller's joint_trajectory topic",
        )
    ran = f"goal {wanted}" if wanted else "a goal"
    raise InvalidInputError(
        f"{path}: ran {ran} that is none of the goal file's (exported with any effort unit "
        "and turntable state)",
        hint="give the voltages or run file that rtcli export was given for this goal",
    )


def _same(recorded: Goal, candidate: Goal) -> bool:
    """Whether a recorded goal is the candidate (its efforts' unit aside, which a message
    does not carry)."""
    relabelled = dataclasses.replace(recorded, effort_unit=candidate.effort_unit)
    return relabelled.identifier() == candidate.identifier()


def recording_data(
    path: Path, goal: Path | None, joint_names: tuple[str, str] = JOINT_NAMES
) -> FileData:
    """What `report`, `compare` and `plot` read of a recording: its run on the path of its
    goal, the voltages or run file at `goal`."""
    if goal is None:
        raise InvalidInputError(
            f"{path}: is a rosbag2 recording; rtcli reads it with the goal it ran",
            hint="give the voltages or run file that rtcli export was given: --goal FILE",
        )
    contents = read_mcap(goal)
    data = load_contents(contents)
    profile_text = data.info.profile_text
    if profile_text is None or data.trajectory is None:
        raise InvalidInputError(f"{goal}: holds no profile or path; it is no goal's file")
    from rtcli.io.profile_yaml import parse_profile

    profile = parse_profile(profile_text, f"{goal}:profile.yaml")
    stored = read_stored_control(contents, data.trajectory)
    schedule = Schedule(stored.t, stored.q_d, stored.dq_d, stored.ddq_d, stored.u_stored,
                        stored.parameters, metadata_model_error(data.metadata, goal))  # fmt: skip
    found = recording_of_goal(path, profile, schedule, joint_names)
    return recording_file_data(path, data, found.mapping, found.identifier, found.run)


def recording_file_data(
    path: Path, goal: FileData, mapping: JointMapping, identifier: str, run: RecordedRun
) -> FileData:
    """The recording at `path` of the goal `identifier`, exported from `goal` (a voltages
    or run file's data) with `mapping`: its run (the encoders' errors only, a robot knows
    no true error; the voltages those an ideal amplifier of the efforts' kind applied), no
    parameter history."""
    u = run.u_applied
    zero = np.zeros_like(u)
    record = RunRecord(
        t=run.t,
        q_desired=run.q_desired,
        q_measured=run.q_measured,
        dq_measured=run.dq_measured,
        e=run.e,
        de=run.de,
        u_feedforward=zero,
        u_feedback=zero,
        u_command=u,
        u_applied=u,
    )
    metadata = {key: dict(value) for key, value in goal.metadata.items() if key != "run"}
    metadata[RECORDING] = {
        "goal": identifier,
        "controller": "jtc",
        "effort": str(mapping.effort),
        "turntable_state": str(mapping.turntable_state),
        "table_encoder": "true" if run.table_encoder else "false",
    }
    return dataclasses.replace(
        goal,
        path=path,
        info=dataclasses.replace(goal.info, kind=RECORDING),
        metadata=metadata,
        run=record,
        parameter_t=None,
        parameters=None,
        measured=None,
        wrench=None,
    )
