"""`rtcli inspect`: any MCAP file — rtcli's, mcap_ros2's, rosbags', JSON and foreign
channels, chunked or not, lz4/zstd/none, with or without a summary — and `Error: …` with
exit 1 for a damaged one."""

# mypy: disable-error-code="no-untyped-call"
from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from rtcli.cli import inspect_cmd
from rtcli.io.mcap import McapOutput, read_mcap
from rtcli.io.message_sample import first_messages
from rtcli.io.ros2_types import TRACKING_ERROR
from rtcli.io.ros2msg import SchemaError, parse_schema

TWIST = """geometry_msgs/Vector3 linear
geometry_msgs/Vector3 angular
================================================================================
MSG: geometry_msgs/Vector3
# a vector
float64 x
float64 y
float64 z
"""


def _app() -> typer.Typer:
    app = typer.Typer()
    app.command("inspect")(inspect_cmd.inspect)

    @app.callback()
    def _root() -> None:
        """Test root."""

    return app


def _inspect(path: Path) -> str:
    result = CliRunner().invoke(_app(), ["inspect", str(path)])
    assert result.exit_code == 0, result.output
    assert result.stderr == ""
    return result.stdout


def _good(path: Path) -> Path:
    t = np.arange(3, dtype=np.int64) * 500_000_000
    with McapOutput(path) as out:
        out.add_metadata("rtcli", {"command": "rtcli replay", "seed": "3", "diverged_time": ""})
        out.add_attachment("profile.yaml", "application/yaml", b"x: 1\n")
        out.write_joint_states(
            "/desired/joint_states",
            t,
            ["turntable", "arm"],
            position=np.zeros((3, 2)),
            velocity=np.zeros((3, 2)),
        )
        out.write_flat("/tracking_error", TRACKING_ERROR, t, np.zeros((3, 6)))
    return path


def _ros2_bag(path: Path, compression: str) -> Path:
    """A third-party ROS 2 bag written by mcap_ros2: std_msgs/msg/String and a Twist."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer

    kinds = {"lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD, "": CompressionType.NONE}
    with path.open("wb") as f:
        writer = Writer(f, compression=kinds[compression])
        string = writer.register_msgdef("std_msgs/msg/String", "string data")
        twist = writer.register_msgdef("geometry_msgs/msg/Twist", TWIST)
        for i in range(5):
            t = i * 100_000_000
            writer.write_message("/chatter", string, {"data": f"hello {i}"}, log_time=t)
            linear = {"x": 1.0 * i, "y": 0.0, "z": 0.0}
            angular = {"x": 0.0, "y": 0.0, "z": 0.5}
            writer.write_message(
                "/cmd_vel", twist, {"linear": linear, "angular": angular}, log_time=t
            )
        writer.finish()
    return path


def _unchunked(source: Path, target: Path) -> Path:
    """The messages of `source` rewritten by mcap's writer without chunks."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with source.open("rb") as f:
        messages = list(make_reader(f).iter_messages())
    with target.open("wb") as f:
        writer = Writer(f, use_chunking=False)
        writer.start(profile="ros2", library="mcap unchunked")
        ids: dict[str, int] = {}
        for schema, channel, message in messages:
            if channel.topic not in ids:
                sid = writer.register_schema(schema.name, schema.encoding, schema.data)
                ids[channel.topic] = writer.register_channel(channel.topic, "cdr", sid)
            writer.add_message(
                ids[channel.topic], log_time=message.log_time, data=message.data,
                publish_time=message.log_time,
            )  # fmt: skip
        writer.finish()
    return target


def _without_summary(source: Path, target: Path) -> Path:
    """`source` cut after its DataEnd record, with a footer that points to no summary."""
    data = source.read_bytes()
    pos = 8
    while True:
        opcode, length = struct.unpack_from("<BQ", data, pos)
        pos += 9 + length
        if opcode == 0x0F:
            break
    footer = struct.pack("<BQQQI", 0x02, 20, 0, 0, 0)
    target.write_bytes(data[:pos] + footer + data[:8])
    return target


@pytest.mark.parametrize("compression", ["lz4", "zstd", ""])
def test_inspect_decodes_a_ros2_bag_of_another_writer(tmp_path: Path, compression: str) -> None:
    path = _ros2_bag(tmp_path / "bag.mcap", compression)
    for case in (path, _without_summary(path, tmp_path / "nosummary.mcap")):
        out = _inspect(case)
        assert "std_msgs/msg/String" in out and "geometry_msgs/msg/Twist" in out
        assert "/chatter  {data: 'hello 0'}" in out
        assert "/cmd_vel  {linear: {x: 0, y: 0, z: 0}, angular: {x: 0, y: 0, z: 0.5}}" in out
        assert f"({compression or 'none'}," in out
        assert "time span: 0.000 s .. 0.400 s (0.400 s)" in out
        assert ("no summary section" in out) == (case.name == "nosummary.mcap")


def test_inspect_reads_unchunked_messages(tmp_path: Path) -> None:
    out = _inspect(_unchunked(_ros2_bag(tmp_path / "bag.mcap", ""), tmp_path / "flat.mcap"))
    assert "10 message(s) outside chunks" in out
    assert "/chatter  {data: 'hello 0'}" in out


