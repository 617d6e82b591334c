"""What rtcli's files hold: trajectory, voltages and run files on top of the MCAP layer.

Every file carries a metadata record ``rtcli`` (version, kind, command, seed, profile
name and digest), a record ``options`` (the command's options) and the profile YAML as
the attachment ``profile.yaml``. Topics (DESIGN.md; the robot: `rtcli.io.robot_description`):

| topic | type | in |
|---|---|---|
| /robot_description | std_msgs/msg/String: the URDF, latched | all |
| /joint_states | sensor_msgs/msg/JointState [turntable, arm]: the encoders | run, teach |
| /trajectory | trajectory_msgs/msg/JointTrajectory (one message) | all |
| /desired/joint_states | sensor_msgs/msg/JointState [turntable, arm] | all |
| /desired/control_states | rtcli_msgs/msg/ControlState [φm, φ, x] | voltages, run |
| /stored_voltage | rtcli_msgs/msg/MotorVoltage, the table a replay starts from | voltages, run |
| /control/parameters | rtcli_msgs/msg/ControlParameters, at t=0 and every update | voltages, run |
| /measured/joint_states | sensor_msgs/msg/JointState [rotation_motor, turntable, arm] | run |
| /tracking_error | rtcli_msgs/msg/TrackingError | run |
| /tracking_error/true | rtcli_msgs/msg/TrackingError | run (simulated: the true error) |
| /motor/voltage | rtcli_msgs/msg/MotorVoltage | run |

A run file is also a voltages file: its /stored_voltage and its last /control/parameters
are where the adaptation ended, so replaying it continues from there.

Everything read back is validated as strictly as a YAML input (a file is untrusted, one
rtcli wrote included): metadata values parsed with errors naming the record and the key;
attachments decoded as UTF-8 within the YAML size limit, the profile checked against its
recorded digest; every topic finite, sampled on one uniform grid, the topics of a path
consistent with each other, the path within the design limits of the profile. What fails
is an InvalidInputError (exit 1), never a traceback and never a "divergence".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rtcli import __version__
from rtcli.core.arrays import Array
from rtcli.core.control.model_error import ModelError, ModelErrorSyntaxError, parse_model_error
from rtcli.core.control.parameters import PARAMETER_NAMES, parameter_problems
from rtcli.core.errors import InvalidInputError, LimitViolation
from rtcli.core.paths.path_limits import PathLimits, sampled_limit_violations
from rtcli.core.paths.trajectory import CONTROL_DOF_NAMES, JOINT_NAMES, Trajectory
from rtcli.io.mcap import NS_PER_S, FlatSeries, McapContents, McapOutput
from rtcli.io.path_spans import read_spans, spans_text
from rtcli.io.profile_yaml import LoadedProfile
from rtcli.io.robot_description import write_joint_states, write_robot_description
from rtcli.io.ros2_types import CONTROL_PARAMETERS, CONTROL_STATE, MOTOR_VOLTAGE, TRACKING_ERROR
from rtcli.io.strict_yaml import text_digest, yaml_text

TRAJECTORY = "/trajectory"
DESIRED = "/desired/joint_states"
CONTROL_STATES = "/desired/control_states"
STORED_VOLTAGE = "/stored_voltage"
PARAMETERS = "/control/parameters"
MEASURED = "/measured/joint_states"
TRACKING = "/tracking_error"
TRUE_TRACKING = "/tracking_error/true"
"""The true tracking error q_d − q of a simulated run (what the encoders cannot show)."""
VOLTAGE = "/motor/voltage"

PROFILE_ATTACHMENT = "profile.yaml"
SPEC_ATTACHMENT = "spec.yaml"


def seconds_to_ns(t: Array) -> NDArray[np.int64]:
    """Simulated time in s → log time in ns (rounded to the nanosecond)."""
    return np.round(np.asarray(t) * 1e9).astype(np.int64)


def as_stored(trajectory: Trajectory) -> Trajectory:
    """The path as a file holds it and gives it back: its times in whole ns (the rest is
    stored exactly). A path in memory made so is followed to the last bit as its file is."""
    t = seconds_to_ns(trajectory.t) / NS_PER_S
    return trajectory if np.array_equal(t, trajectory.t) else replace(trajectory, t=t)


@dataclass(frozen=True)
class Provenance:
    """Where a file came from: its kind, the command line, its options, the seed, the
    profile; and the payload (kg) its /robot_description shows."""

    kind: str
    command: str
    options: Mapping[str, str]
    seed: int | None
    profile: LoadedProfile
    load: float = 0.0


@dataclass(frozen=True)
class FileInfo:
    """The provenance read back from a file (`profile_text` checked against its digest)."""

    kind: str
    version: str
    command: str
    options: Mapping[str, str]
    seed: int | None
    profile_name: str
    profile_digest: str
    profile_text: str | None


def write_provenance(out: McapOutput, provenance: Provenance) -> None:
    """The ``rtcli`` and ``options`` metadata records, the profile attachment and the
    robot on /robot_description."""
    out.add_metadata(
        "rtcli",
        {
            "version": __version__,
            "kind": provenance.kind,
            "command": provenance.command,
            "seed": "" if provenance.seed is None else str(provenance.seed),
            "profile": provenance.profile.profile.name,
            "profile_digest": provenance.profile.digest,
        },
    )
    out.add_metadata("options", dict(provenance.options))
    out.add_attachment(PROFILE_ATTACHMENT, "application/yaml", provenance.profile.text.encode())
    write_robot_description(out, provenance.profile.profile, provenance.load)


def _shown(text: str) -> str:
    return repr(text if len(text) <= 40 else text[:37] + "...")


Metadata = Mapping[str, Mapping[str, str]]


def metadata_number(
    metadata: Metadata, source: Path, record: str, key: str, kind: type[float] | type[int]
) -> float | int | None:
    """A finite number (or an integer) of a metadata record of the file `source`; None when
    absent or empty."""
    text = metadata.get(record, {}).get(key, "")
    if text == "":
        return None
    try:
        value = kind(text) if len(text) <= 40 else None
    except ValueError:
        value = None
    if value is None or not math.isfinite(value):
        expected = "an integer" if kind is int else "a finite number"
        raise InvalidInputError(
            f"{source}: metadata '{record}.{key}' = {_shown(text)} is not {expected}"
        )
    return value


def metadata_model_error(metadata: Metadata, source: Path) -> ModelError:
    """The control model's error of a file's ``feedforward`` record (a number, or the
    groups' text form, `rtcli.core.control.model_error`); exact when absent."""
    text = metadata.get("feedforward", {}).get("model_error", "")
    if text == "":
        return ModelError()
    try:
        error = parse_model_error(text) if len(text) <= 200 else None
    except ModelErrorSyntaxError:
        error = None
    if error is None or error.problems():
        raise InvalidInputError(
            f"{source}: metadata 'feedforward.model_error' = {_shown(text)} is not a model "
            "error (F, or GROUP=F items separated by commas)"
        )
    return error


def metadata_flag(metadata: Metadata, source: Path, record: str, key: str) -> bool | None:
    """A true/false of a metadata record of the file `source`; None when absent or empty."""
    text = metadata.get(record, {}).get(key, "")
    if text == "":
        return None
    if text.lower() not in ("true", "false"):
        raise InvalidInputError(
            f"{source}: metadata '{record}.{key}' = {_shown(text)} is not true or false"
        )
    return text.lower() == "true"


def attachment_text(contents: McapContents, name: str) -> str | None:
    """A YAML attachment as text (UTF-8, within the YAML size limit); None when absent."""
    attachment = contents.attachments.get(name)
    if attachment is None:
        return None
    return yaml_text(attachment.data, f"{contents.path}: attachment {name}", "YAML")


def read_provenance(contents: McapContents) -> FileInfo:
    """The provenance of an rtcli file; a file without it was not written by rtcli, and one
    whose attached profile no longer matches its recorded digest was altered since."""
    record = contents.metadata.get("rtcli")
    if record is None or not record.get("kind"):
        raise InvalidInputError(
            f"{contents.path}: not an rtcli file (no 'rtcli' metadata record)",
            hint="rtcli reads the files that its own commands write",
        )
    seed = metadata_number(contents.metadata, contents.path, "rtcli", "seed", int)
    if seed is not None and seed < 0:
        raise InvalidInputError(f"{contents.path}: metadata 'rtcli.seed' = {seed} is negative")
    text = attachment_text(contents, PROFILE_ATTACHMENT)
    digest = record.get("profile_digest", "")
    if text is not None and digest and text_digest(text) != digest:
        raise InvalidInputError(
            f"{contents.path}: the attached {PROFILE_ATTACHMENT} does not match the recorded "
            f"profile_digest ({digest[:19]}…): the file was altered after rtcli wrote it",
            hint="recreate the file with the rtcli command that made it",
        )
    return FileInfo(
        kind=record["kind"],
        version=record.get("version", ""),
        command=record.get("command", ""),
        options=dict(contents.metadata.get("options", {})),
        seed=int(seed) if seed is not None else None,
        profile_name=record.get("profile", ""),
        profile_digest=digest,
        profile_text=text,
    )


@dataclass(frozen=True)
class RunState:
    """What the ``run`` record says of a run file: its generation (0 for a file that is no
    run), whether it diverged, and when (s), on which axis and why."""

    generation: int
    diverged: bool
    diverged_time: float | None
    diverged_axis: str | None = None
    diverged_reason: str | None = None


DIVERGED_AXES = ("rotation_motor", "turntable", "arm")
"""The axes a run's divergence is named by (of the state, or of the motor's voltage)."""


def read_run_state(contents: McapContents) -> RunState:
    """The generation and divergence of a file's ``run`` record, validated: a run that
    diverged says when (within its path), on which axis and why, and holds fewer samples
    than its path (it stopped there)."""
    meta, path = contents.metadata, contents.path
    generation = metadata_number(meta, path, "run", "generation", int)
    if generation is not None and generation < 0:
        raise InvalidInputError(
            f"{contents.path}: metadata 'run.generation' = {generation} is negative"
        )
    diverged = metadata_flag(meta, path, "run", "diverged") is True
    diverged_time = metadata_number(meta, path, "run", "diverged_time", float)
    record = meta.get("run", {})
    state = RunState(
        generation=int(generation or 0),
        diverged=diverged,
        diverged_time=None if diverged_time is None else float(diverged_time),
        diverged_axis=record.get("diverged_axis") or None,
        diverged_reason=record.get("diverged_reason") or None,
    )
    if diverged:
        _check_divergence(contents, state)
    return state


def _check_divergence(contents: McapContents, state: RunState) -> None:
    """A diverged run's record is whole and agrees with its samples."""
    missing = [
        key
        for key, value in (("diverged_time", state.diverged_time),
                           ("diverged_axis", state.diverged_axis),
                           ("diverged_reason", state.diverged_reason))
        if value is None
    ]  # fmt: skip
    problem = None
    if missing:
        problem = f"but gives no {', '.join(missing)}"
    elif state.diverged_axis not in DIVERGED_AXES:
        problem = f"on an unknown axis {_shown(str(state.diverged_axis))!r}"
    else:
        counts = {t.topic: t.count for t in contents.topics}
        run, path = counts.get(TRACKING), counts.get(CONTROL_STATES)
        if run is not None and path is not None and run >= path:
            problem = f"yet it holds every sample of its path ({run:,})"
    if problem is not None:
        raise InvalidInputError(
            f"{contents.path}: metadata 'run.diverged' says the run diverged, {problem}",
            hint="a run that rtcli wrote says where it diverged: the file was altered or damaged",
        )


def write_trajectory(out: McapOutput, trajectory: Trajectory) -> None:
    """/trajectory (one JointTrajectory), /desired/joint_states, and the path's spans."""
    t_ns = seconds_to_ns(trajectory.t)
    out.write_joint_trajectory(
        TRAJECTORY,
        0,
        JOINT_NAMES,
        time_from_start=trajectory.t,
        positions=trajectory.q,
        velocities=trajectory.dq,
        accelerations=trajectory.ddq,
    )
    out.write_joint_states(
        DESIRED, t_ns, JOINT_NAMES, position=trajectory.q, velocity=trajectory.dq
    )
    out.add_metadata(
        "path",
        {
            "samples": str(trajectory.samples),
            "duration": repr(trajectory.duration),
            "segments": spans_text(trajectory.segments),
            "waves": spans_text(trajectory.waves),
        },
    )


def _finite(contents: McapContents, topic: str, values: Array) -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        k = int(np.argmax(bad.reshape(bad.shape[0], -1).any(axis=1)))
        raise InvalidInputError(
            f"{contents.path}: {topic} holds a value that is not finite (NaN or ±inf) at "
            f"sample {k}",
            hint="a file that rtcli wrote holds finite numbers: it was altered or damaged",
        )


PATH_TOLERANCE = 1e-9
"""Relative difference between the desired states' [φ, x] and the path's (they are the same
samples, whatever arithmetic the feedforward did on them)."""

TIME_GRID_TOLERANCE_NS = 2
"""ns: how far a sample's time may lie from its uniform grid (times are stored rounded)."""


def _uniform(contents: McapContents, topic: str, t_ns: NDArray[np.int64]) -> None:
    """Times that start at 0 and rise by one sample time each, to the ns."""
    if t_ns.shape[0] < 3:
        raise InvalidInputError(
            f"{contents.path}: {topic} holds {t_ns.shape[0]} samples; a path needs at least 3"
        )
    step = (t_ns[-1] - t_ns[0]) / (t_ns.shape[0] - 1)
    grid = t_ns[0] + np.round(step * np.arange(t_ns.shape[0])).astype(np.int64)
    off = np.abs(t_ns - grid) > TIME_GRID_TOLERANCE_NS
    if t_ns[0] != 0 or step <= 0 or off.any():
        k = int(np.argmax(off)) if off.any() else 0
        raise InvalidInputError(
            f"{contents.path}: {topic} is not sampled on a uniform grid from t = 0 "
            f"(sample {k} at {int(t_ns[k])} ns)"
        )


def read_trajectory(contents: McapContents, limits: PathLimits | None = None) -> Trajectory:
    """The path of any rtcli file that holds /trajectory: finite, on a uniform grid from 0,
    its spans finite, and within `limits` (the design limits of the file's profile) if
    given."""
    jt = contents.joint_trajectory(TRAJECTORY)
    if tuple(jt.joint_names) != JOINT_NAMES:
        raise InvalidInputError(
            f"{contents.path}: /trajectory has joints {list(jt.joint_names)[:4]}, "
            f"expected {list(JOINT_NAMES)}"
        )
    _uniform(contents, TRAJECTORY, jt.time_from_start_ns)
    for values in (jt.positions, jt.velocities, jt.accelerations):
        if values.shape[1] != len(JOINT_NAMES):
            raise InvalidInputError(
                f"{contents.path}: /trajectory points need positions, velocities and "
                "accelerations of both joints"
            )
        _finite(contents, TRAJECTORY, values)
    spans = contents.metadata.get("path", {})
    t = jt.time_from_start
    segments = read_spans(spans.get("segments", "[]"), "segments", contents.path, t)
    waves = read_spans(spans.get("waves", "[]"), "waves", contents.path, t)
    trajectory = Trajectory(
        t=t,
        q=np.asarray(jt.positions, dtype=float),
        dq=np.asarray(jt.velocities, dtype=float),
        ddq=np.asarray(jt.accelerations, dtype=float),
        segments=segments,
        waves=waves,
    )
    if limits is not None:
        violations = sampled_limit_violations(
            trajectory.t, trajectory.q, trajectory.dq, trajectory.ddq, limits
        )
        if violations:
            raise LimitViolation(
                f"{contents.path}: /trajectory breaks the design limits of its profile: "
                + "; ".join(violations),
                hint="a path that rtcli wrote keeps them: the file was altered or damaged",
            )
    return trajectory


@dataclass(frozen=True)
class StoredControl:
    """What a replay starts from (a voltages or run file), sampled at t (N,):
    q_d, dq_d, ddq_d (N, 3) of [φm, φ, x]; u_stored (N, 2) V; parameters (17,)."""

    t: Array
    q_d: Array
    dq_d: Array
    ddq_d: Array
    u_stored: Array
    parameters: Array


def _motor_voltage_values(
    feedforward: Array, feedback: Array, command: Array, applied: Array
) -> dict[str, Array]:
    return {
        "rotation_feedforward": feedforward[:, 0],
        "rotation_feedback": feedback[:, 0],
        "rotation_command": command[:, 0],
        "rotation_applied": applied[:, 0],
        "arm_feedforward": feedforward[:, 1],
        "arm_feedback": feedback[:, 1],
        "arm_command": command[:, 1],
        "arm_applied": applied[:, 1],
        "rotation_saturated": (applied[:, 0] != command[:, 0]).astype(float),
        "arm_saturated": (applied[:, 1] != command[:, 1]).astype(float),
    }


def write_stored_control(
    out: McapOutput,
    stored: StoredControl,
    voltage_limit: Array,
    parameter_times: Array | None = None,
    parameter_history: Array | None = None,
) -> None:
    """/desired/control_states, /stored_voltage and /control/parameters (the history of
    updates, or the single set at t = 0)."""
    t_ns = seconds_to_ns(stored.t)
    names = CONTROL_DOF_NAMES
    state = {n: stored.q_d[:, i] for i, n in enumerate(names)}
    state |= {f"{n}_velocity": stored.dq_d[:, i] for i, n in enumerate(names)}
    state |= {f"{n}_acceleration": stored.ddq_d[:, i] for i, n in enumerate(names)}
    out.write_flat(CONTROL_STATES, CONTROL_STATE, t_ns, state)
    u = stored.u_stored
    applied = np.clip(u, -voltage_limit, voltage_limit)
    out.write_flat(
        STORED_VOLTAGE, MOTOR_VOLTAGE, t_ns, _motor_voltage_values(u, 0.0 * u, u, applied)
    )
    if parameter_history is None or parameter_times is None:
        parameter_times = np.zeros(1)
        parameter_history = stored.parameters[None, :]
    out.write_flat(
        PARAMETERS,
        CONTROL_PARAMETERS,
        seconds_to_ns(parameter_times),
        {name: parameter_history[:, i] for i, name in enumerate(PARAMETER_NAMES)},
    )


def read_stored_control(
    contents: McapContents, trajectory: Trajectory | None = None, max_load: float | None = None
) -> StoredControl:
    """The desired states, stored voltages and latest parameters of a voltages or run file:
    finite, the states and the voltages on one uniform grid from 0 and, given the file's
    `trajectory`, at its times and on its path; given the arm's rated load (kg), the
    parameters inside their physical bounds (`seraji.parameter_problems`)."""
    for topic in (CONTROL_STATES, STORED_VOLTAGE, PARAMETERS):
        if not contents.has_topic(topic):
            raise InvalidInputError(
                f"{contents.path}: has no {topic}; it is not a voltages or run file",
                hint="make one with `rtcli feedforward TRAJECTORY.mcap -o VOLTAGES.mcap`",
            )
    states = contents.flat(CONTROL_STATES, CONTROL_STATE)
    stored = contents.flat(STORED_VOLTAGE, MOTOR_VOLTAGE)
    params = contents.flat(PARAMETERS, CONTROL_PARAMETERS)
    if not np.array_equal(states.t_ns, stored.t_ns):
        raise InvalidInputError(
            f"{contents.path}: /desired/control_states and /stored_voltage are sampled "
            f"differently ({states.t_ns.shape[0]} and {stored.t_ns.shape[0]} samples)"
        )
    _uniform(contents, CONTROL_STATES, states.t_ns)
    names = CONTROL_DOF_NAMES
    q_d = np.column_stack([states.values[n] for n in names])
    dq_d = np.column_stack([states.values[f"{n}_velocity"] for n in names])
    ddq_d = np.column_stack([states.values[f"{n}_acceleration"] for n in names])
    u = np.column_stack([stored.values["rotation_feedforward"], stored.values["arm_feedforward"]])
    for topic, values in ((CONTROL_STATES, np.hstack([q_d, dq_d, ddq_d])), (STORED_VOLTAGE, u)):
        _finite(contents, topic, values)
    if params.t_ns.shape[0] == 0:
        raise InvalidInputError(f"{contents.path}: /control/parameters holds no message")
    theta = np.array([params.values[name][-1] for name in PARAMETER_NAMES])
    _finite(contents, PARAMETERS, theta[None, :])
    problems = [] if max_load is None else parameter_problems(theta, max_load)
    if problems:
        raise InvalidInputError(
            f"{contents.path}: {PARAMETERS}: {problems[0]}"
            + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""),
            hint="a table rtcli wrote keeps its parameters inside these bounds",
        )
    if trajectory is not None:
        if not np.array_equal(states.t_ns, seconds_to_ns(trajectory.t)):
            raise InvalidInputError(
                f"{contents.path}: /desired/control_states has {states.t_ns.shape[0]} samples, "
                f"/trajectory {trajectory.samples}: they must be sampled alike"
            )
        off = np.abs(q_d[:, 1:] - trajectory.q) > PATH_TOLERANCE * (1.0 + np.abs(trajectory.q))
        if off.any():
            k = int(np.argmax(off.any(axis=1)))
            raise InvalidInputError(
                f"{contents.path}: /desired/control_states does not follow /trajectory "
                f"(from sample {k} on)"
            )
    return StoredControl(states.t, q_d, dq_d, ddq_d, u, theta)


