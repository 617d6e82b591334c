"""What rtcli's files hold: trajectory, voltages and run files on top of the MCAP layer.

Every file carries a metadata record ``rtcli`` (version, kind, command, seed, profile
name and digest), a record ``options`` (the command's options) and the profile YAML as
the attachment ``profile.yaml``. Topics (DESIGN.md):

| topic | type | in |
|---|---|---|
| /trajectory | trajectory_msgs/msg/JointTrajectory (one message) | all |
| /desired/joint_states | sensor_msgs/msg/JointState [turntable, arm] | all |
| /desired/control_states | rtcli_msgs/msg/ControlState [φm, φ, x] | voltages, run |
| /stored_voltage | rtcli_msgs/msg/MotorVoltage, the table a replay starts from | voltages, run |
| /control/parameters | rtcli_msgs/msg/ControlParameters, at t=0 and every update | voltages, run |
| /measured/joint_states | sensor_msgs/msg/JointState [rotation_motor, turntable, arm] | run |
| /tracking_error | rtcli_msgs/msg/TrackingError | run |
| /motor/voltage | rtcli_msgs/msg/MotorVoltage | run |

A run file is also a voltages file: its /stored_voltage and its last /control/parameters
are where the adaptation ended, so replaying it continues from there.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rtcli import __version__
from rtcli.core.errors import InvalidInputError
from rtcli.core.seraji import PARAMETER_NAMES
from rtcli.core.trajectory import CONTROL_DOF_NAMES, JOINT_NAMES, Trajectory
from rtcli.io.mcap_file import McapContents, McapOutput
from rtcli.io.profile_yaml import LoadedProfile
from rtcli.io.ros2_types import CONTROL_PARAMETERS, CONTROL_STATE, MOTOR_VOLTAGE, TRACKING_ERROR

Array = NDArray[np.float64]

TRAJECTORY = "/trajectory"
DESIRED = "/desired/joint_states"
CONTROL_STATES = "/desired/control_states"
STORED_VOLTAGE = "/stored_voltage"
PARAMETERS = "/control/parameters"
MEASURED = "/measured/joint_states"
TRACKING = "/tracking_error"
VOLTAGE = "/motor/voltage"

PROFILE_ATTACHMENT = "profile.yaml"
SPEC_ATTACHMENT = "spec.yaml"


def seconds_to_ns(t: Array) -> NDArray[np.int64]:
    """Simulated time in s → log time in ns (rounded to the nanosecond)."""
    return np.round(np.asarray(t) * 1e9).astype(np.int64)


@dataclass(frozen=True)
class Provenance:
    """Where a file came from: its kind, the command line, its options, the seed, the profile."""

    kind: str
    command: str
    options: Mapping[str, str]
    seed: int | None
    profile: LoadedProfile


@dataclass(frozen=True)
class FileInfo:
    """The provenance read back from a file."""

    kind: str
    version: str
    command: str
    options: Mapping[str, str]
    seed: int | None
    profile_name: str
    profile_digest: str
    profile_text: str | None


def write_provenance(out: McapOutput, provenance: Provenance) -> None:
    """The ``rtcli`` and ``options`` metadata records and the profile attachment."""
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


def read_provenance(contents: McapContents) -> FileInfo:
    """The provenance of an rtcli file; a file without it was not written by rtcli."""
    record = contents.metadata.get("rtcli")
    if record is None or "kind" not in record:
        raise InvalidInputError(
            f"{contents.path}: not an rtcli file (no 'rtcli' metadata record)",
            hint="rtcli reads the files that its own commands write",
        )
    attachment = contents.attachments.get(PROFILE_ATTACHMENT)
    seed = record.get("seed", "")
    return FileInfo(
        kind=record["kind"],
        version=record.get("version", ""),
        command=record.get("command", ""),
        options=dict(contents.metadata.get("options", {})),
        seed=int(seed) if seed else None,
        profile_name=record.get("profile", ""),
        profile_digest=record.get("profile_digest", ""),
        profile_text=attachment.data.decode("utf-8") if attachment is not None else None,
    )


def _spans(values: Array) -> str:
    return json.dumps([[round(float(a), 9), round(float(b), 9)] for a, b in values])


def _read_spans(text: str, what: str, path: Path) -> Array:
    try:
        data = np.array(json.loads(text), dtype=float).reshape(-1, 2)
    except (ValueError, TypeError) as exc:
        raise InvalidInputError(
            f"{path}: metadata 'path.{what}' is not a list of spans: {exc}"
        ) from None
    return data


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
            "segments": _spans(trajectory.segments),
            "waves": _spans(trajectory.waves),
        },
    )


def read_trajectory(contents: McapContents) -> Trajectory:
    """The path of any rtcli file that holds /trajectory."""
    jt = contents.joint_trajectory(TRAJECTORY)
    if tuple(jt.joint_names) != JOINT_NAMES:
        raise InvalidInputError(
            f"{contents.path}: /trajectory has joints {list(jt.joint_names)}, "
            f"expected {list(JOINT_NAMES)}"
        )
    t = jt.time_from_start
    if t.shape[0] < 3 or not np.all(np.diff(t) > 0.0):
        raise InvalidInputError(
            f"{contents.path}: /trajectory needs at least 3 points at increasing times"
        )
    spans = contents.metadata.get("path", {})
    segments = _read_spans(spans.get("segments", "[]"), "segments", contents.path)
    waves = _read_spans(spans.get("waves", "[]"), "waves", contents.path)
    return Trajectory(
        t=t - t[0],
        q=np.asarray(jt.positions, dtype=float),
        dq=np.asarray(jt.velocities, dtype=float),
        ddq=np.asarray(jt.accelerations, dtype=float),
        segments=segments,
        waves=waves,
    )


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


def read_stored_control(contents: McapContents) -> StoredControl:
    """The desired states, stored voltages and latest parameters of a voltages or run file."""
    for topic in (CONTROL_STATES, STORED_VOLTAGE, PARAMETERS):
        if not contents.has_topic(topic):
            raise InvalidInputError(
                f"{contents.path}: has no {topic}; it is not a voltages or run file",
                hint="make one with `rtcli feedforward TRAJECTORY.mcap -o VOLTAGES.mcap`",
            )
    states = contents.flat(CONTROL_STATES, CONTROL_STATE)
    stored = contents.flat(STORED_VOLTAGE, MOTOR_VOLTAGE)
    params = contents.flat(PARAMETERS, CONTROL_PARAMETERS)
    names = CONTROL_DOF_NAMES
    q_d = np.column_stack([states.values[n] for n in names])
    dq_d = np.column_stack([states.values[f"{n}_velocity"] for n in names])
    ddq_d = np.column_stack([states.values[f"{n}_acceleration"] for n in names])
    u = np.column_stack([stored.values["rotation_feedforward"], stored.values["arm_feedforward"]])
    if not np.array_equal(states.t_ns, stored.t_ns):
        raise InvalidInputError(
            f"{contents.path}: /desired/control_states and /stored_voltage are sampled differently"
        )
    if params.t_ns.shape[0] == 0:
        raise InvalidInputError(f"{contents.path}: /control/parameters holds no message")
    theta = np.array([params.values[name][-1] for name in PARAMETER_NAMES])
    return StoredControl(states.t, q_d, dq_d, ddq_d, u, theta)


@dataclass(frozen=True)
class RunRecord:
    """The per-sample signals of a run, (K, 3) of [φm, φ, x] or (K, 2) of [rotation, arm]."""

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


def write_run(out: McapOutput, run: RunRecord) -> None:
    """/measured/joint_states, /tracking_error and /motor/voltage."""
    t_ns = seconds_to_ns(run.t)
    out.write_joint_states(
        MEASURED,
        t_ns,
        CONTROL_DOF_NAMES,
        position=run.q_measured,
        velocity=run.dq_measured,
    )
    names = CONTROL_DOF_NAMES
    errors = {n: run.e[:, i] for i, n in enumerate(names)}
    errors |= {f"{n}_velocity": run.de[:, i] for i, n in enumerate(names)}
    out.write_flat(TRACKING, TRACKING_ERROR, t_ns, errors)
    out.write_flat(
        VOLTAGE,
        MOTOR_VOLTAGE,
        t_ns,
        _motor_voltage_values(run.u_feedforward, run.u_feedback, run.u_command, run.u_applied),
    )


def read_run(contents: McapContents) -> RunRecord:
    """The per-sample signals of a run file."""
    if not contents.has_topic(TRACKING):
        raise InvalidInputError(
            f"{contents.path}: has no {TRACKING}; it is not a run file",
            hint="make one with `rtcli replay VOLTAGES.mcap -o RUN.mcap`",
        )
    errors = contents.flat(TRACKING, TRACKING_ERROR)
    measured = contents.joint_states(MEASURED)
    volts = contents.flat(VOLTAGE, MOTOR_VOLTAGE).values
    states = contents.flat(CONTROL_STATES, CONTROL_STATE)
    names = CONTROL_DOF_NAMES
    k = errors.t_ns.shape[0]
    q_desired = np.column_stack([states.values[n][:k] for n in names])

    def pair(kind: str) -> Array:
        return np.column_stack([volts[f"rotation_{kind}"], volts[f"arm_{kind}"]])

    return RunRecord(
        t=errors.t,
        q_desired=q_desired,
        q_measured=np.asarray(measured.position),
        dq_measured=np.asarray(measured.velocity),
        e=np.column_stack([errors.values[n] for n in names]),
        de=np.column_stack([errors.values[f"{n}_velocity"] for n in names]),
        u_feedforward=pair("feedforward"),
        u_feedback=pair("feedback"),
        u_command=pair("command"),
        u_applied=pair("applied"),
    )
