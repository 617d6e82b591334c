"""A recording of a goal's run on a real robot, read back (`read_recording`): a rosbag2
bag folder (``metadata.yaml`` and its ``.mcap``) or the ``.mcap`` alone, as
``ros2 bag record -s mcap`` (Humble on) or `rosbags` write them.

What it reads: sensor_msgs/msg/JointState on /joint_states (the joints in any order, with
other joints beside them, among them ``table_encoder``, the table's own encoder); if
recorded, the goal on /<controller>/joint_trajectory (one trajectory_msgs/msg/
JointTrajectory, its log time kept) and control_msgs/msg/JointTrajectoryControllerState on
/<controller>/controller_state (Humble's fields ``desired``/``actual`` or Iron's
``reference``/``feedback``/``output``); the bag's ``custom_data`` (from metadata.yaml, or
from the ``.mcap``'s own ``rosbag2`` metadata record). Messages are decoded with the
schemas the file carries, by rtcli's own CDR code.

Everything is checked before it is used, each refusal one ``Error:`` line naming what is
wrong: the file's size, the message counts and sizes before anything is decoded
(`rtcli.core.limits`), then the joints, the stamps (`recording_checks`), the values.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Array
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import MAX_RECORDED_JOINTS, MAX_RECORDING_BYTES, MAX_SAMPLES
from rtcli.core.ros2_control import recording_checks as checks
from rtcli.core.ros2_control.goal import ControllerStates, Goal, Recording
from rtcli.core.ros2_control.joint_mapping import TABLE_ENCODER
from rtcli.io.cdr import CdrError, Columns, decode
from rtcli.io.mcap import McapContents, read_mcap
from rtcli.io.ros2_types import joint_state_layout
from rtcli.io.ros2msg import SchemaError, parse_schema
from rtcli.io.rosbag2.metadata import METADATA_FILE, BagMetadata, parse_metadata, read_metadata

JOINT_STATES = "/joint_states"
JOINT_STATE = "sensor_msgs/msg/JointState"
TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
CONTROLLER_STATE = "control_msgs/msg/JointTrajectoryControllerState"
MAX_STATE_BYTES = 64 * MAX_RECORDED_JOINTS * 8
"""Bytes of one JointState or controller state message: what `MAX_RECORDED_JOINTS` joints
with long names take, and more."""


def _bag_file(path: Path) -> tuple[Path, BagMetadata | None]:
    """The .mcap of a bag folder (with its metadata) or the .mcap given."""
    if path.is_dir():
        if not (path / METADATA_FILE).is_file():
            raise InvalidInputError(
                f"{path}: not a rosbag2 bag (a folder without {METADATA_FILE})",
                hint="give the bag's .mcap file, or rebuild the metadata with "
                f"`ros2 bag reindex {path} -s mcap`",
            )
        meta = read_metadata(path)
        source = path / METADATA_FILE
        if meta.storage_identifier != "mcap":
            raise InvalidInputError(
                f"{source}: storage {meta.storage_identifier!r}; rtcli reads MCAP bags",
                hint="record with `ros2 bag record -s mcap`, or `ros2 bag convert` this one",
            )
        if meta.compression_mode.lower() not in ("", "none"):
            raise InvalidInputError(
                f"{source}: compressed by rosbag2 ({meta.compression_mode}, "
                f"{meta.compression_format}); rtcli reads uncompressed bags",
                hint="decompress it with `ros2 bag convert`",
            )
        if len(meta.relative_file_paths) != 1:
            raise InvalidInputError(
                f"{source}: the bag is split into {len(meta.relative_file_paths)} files; "
                "rtcli reads a recording of one file",
                hint="record without --max-bag-size or --max-bag-duration",
            )
        return path / meta.relative_file_paths[0], meta
    if not path.exists():
        raise InvalidInputError(f"{path}: no such bag folder or MCAP file")
    return path, None


def storage_file(path: Path) -> Path:
    """The .mcap of a bag folder (its metadata.yaml's one file), or `path` itself."""
    return _bag_file(Path(path))[0] if Path(path).is_dir() else Path(path)


def _read(file: Path) -> McapContents:
    try:
        size = os.stat(file).st_size
    except OSError as error:
        raise InvalidInputError(f"{file}: cannot read: {error.strerror or error}") from None
    if size > MAX_RECORDING_BYTES:
        raise InvalidInputError(
            f"{file}: {size:,} bytes, more than MAX_RECORDING_BYTES = {MAX_RECORDING_BYTES:,}",
            hint="record shorter runs; the limit is fixed in rtcli/core/limits.py",
        )
    return read_mcap(file, known_types_only=False)


def _embedded_metadata(contents: McapContents) -> BagMetadata | None:
    text = contents.metadata.get("rosbag2", {}).get("serialized_metadata", "")
    if not text:
        return None
    return parse_metadata(text, f"{contents.path}: metadata rosbag2", wrapped=False)


def _check_counts(contents: McapContents, meta: BagMetadata, source: Path) -> None:
    """The bag's metadata counts the messages its file holds."""
    held = {t.topic: t.count for t in contents.topics}
    for topic in meta.topics:
        if held.get(topic.name, 0) != topic.message_count:
            raise InvalidInputError(
                f"{source}: counts {topic.message_count:,} messages on {topic.name}, "
                f"{contents.path.name} holds {held.get(topic.name, 0):,}",
                hint="the recording was cut short or altered; `ros2 bag reindex` rebuilds it",
            )


class _Topic:
    """One topic's messages, decoded with the file's own schema."""

    def __init__(self, contents: McapContents, topic: str, expected: str, limit: int) -> None:
        self.contents, self.topic = contents, topic
        self.where = f"{contents.path}: {topic}"
        name, encoding, text = contents.schema(topic)
        if name != expected:
            raise InvalidInputError(f"{self.where} holds {name or 'schemaless messages'}, "
                                    f"not {expected}")  # fmt: skip
        info = next(t for t in contents.topics if t.topic == topic)
        if encoding != "ros2msg" or info.message_encoding != "cdr":
            raise InvalidInputError(f"{self.where}: not CDR messages with a ros2msg schema")
        self.name, self.count, self.first_log_time = name, info.count, info.start_ns
        if self.count > limit:
            raise InvalidInputError(
                f"{self.where}: {self.count:,} messages, more than the {limit:,} rtcli reads "
                "(MAX_SAMPLES; --allow-long: MAX_SAMPLES_LONG)"
            )
        try:
            self.types = parse_schema(name, text).types
        except SchemaError as error:
            raise InvalidInputError(f"{self.where}: its schema does not parse ({error})") from None

    def message(self, i: int, max_bytes: int) -> dict[str, Any]:
        size = self.contents.message_size(self.topic, i)
        if size > max_bytes:
            raise InvalidInputError(
                f"{self.where}: message {i} has {size:,} bytes, more than {max_bytes:,}"
            )
        try:
            return decode(self.types, self.name, self.contents.payload(self.topic, i))
        except (CdrError, RecursionError) as error:
            raise InvalidInputError(
                f"{self.where}: message {i} does not decode ({error})"
            ) from None

    def payloads(self, size: int) -> NDArray[np.uint8] | None:
        """(N, size) payloads if every message has `size` bytes."""
        sizes = [self.contents.message_size(self.topic, i) for i in range(self.count)]
        if any(s != size for s in sizes):
            return None
        joined = b"".join(self.contents.payload(self.topic, i) for i in range(self.count))
        return np.frombuffer(joined, dtype=np.uint8).reshape(self.count, size)


def _stamp(header: Mapping[str, Any]) -> int:
    return int(header["stamp"]["sec"]) * 1_000_000_000 + int(header["stamp"]["nanosec"])


def _joint_states(topic: _Topic) -> tuple[tuple[str, ...], NDArray[np.int64], list[Array]]:
    """Names, header stamps (N,) and position, velocity, effort (N, n) of every message:
    at once when they share one layout (as a broadcaster publishes them), else one by one
    (their names must not change)."""
    first = topic.message(0, MAX_STATE_BYTES)
    names = tuple(str(n) for n in first["name"])
    if len(names) > MAX_RECORDED_JOINTS:
        raise InvalidInputError(
            f"{topic.where}: {len(names)} joints, more than MAX_RECORDED_JOINTS = "
            f"{MAX_RECORDED_JOINTS}"
        )
    counts = (len(first["position"]), len(first["velocity"]), len(first["effort"]))
    try:
        layout = joint_state_layout(names, counts, str(first["header"]["frame_id"]))
    except UnicodeEncodeError:
        layout = None
    payloads = None if layout is None else topic.payloads(layout.size)
    if layout is not None and payloads is not None and layout.first_mismatch(payloads) < 0:
        records = layout.view(payloads)
        stamps = records["sec"].astype(np.int64) * 1_000_000_000 + records["nanosec"]
        arrays = [
            np.array(records[key], dtype=np.float64).reshape(topic.count, -1) if n else
            np.zeros((topic.count, 0))
            for key, n in zip(("position", "velocity", "effort"), counts, strict=True)
        ]  # fmt: skip
        return names, stamps, arrays
    stamps = np.empty(topic.count, dtype=np.int64)
    columns: list[list[Any]] = [[], [], []]
    for i in range(topic.count):
        m = first if i == 0 else topic.message(i, MAX_STATE_BYTES)
        if tuple(m["name"]) != names:
            raise InvalidInputError(
                f"{topic.where}: the joints change at message {i}: {list(m['name'])[:6]} "
                f"after {list(names)[:6]}"
            )
        stamps[i] = _stamp(m["header"])
        for column, key, n in zip(columns, ("position", "velocity", "effort"), counts, strict=True):
            if len(m[key]) != n:
                raise InvalidInputError(
                    f"{topic.where}: message {i} has {len(m[key])} {key} values, message 0 {n}"
                )
            column.append(np.asarray(m[key], dtype=np.float64))
    arrays = [np.array(c, dtype=np.float64).reshape(topic.count, n)
              for c, n in zip(columns, counts, strict=True)]  # fmt: skip
    return names, stamps, arrays


def _order(where: str, what: str, names: Sequence[str], expected: Sequence[str]) -> list[int]:
    """Where each expected joint is among `names`."""
    missing = [n for n in expected if n not in names]
    if missing:
        raise InvalidInputError(
            f"{where}: {what} {list(names)[:8]}; missing {', '.join(missing)} "
            f"(expected {', '.join(expected)})"
        )
    return [list(names).index(n) for n in expected]


def _refuse(where: str, problem: str | None) -> None:
    if problem is not None:
        raise InvalidInputError(f"{where}: {problem}")


def _goal(topic: _Topic, expected: Sequence[str], effort_unit: str) -> tuple[Goal, int] | None:
    """The goal recorded on the controller's joint_trajectory topic, with its log time."""
    if topic.count == 0:
        return None
    if topic.count > 1:
        raise InvalidInputError(
            f"{topic.where}: {topic.count} trajectories; rtcli reads a recording of one goal"
        )
    m = topic.message(0, 1 << 62)  # bounded by the file (MAX_RECORDING_BYTES)
    names = tuple(str(n) for n in m["joint_names"])
    order = _order(topic.where, "the goal has joints", names, expected)
    points = m["points"]
    k = len(points)
    if k and not isinstance(points, Columns):
        raise InvalidInputError(f"{topic.where}: its points do not all have one layout")
    fields: list[Array] = []
    for key in ("positions", "velocities", "accelerations", "effort"):
        values = np.asarray(points[key], dtype=np.float64).reshape(k, -1) if k else np.zeros((0, 0))
        if values.shape[1] not in (0, len(names)):
            raise InvalidInputError(f"{topic.where}: {key} of {values.shape[1]} joints")
        fields.append(values[:, order] if values.shape[1] else values)
    tfs = points["time_from_start"] if k else {"sec": [], "nanosec": []}
    times = np.asarray(tfs["sec"], dtype=np.int64) * 1_000_000_000 + np.asarray(
        tfs["nanosec"], dtype=np.int64
    )
    positions, velocities, accelerations, effort = fields
    goal = Goal(
        tuple(expected), times.reshape(k), positions, velocities, accelerations, effort,
        effort_unit=effort_unit,
    )  # fmt: skip
    return goal, int(topic.first_log_time or 0)


def _point(m: Mapping[str, Any], *keys: str) -> Mapping[str, Any] | None:
    """The first of the named JointTrajectoryPoint fields a controller state has."""
    return next((m[k] for k in keys if k in m), None)


def _controller_states(topic: _Topic, expected: Sequence[str]) -> ControllerStates | None:
    """The controller's states, one message at a time (Humble's fields or Iron's)."""
    if topic.count == 0:
        return None
    n, j = topic.count, len(expected)
    stamps = np.empty(n, dtype=np.int64)
    reference_time = np.empty(n, dtype=np.int64)
    arrays = {key: np.full((n, j), np.nan) for key in ("reference", "feedback", "error", "output")}
    order: list[int] | None = None
    for i in range(n):
        m = topic.message(i, MAX_STATE_BYTES)
        if order is None:
            names = tuple(str(x) for x in m["joint_names"])
            order = _order(topic.where, "the controller's joints are", names, expected)
            width = len(names)
        elif len(m["joint_names"]) != width or tuple(m["joint_names"]) != names:
            raise InvalidInputError(f"{topic.where}: the joints change at message {i}")
        stamps[i] = _stamp(m["header"])
        reference = _point(m, "reference", "desired")
        parts = {
            "reference": (reference, "positions"),
            "feedback": (_point(m, "feedback", "actual"), "positions"),
            "error": (_point(m, "error"), "positions"),
            "output": (_point(m, "output"), "effort"),
        }
        for key, (point, field) in parts.items():
            values = np.asarray(point[field] if point is not None else (), dtype=np.float64)
            if len(values) == width:
                arrays[key][i] = values[order]
            elif len(values) and key != "output":
                raise InvalidInputError(
                    f"{topic.where}: message {i} has {len(values)} {key} {field}, {width} joints"
                )
        tfs = reference["time_from_start"] if reference is not None else {"sec": 0, "nanosec": 0}
        reference_time[i] = int(tfs["sec"]) * 1_000_000_000 + int(tfs["nanosec"])
    _refuse(topic.where, checks.order_problem(stamps))
    for key in ("reference", "feedback", "error"):
        _refuse(topic.where, checks.finite_problem(stamps, arrays[key], expected, key))
    return ControllerStates(
        stamps, reference_time, arrays["reference"], arrays["feedback"], arrays["error"],
        arrays["output"],
    )  # fmt: skip


def controller_of(contents: McapContents) -> str:
    """The controller whose goal or states a recording holds (/NAME/joint_trajectory,
    /NAME/controller_state); "" when none; InvalidInputError when several."""
    names = sorted({
        topic.topic.split("/")[1]
        for topic in contents.topics
        if topic.topic.count("/") == 2
        and topic.topic.rsplit("/", 1)[1] in ("joint_trajectory", "controller_state")
    })  # fmt: skip
    if len(names) > 1:
        raise InvalidInputError(
            f"{contents.path}: holds the topics of {len(names)} controllers "
            f"({', '.join(names[:4])}); rtcli reads one goal's run at a time"
        )
    return names[0] if names else ""


def read_recording(
    path: Path,
    joint_names: Sequence[str],
    *,
    sample_time: float,
    bounds: Array | None = None,
    controller: str | None = None,
    effort_unit: str = "voltage",
    max_samples: int = MAX_SAMPLES,
) -> Recording:
    """The recording of a goal's run in the bag folder or MCAP file `path`: /joint_states
    of `joint_names` (J,) expected every `sample_time` s, each position within its joint's
    [low, high] of `bounds` (J, 2) if given; the goal and the states of `controller` if
    recorded (the goal's efforts in `effort_unit`; None: the one controller whose topics the
    recording holds, `controller_of`); at most `max_samples` messages a topic.
    InvalidInputError, one line, for anything that makes it unusable (the module's
    docstring)."""
    file, meta = _bag_file(Path(path))
    contents = _read(file)
    if meta is None:
        meta = _embedded_metadata(contents)
    elif contents.has_topic(JOINT_STATES) or meta.topics:
        _check_counts(contents, meta, Path(path) / METADATA_FILE)
    if not contents.has_topic(JOINT_STATES):
        have = ", ".join(t.topic for t in contents.topics[:8]) or "none"
        raise InvalidInputError(
            f"{contents.path}: no {JOINT_STATES} (topics: {have})",
            hint="record /joint_states (the joint_state_broadcaster's) with the goal's run",
        )
    states = _Topic(contents, JOINT_STATES, JOINT_STATE, max_samples)
    where = states.where
    if states.count < checks.MIN_SAMPLES:
        raise InvalidInputError(
            f"{where}: {states.count} message(s); a recording needs {checks.MIN_SAMPLES} or more"
        )
    names, stamps, (position, velocity, effort) = _joint_states(states)
    order = _order(where, "has joints", names, joint_names)
    for key, values in (("position", position), ("velocity", velocity)):
        if values.shape[1] != len(names):
            raise InvalidInputError(
                f"{where}: {values.shape[1]} {key} values for {len(names)} joints"
            )
    _refuse(where, checks.order_problem(stamps))
    _refuse(where, checks.rate_problem(stamps, sample_time))
    _refuse(where, checks.gap_problem(stamps, sample_time))
    q, dq = position[:, order], velocity[:, order]
    _refuse(where, checks.finite_problem(stamps, q, joint_names, "position"))
    _refuse(where, checks.finite_problem(stamps, dq, joint_names, "velocity"))
    tau = effort[:, order] if effort.shape[1] == len(names) else np.full(q.shape, np.nan)
    if np.isinf(tau).any():
        _refuse(where, checks.finite_problem(stamps, np.where(np.isnan(tau), 0.0, tau),
                                             joint_names, "effort"))  # fmt: skip
    table = None
    if TABLE_ENCODER in names:
        table = position[:, names.index(TABLE_ENCODER)]
        _refuse(where, checks.finite_problem(stamps, table[:, None], [TABLE_ENCODER], "position"))
    if bounds is not None:
        _refuse(where, checks.bounds_problem(stamps, q, joint_names, np.asarray(bounds)))
    goal, goal_time = None, None
    if controller is None:
        controller = controller_of(contents)
    goal_topic = f"/{controller}/joint_trajectory"
    if contents.has_topic(goal_topic):
        found = _goal(_Topic(contents, goal_topic, TRAJECTORY, 1), joint_names, effort_unit)
        if found is not None:
            goal, goal_time = found
    controller_states = None
    state_topic = f"/{controller}/controller_state"
    if contents.has_topic(state_topic):
        topic = _Topic(contents, state_topic, CONTROLLER_STATE, max_samples)
        controller_states = _controller_states(topic, joint_names)
    return Recording(
        joint_names=tuple(joint_names),
        stamps=stamps,
        position=q,
        velocity=dq,
        effort=tau,
        table_encoder=table,
        goal=goal,
        goal_time=goal_time,
        controller_states=controller_states,
        custom_data=dict(meta.custom_data) if meta is not None else {},
    )