@dataclass(frozen=True)
class RunRecord:
    """The per-sample signals of a run, (K, 3) of [φm, φ, x] or (K, 2) of [rotation, arm]:
    e, de what the encoders (and the tacho) show; e_true, de_true the true error of a
    simulated run (None where the file holds none: a real robot's recording)."""

    t: Array
    q_desired: Array
    q_measured: Array
    dq_measured: Array
    e: Array
    de: Array
    u_feedforward: Array
    u_feedback: Array
    u_command: Array
    u_applied: Array
    e_true: Array | None = None
    de_true: Array | None = None


def _error_values(e: Array, de: Array) -> dict[str, Array]:
    names = CONTROL_DOF_NAMES
    return {n: e[:, i] for i, n in enumerate(names)} | {
        f"{n}_velocity": de[:, i] for i, n in enumerate(names)
    }


def write_run(out: McapOutput, run: RunRecord) -> None:
    """/measured/joint_states (and of the URDF's joints /joint_states), /tracking_error
    (/tracking_error/true) and /motor/voltage."""
    t_ns = seconds_to_ns(run.t)
    out.write_joint_states(
        MEASURED,
        t_ns,
        CONTROL_DOF_NAMES,
        position=run.q_measured,
        velocity=run.dq_measured,
    )
    write_joint_states(out, t_ns, run.q_measured, run.dq_measured)
    out.write_flat(TRACKING, TRACKING_ERROR, t_ns, _error_values(run.e, run.de))
    if run.e_true is not None and run.de_true is not None:
        out.write_flat(TRUE_TRACKING, TRACKING_ERROR, t_ns, _error_values(run.e_true, run.de_true))
    out.write_flat(
        VOLTAGE,
        MOTOR_VOLTAGE,
        t_ns,
        _motor_voltage_values(run.u_feedforward, run.u_feedback, run.u_command, run.u_applied),
    )


