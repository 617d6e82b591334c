"""Schema texts as rosbag2 records them, definitions from the standard `.msg` files, and
files written with rtcli's older schema texts still read."""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

import numpy as np

from rtcli.io.cdr import Field
from rtcli.io.mcap import read_mcap
from rtcli.io.ros2_types import (
    FLAT_TYPES,
    MSG_DEFS,
    STANDARD_TYPES,
    TRACKING_ERROR,
    known_schema,
    schema_text,
)

SEPARATOR = "=" * 80


def msg_file(package: str, message: str) -> str:
    folder = resources.files("rtcli.io") / "interfaces" / package / "msg"
    return (folder / f"{message}.msg").read_text(encoding="utf-8")


def test_joint_state_schema_is_rosbag2s_text() -> None:
    """rosbag2 (LocalMessageDefinitionSource::get_full_text): the .msg text, then each
    dependency after a newline, 80 '=' and 'MSG: ' + the name the field spells."""
    expected = (
        msg_file("sensor_msgs", "JointState")
        + f"\n{SEPARATOR}\nMSG: std_msgs/Header\n"
        + msg_file("std_msgs", "Header")
        + f"\n{SEPARATOR}\nMSG: builtin_interfaces/Time\n"
        + msg_file("builtin_interfaces", "Time")
    )
    assert schema_text("sensor_msgs/msg/JointState") == expected
    assert "# This is a message that holds data to describe the state" in expected


def _msg_lines(text: str) -> list[str]:
    return re.findall(rf"^{SEPARATOR}\nMSG: (\S+)$", text, flags=re.MULTILINE)


def test_dependencies_depth_first_sorted_and_named_as_the_fields_spell_them() -> None:
    assert _msg_lines(schema_text("trajectory_msgs/msg/JointTrajectory")) == [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "trajectory_msgs/JointTrajectoryPoint",  # the field says `JointTrajectoryPoint[]`
        "builtin_interfaces/Duration",
    ]
    assert _msg_lines(schema_text("geometry_msgs/msg/WrenchStamped")) == [
        "geometry_msgs/Wrench",
        "geometry_msgs/Vector3",  # `Vector3  force` in geometry_msgs/Wrench
        "std_msgs/Header",
        "builtin_interfaces/Time",
    ]
    for name in [*FLAT_TYPES, *STANDARD_TYPES]:
        text = schema_text(name)
        blocks = text.split(f"{SEPARATOR}\n")
        assert all(b.endswith("\n\n") for b in blocks[:-1]), name  # a blank line before '='
        for dep in _msg_lines(text):
            package, message = dep.split("/")
            spelled = {f"{package}/{message}", message}
            used_before = text[: text.index(f"MSG: {dep}\n")]
            assert any(re.search(rf"^{re.escape(s)}(\[\])? ", used_before, re.M) for s in spelled)


def test_standard_definitions_come_from_the_msg_files() -> None:
    assert MSG_DEFS["sensor_msgs/msg/JointState"].fields == (
        Field("header", "std_msgs/msg/Header"),
        Field("name", "string", True),
        Field("position", "float64", True),
        Field("velocity", "float64", True),
        Field("effort", "float64", True),
    )
    assert MSG_DEFS["geometry_msgs/msg/Wrench"].fields == (
        Field("force", "geometry_msgs/msg/Vector3"),
        Field("torque", "geometry_msgs/msg/Vector3"),
    )
    assert MSG_DEFS["trajectory_msgs/msg/JointTrajectory"].fields[2] == Field(
        "points", "trajectory_msgs/msg/JointTrajectoryPoint", True
    )
    assert MSG_DEFS["builtin_interfaces/msg/Duration"].fields == (
        Field("sec", "int32"),
        Field("nanosec", "uint32"),
    )


def test_flat_types_say_what_their_fields_are() -> None:
    text = schema_text(TRACKING_ERROR.name)
    assert text.startswith("# Tracking error e = q_d - q of the control model's coordinates")
    assert "\nstd_msgs/Header header\nfloat64 rotation_motor\n" in text


OLD_HEADER = (
    f"{SEPARATOR}\nMSG: std_msgs/msg/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
    f"{SEPARATOR}\nMSG: builtin_interfaces/msg/Time\nint32 sec\nuint32 nanosec\n"
)
"""The dependencies as rtcli wrote them before it followed rosbag2."""


def test_files_with_the_older_schema_texts_still_read(tmp_path: Path) -> None:
    from mcap_ros2.writer import Writer

    old_tracking = (
        "std_msgs/Header header\n"
        + "".join(f"float64 {f}\n" for f in TRACKING_ERROR.field_names)
        + OLD_HEADER
    )
    old_joint_state = (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        "float64[] effort\n" + OLD_HEADER
    )
    assert known_schema(TRACKING_ERROR.name, "ros2msg", old_tracking)
    assert known_schema("sensor_msgs/msg/JointState", "ros2msg", old_joint_state)
    path = tmp_path / "old.mcap"
    e = np.arange(18.0).reshape(3, 6) / 7.0
    with path.open("wb") as f:
        writer = Writer(f)
        te = writer.register_msgdef(TRACKING_ERROR.name, old_tracking)
        js = writer.register_msgdef("sensor_msgs/msg/JointState", old_joint_state)
        for i, row in enumerate(e):
            header = {"stamp": {"sec": i, "nanosec": 0}, "frame_id": ""}
            values = dict(zip(TRACKING_ERROR.field_names, row.tolist(), strict=True))
            writer.write_message("/e", te, {"header": header, **values}, log_time=i * 10**9)
            state = {"name": ["arm"], "position": [row[2]], "velocity": [], "effort": []}
            writer.write_message("/js", js, {"header": header, **state}, log_time=i * 10**9)
        writer.finish()
    contents = read_mcap(path)
    np.testing.assert_array_equal(contents.flat("/e").matrix(), e)
    np.testing.assert_array_equal(contents.joint_states("/js").position[:, 0], e[:, 2])