def test_inspect_decodes_a_rosbags_bag(tmp_path: Path) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    string = store.types["std_msgs/msg/String"]
    vector = store.types["geometry_msgs/msg/Vector3"]
    with Writer(tmp_path / "bag", version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        chatter = writer.add_connection("/chatter", string.__msgtype__, typestore=store)
        point = writer.add_connection("/v", vector.__msgtype__, typestore=store)
        writer.write(chatter, 7, store.serialize_cdr(string(data="hi"), string.__msgtype__))
        writer.write(
            point, 9, store.serialize_cdr(vector(x=1.5, y=-2.0, z=3.0), vector.__msgtype__)
        )
    out = _inspect(next((tmp_path / "bag").glob("*.mcap")))
    assert "/chatter  {data: 'hi'}" in out
    assert "/v  {x: 1.5, y: -2, z: 3}" in out
    assert "rosbag2" in out  # its metadata record


def test_inspect_says_what_it_does_not_decode(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "mixed.mcap"
    with path.open("wb") as f:
        writer = Writer(f, use_chunking=False)
        writer.start(profile="", library="a test")
        pose = writer.register_channel(
            "/pose", "json", writer.register_schema("Pose", "jsonschema", b"{}")
        )
        bar = writer.register_channel(
            "/bar", "protobuf", writer.register_schema("foo.Bar", "protobuf", b"\0")
        )
        raw = writer.register_channel("/raw", "", 0)
        for i in range(2):
            writer.add_message(pose, log_time=i, publish_time=i, data=json.dumps({"x": i}).encode())
            writer.add_message(bar, log_time=i, publish_time=i, data=b"\x08\x01")
            writer.add_message(raw, log_time=i, publish_time=i, data=b"abc")
        writer.add_metadata("info", {"robot": "x", "note": ""})
        writer.add_attachment(0, 0, "notes.txt", "text/plain", b"hi")
        writer.finish()
    out = _inspect(path)
    assert "/pose  {x: 0}" in out
    assert "/bar  not decoded: protobuf-encoded messages; rtcli decodes CDR" in out
    assert "/raw  not decoded: messages without an encoding" in out
    assert "MCAP profile '(none)', written by 'a test'" in out
    assert "robot  x" in out and "(empty: note)" in out
    assert "notes.txt" in out and "text/plain" in out


def test_inspect_shows_topics_metadata_attachments(tmp_path: Path) -> None:
    out = _inspect(_good(tmp_path / "run.mcap"))
    assert "MCAP file, MCAP profile 'ros2', written by 'rtcli/" in out
    for text in (
        "/desired/joint_states",
        "sensor_msgs/msg/JointState",
        "rtcli_msgs/msg/TrackingError",
        "cdr / ros2msg",
        "1.000",
        "  rtcli\n",
        "    seed     3\n",
        "    command  rtcli replay\n",
        "(empty: diverged_time)",
        "profile.yaml",
        "application/yaml",
        "time span",
        "/tracking_error  {header: {stamp: {sec: 0, nanosec: 0}, frame_id: ''}, rotation_motor: 0",
    ):
        assert text in out, text


def test_samples_of_trajectory_points_are_columns(tmp_path: Path) -> None:
    path = tmp_path / "t.mcap"
    with McapOutput(path) as out:
        out.write_joint_trajectory(
            "/trajectory",
            0,
            ["turntable", "arm"],
            time_from_start=[0.0, 0.007, 0.014],
            positions=np.ones((3, 2)),
            velocities=np.zeros((3, 2)),
            accelerations=np.zeros((3, 2)),
        )
    (sample,) = first_messages(read_mcap(path))
    assert len(sample.value["points"]) == 3
    text = inspect_cmd.render_value(sample.value, 200)
    assert "points: 3 × {positions: [1, 1], velocities: [0, 0]" in text


def test_schema_parser_reads_what_ros2_writes() -> None:
    schema = parse_schema(
        "pkg/msg/Thing",
        "int32 A=1  # a constant\nstring<=8 name 'x'\nuint8[4] fixed\nfloat32[<=3] few\n"
        "Header header\nOther[] others\n===\nMSG: pkg/Other\n"
        "===\nMSG: std_msgs/Header\ntime stamp\nstring frame_id\n",
    )
    fields = {f.name: f for f in schema.types["pkg/msg/Thing"].fields}
    assert list(fields) == ["name", "fixed", "few", "header", "others"]
    assert fields["fixed"].array == 4 and fields["few"].sequence and fields["others"].sequence
    assert fields["header"].type == "std_msgs/msg/Header"
    assert schema.types["std_msgs/msg/Header"].fields[0].type == "builtin_interfaces/msg/Time"
    assert [f.name for f in schema.types["pkg/msg/Other"].fields] == [
        "structure_needs_at_least_one_member"
    ]
    for text, why in (
        ("pkg/Loop a\n===\nMSG: pkg/Loop\npkg/Loop b\n", "contains itself"),
        ("wstring w\n", "wstring"),
        ("Missing m\n", "not defined"),
    ):
        with pytest.raises(SchemaError, match=why):
            parse_schema("pkg/msg/Loop", text)


def test_inspect_bad_files_exit_1(tmp_path: Path) -> None:
    good = _good(tmp_path / "run.mcap").read_bytes()
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(good[: len(good) // 2])
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    for path in (bad, empty, tmp_path / "absent.mcap"):
        result = CliRunner().invoke(_app(), ["inspect", str(path)])
        assert result.exit_code == 1
        assert result.stderr.startswith(f"Error: {path}")
        assert "Traceback" not in result.output


def test_inspect_help_has_an_example() -> None:
    result = CliRunner().invoke(_app(), ["inspect", "--help"])
    assert result.exit_code == 0
    assert "Example: rtcli inspect" in result.output
