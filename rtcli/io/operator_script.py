"""Teach sessions on file: operator scripts and force-sensor blocks in, teach files out.

Loading is as strict as the profile loader: unknown or missing keys, wrong types, NaN/inf
and non-physical values are all reported at once, each as ``FILE: key.path: message``; so
are points outside the robot's stroke or angle range and a calibration matrix that cannot
be inverted.

A teach file (kind ``teach``) is also a trajectory file (/trajectory and
/desired/joint_states hold the taught nominal path, so `rtcli feedforward` takes it) with
the session's recording beside it:

| topic | type: what |
|---|---|
| /force_sensor/bridges | rtcli_msgs/msg/BridgeVoltages: the six bridge voltages, V |
| /force_sensor/wrench | geometry_msgs/msg/WrenchStamped (frame force_sensor): the hand's wrench |
| /measured/joint_states | sensor_msgs/msg/JointState [rotation_motor, turntable, arm]: encoders |
| /commanded/joint_states | sensor_msgs/msg/JointState [turntable, arm]: the admittance's output |
| /joint_states | sensor_msgs/msg/JointState [turntable, arm]: the encoders (for the URDF) |

The metadata record ``teach`` says how the session went: touch and release times, the
tared offsets, how many samples the design limits clamped per axis (and when), and how
close the path passes each point. The operator script rides along as ``spec.yaml``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtcli.core.paths.path_limits import PathLimits
from rtcli.core.paths.trajectory import CONTROL_DOF_NAMES, JOINT_NAMES, Trajectory
from rtcli.core.profile import ForceSensor, force_sensor_problems
from rtcli.core.teach.force_sensor import FRAME_ID
from rtcli.core.teach.hand_guiding import OperatorScript, TeachRecord, script_problems
from rtcli.io.mcap import McapOutput
from rtcli.io.robot_description import write_joint_states
from rtcli.io.robot_files import (
    MEASURED,
    SPEC_ATTACHMENT,
    Provenance,
    seconds_to_ns,
    write_provenance,
    write_trajectory,
)
from rtcli.io.ros2_types import BRIDGE_VOLTAGES
from rtcli.io.shipped import check_kind, missing_file_error, resolve
from rtcli.io.strict_yaml import (
    ProfileError,
    load_dataclass,
    parse_yaml,
    read_yaml_file,
    text_digest,
)

BRIDGES_TOPIC = "/force_sensor/bridges"
WRENCH_TOPIC = "/force_sensor/wrench"
COMMANDED = "/commanded/joint_states"


@dataclass(frozen=True)
class LoadedScript:
    """A validated operator script and the text it came from (to attach to outputs)."""

    script: OperatorScript
    source: str
    text: str

    @property
    def digest(self) -> str:
        """sha256 of the YAML text, 'sha256:<hex>'."""
        return text_digest(self.text)


def parse_script(text: str, source: str, limits: PathLimits, sensor: ForceSensor) -> OperatorScript:
    """Validate operator-script text against its schema, the robot's `limits` and the
    `sensor` (its tare time, the guiding's margins); ProfileError lists every problem."""
    data = parse_yaml(text, source)
    check_kind(data, source, "operator script")
    script = load_dataclass(OperatorScript, data, source)
    problems = script_problems(script, limits, sensor)
    if problems:
        raise ProfileError(source, problems)
    return script


def load_script(file: Path, limits: PathLimits, sensor: ForceSensor) -> LoadedScript:
    """Load and validate an operator script file (a shipped one by its bare name)."""
    file = resolve(file, "trajectories")
    text = read_yaml_file(
        file, "operator script", lambda: missing_file_error(file, "operator script")
    )
    return LoadedScript(parse_script(text, str(file), limits, sensor), str(file), text)


def parse_force_sensor(data: Any, source: str, prefix: str = "force_sensor") -> ForceSensor:
    """A `force_sensor` block (parsed YAML mapping) → ForceSensor; ProfileError names every
    problem by its key path under `prefix`."""
    try:
        sensor = load_dataclass(ForceSensor, data, source)
    except ProfileError as exc:
        raise ProfileError(
            source, [(f"{prefix}.{k}" if k else prefix, m) for k, m in exc.problems]
        ) from None
    problems = force_sensor_problems(sensor, prefix)
    if problems:
        raise ProfileError(source, problems)
    return sensor


# --------------------------------------------------------------------------- teach files


def _json(values: NDArray[np.float64]) -> str:
    return json.dumps(np.round(np.asarray(values, dtype=float), 9).tolist())


def clamp_spans(t: NDArray[np.float64], clamped: NDArray[np.bool_]) -> NDArray[np.float64]:
    """(S, 2) start and end times (s) of the runs of samples where `clamped` (N,) holds."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], clamped.astype(np.int8), [0]])))
    starts, ends = edges[::2], edges[1::2] - 1
    return np.column_stack([t[starts], t[ends]]) if starts.size else np.zeros((0, 2))


def teach_record(
    record: TeachRecord, passage: NDArray[np.float64], tolerance: NDArray[np.float64]
) -> dict[str, str]:
    """The ``teach`` metadata record."""
    counts = record.clamped.sum(axis=0)
    return {
        "samples": str(record.t.shape[0]),
        "touch": repr(record.touch),
        "release": repr(record.release),
        "tare_offset": _json(record.offset),
        "clamped": "true" if counts.any() else "false",
        "clamped_samples_turntable": str(int(counts[0])),
        "clamped_samples_arm": str(int(counts[1])),
        "clamped_spans_turntable": _json(clamp_spans(record.t, record.clamped[:, 0])),
        "clamped_spans_arm": _json(clamp_spans(record.t, record.clamped[:, 1])),
        "points": _json(record.points),
        "passage_error": _json(passage),
        "tolerance": _json(tolerance),
    }


def write_teach(
    out: McapOutput,
    provenance: Provenance,
    script_text: str,
    record: TeachRecord,
    trajectory: Trajectory,
    passage: NDArray[np.float64],
    tolerance: NDArray[np.float64],
) -> None:
    """Everything a teach file holds (see the module's docstring)."""
    write_provenance(out, provenance)
    out.add_attachment(SPEC_ATTACHMENT, "application/yaml", script_text.encode())
    out.add_metadata("teach", teach_record(record, passage, tolerance))
    write_trajectory(out, trajectory)
    t_ns = seconds_to_ns(record.t)
    out.write_flat(BRIDGES_TOPIC, BRIDGE_VOLTAGES, t_ns, record.bridges)
    out.write_wrench(WRENCH_TOPIC, t_ns, FRAME_ID, record.wrench[:, :3], record.wrench[:, 3:])
    out.write_joint_states(
        MEASURED,
        t_ns,
        CONTROL_DOF_NAMES,
        position=record.q_measured,
        velocity=record.dq_measured,
    )
    out.write_joint_states(
        COMMANDED, t_ns, JOINT_NAMES, position=record.q_command, velocity=record.dq_command
    )
    write_joint_states(out, t_ns, record.q_measured, record.dq_measured)