def read_run(contents: McapContents) -> RunRecord:
    """The per-sample signals of a run file: its topics alike sampled, at most as many
    samples as the desired states (a diverged run stops early)."""
    if not contents.has_topic(TRACKING):
        raise InvalidInputError(
            f"{contents.path}: has no {TRACKING}; it is not a run file",
            hint="make one with `rtcli replay VOLTAGES.mcap -o RUN.mcap`",
        )
    errors = contents.flat(TRACKING, TRACKING_ERROR)
    measured = contents.joint_states(MEASURED)
    volts_series = contents.flat(VOLTAGE, MOTOR_VOLTAGE)
    states = contents.flat(CONTROL_STATES, CONTROL_STATE)
    truth = (
        contents.flat(TRUE_TRACKING, TRACKING_ERROR) if contents.has_topic(TRUE_TRACKING) else None
    )
    k = errors.t_ns.shape[0]
    timed = [(MEASURED, measured.t_ns), (VOLTAGE, volts_series.t_ns)]
    if truth is not None:
        timed.append((TRUE_TRACKING, truth.t_ns))
    for topic, t_ns in timed:
        if not np.array_equal(t_ns, errors.t_ns):
            raise InvalidInputError(
                f"{contents.path}: {topic} and {TRACKING} are sampled differently "
                f"({t_ns.shape[0]} and {k} samples)"
            )
    same_clock = k <= states.t_ns.shape[0] and np.array_equal(states.t_ns[:k], errors.t_ns)
    other_clock = (  # a joint_trajectory_controller's: its own ticks within the path's time
        k > 0
        and bool(np.all(np.diff(errors.t_ns) > 0))
        and states.t_ns[0] <= errors.t_ns[0]
        and errors.t_ns[-1] <= states.t_ns[-1]
    )
    if not (same_clock or other_clock):
        raise InvalidInputError(
            f"{contents.path}: {TRACKING} is neither sampled like /desired/control_states "
            "nor within its times"
        )
    if measured.names != CONTROL_DOF_NAMES:
        raise InvalidInputError(
            f"{contents.path}: {MEASURED} has joints {list(measured.names)[:4]}, expected "
            f"{list(CONTROL_DOF_NAMES)}"
        )
    names = CONTROL_DOF_NAMES
    volts = volts_series.values
    if same_clock:
        q_desired = np.column_stack([states.values[n][:k] for n in names])
    else:
        q_desired = np.column_stack(
            [np.interp(errors.t_ns, states.t_ns, states.values[n]) for n in names]
        )

    def pair(kind: str) -> Array:
        return np.column_stack([volts[f"rotation_{kind}"], volts[f"arm_{kind}"]])

    def columns(series: FlatSeries, suffix: str) -> Array:
        return np.column_stack([series.values[f"{n}{suffix}"] for n in names])

    for series, topic in ((errors, TRACKING), (truth, TRUE_TRACKING)):
        if series is not None:
            _finite(contents, topic, np.hstack([columns(series, ""), columns(series, "_velocity")]))
    return RunRecord(
        t=errors.t,
        q_desired=q_desired,
        q_measured=np.asarray(measured.position),
        dq_measured=np.asarray(measured.velocity),
        e=columns(errors, ""),
        de=columns(errors, "_velocity"),
        u_feedforward=pair("feedforward"),
        u_feedback=pair("feedback"),
        u_command=pair("command"),
        u_applied=pair("applied"),
        e_true=None if truth is None else columns(truth, ""),
        de_true=None if truth is None else columns(truth, "_velocity"),
    )
