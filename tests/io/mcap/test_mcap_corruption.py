"""Damaged and foreign MCAP files: one clear error naming the file, never wrong numbers."""

# mypy: disable-error-code="no-untyped-call"
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rtcli.core.errors import InvalidInputError
from rtcli.io.mcap import (
    CorruptFileError,
    McapOutput,
    TopicNotFoundError,
    UnsupportedContentError,
    parse_mcap,
    read_mcap,
)
from rtcli.io.ros2_types import MOTOR_VOLTAGE, TRACKING_ERROR, schema_text

NAMES = ("turntable", "arm")


def write_small(path: Path, compression: str = "zstd") -> None:
    rng = np.random.default_rng(7)
    t = np.arange(6, dtype=np.int64) * 7_000_000
    with McapOutput(path, compression=compression) as out:
        out.add_metadata("rtcli", {"version": "0.1.0", "seed": "7"})
        out.add_attachment("profile.yaml", "application/yaml", b"a: 1\n")
        out.write_joint_trajectory(
            "/trajectory",
            0,
            NAMES,
            time_from_start=[0.0, 0.5, 1.0],
            positions=rng.standard_normal((3, 2)),
            velocities=rng.standard_normal((3, 2)),
            accelerations=rng.standard_normal((3, 2)),
        )
        out.write_joint_states(
            "/desired/joint_states",
            t,
            NAMES,
            position=rng.standard_normal((6, 2)),
            velocity=rng.standard_normal((6, 2)),
        )
        out.write_flat("/tracking_error", TRACKING_ERROR, t, rng.standard_normal((6, 6)))
        out.write_flat("/motor/voltage", MOTOR_VOLTAGE, t, rng.integers(0, 2, (6, 10)))
        out.write_wrench(
            "/force_sensor/wrench", t, "sensor", rng.standard_normal((6, 3)), np.zeros((6, 3))
        )


def everything(path: Path, data: bytes | None = None) -> list[Any]:
    """Every number and string the reader gives for the small file (or for `data`)."""
    c = read_mcap(path) if data is None else parse_mcap(data, path)
    js = c.joint_states("/desired/joint_states")
    traj = c.joint_trajectory("/trajectory")
    w = c.wrenches("/force_sensor/wrench")
    out: list[Any] = [c.topics, dict(c.metadata), dict(c.attachments), js.names, w.frame_id]
    out += [js.t_ns, js.position, js.velocity, js.effort, w.force, w.torque]
    out += [traj.joint_names, traj.time_from_start_ns, traj.positions, traj.velocities]
    for topic in ("/tracking_error", "/motor/voltage"):
        series = c.flat(topic)
        out += [series.t_ns, *series.values.values()]
    return out


def same(a: list[Any], b: list[Any]) -> bool:
    return len(a) == len(b) and all(
        np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
        for x, y in zip(a, b, strict=True)
    )


def assert_clear_error(
    path: Path, match: str | None = None, data: bytes | None = None
) -> InvalidInputError:
    with pytest.raises(InvalidInputError, match=match) as info:
        everything(path, data)
    assert str(path) in info.value.message
    return info.value


@pytest.fixture(params=["zstd", ""])
def small(request: pytest.FixtureRequest, tmp_path: Path) -> Path:
    path = tmp_path / "small.mcap"
    write_small(path, request.param)
    return path


def test_truncated_at_every_offset(small: Path) -> None:
    data = small.read_bytes()
    for end in range(len(data)):
        assert_clear_error(small, data=data[:end])


def test_truncated_files_say_so(small: Path, tmp_path: Path) -> None:
    data = small.read_bytes()
    cut = tmp_path / "cut.mcap"
    for end in (9, 100, len(data) // 2, len(data) - 1):
        cut.write_bytes(data[:end])
        error = assert_clear_error(cut, "truncated")
        assert isinstance(error, CorruptFileError)


def test_every_byte_flipped(small: Path, tmp_path: Path) -> None:
    """One random bit in every byte, in turn: each read fails clearly or reads the same."""
    reference = everything(small)
    data = small.read_bytes()
    rng = np.random.default_rng(2024)
    bad = tmp_path / "flipped.mcap"
    errors = 0
    for position in range(len(data)):
        damaged = bytearray(data)
        damaged[position] ^= 1 << int(rng.integers(8))
        try:
            result = everything(bad, bytes(damaged))
        except InvalidInputError as error:
            assert str(bad) in error.message
            errors += 1
        else:
            assert same(result, reference), f"silently different numbers, flip at {position}"
    assert errors > 0.95 * len(data)


def test_random_multi_bit_flips(small: Path, tmp_path: Path) -> None:
    reference = everything(small)
    data = np.frombuffer(small.read_bytes(), dtype=np.uint8)
    rng = np.random.default_rng(99)
    bad = tmp_path / "flipped.mcap"
    for _ in range(2000):
        damaged = data.copy()
        where = rng.integers(0, data.size, rng.integers(2, 6))
        damaged[where] ^= (1 << rng.integers(0, 8, where.size)).astype(np.uint8)
        try:
            result = everything(bad, damaged.tobytes())
        except InvalidInputError as error:
            assert str(bad) in error.message
        else:
            assert same(result, reference)


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    path.write_bytes(b"")
    assert isinstance(assert_clear_error(path, "empty"), CorruptFileError)


def test_text_file(tmp_path: Path) -> None:
    path = tmp_path / "notes.mcap"
    path.write_text("joint: 1\n" * 20)
    assert_clear_error(path, "not an MCAP file")


def test_missing_file_and_folder(tmp_path: Path) -> None:
    assert_clear_error(tmp_path / "absent.mcap", "no such file")
    assert_clear_error(tmp_path, "folder")


def test_json_encoded_foreign_file(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "foreign.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="some-tool")
        schema = writer.register_schema(
            "JointState", "jsonschema", json.dumps({"type": "object"}).encode()
        )
        channel = writer.register_channel("/desired/joint_states", "json", schema)
        for i in range(3):
            data = json.dumps({"position": [i, 2 * i]}).encode()
            writer.add_message(channel, log_time=i, data=data, publish_time=i)
        writer.finish()
    error = assert_clear_error(path, "not a ROS 2 MCAP")
    assert isinstance(error, UnsupportedContentError)
    contents = read_mcap(path, known_types_only=False)  # the container itself is fine
    with pytest.raises(UnsupportedContentError, match="json-encoded") as info:
        contents.joint_states("/desired/joint_states")
    assert str(path) in info.value.message


def test_foreign_ros2_file_with_unknown_types(tmp_path: Path) -> None:
    from mcap_ros2.writer import Writer

    path = tmp_path / "other.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        schema = writer.register_msgdef("std_msgs/msg/Int32", "int32 data\n")
        writer.write_message("/chatter", schema, {"data": 7}, log_time=1)
        writer.finish()
    error = assert_clear_error(path, "unknown schema 'std_msgs/msg/Int32'")
    assert "/chatter" in error.message


def test_schema_text_differing_from_ours(tmp_path: Path) -> None:
    from mcap_ros2.writer import Writer

    path = tmp_path / "changed.mcap"
    text = schema_text(TRACKING_ERROR.name).replace("float64 arm\n", "float32 arm\n")
    with path.open("wb") as f:
        writer = Writer(f)
        schema = writer.register_msgdef(TRACKING_ERROR.name, text)
        message = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}}
        writer.write_message("/tracking_error", schema, message, log_time=1)
        writer.finish()
    with pytest.raises(UnsupportedContentError, match="unknown schema") as info:
        read_mcap(path)
    assert str(path) in info.value.message


def test_missing_topic_and_wrong_type(small: Path) -> None:
    contents = read_mcap(small)
    with pytest.raises(TopicNotFoundError, match="no topic /measured/joint_states") as info:
        contents.joint_states("/measured/joint_states")
    assert str(small) in info.value.message
    assert "/desired/joint_states" in info.value.message  # lists what there is
    with pytest.raises(UnsupportedContentError, match="expected sensor_msgs/msg/JointState"):
        contents.joint_states("/tracking_error")
    with pytest.raises(UnsupportedContentError, match="expected rtcli_msgs/msg/MotorVoltage"):
        contents.flat("/tracking_error", MOTOR_VOLTAGE)
    with pytest.raises(UnsupportedContentError, match="not an rtcli flat type"):
        contents.flat("/desired/joint_states")


def test_payload_that_does_not_match_its_type(tmp_path: Path) -> None:
    """A CRC-valid file whose JointState payload is cut short: an error, not wrong numbers."""
    from mcap.writer import Writer

    good = tmp_path / "good.mcap"
    write_small(good)
    payload = next(m.data for _, c, m in _messages(good) if c.topic == "/desired/joint_states")
    path = tmp_path / "short.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2", library="another-tool")
        sid = writer.register_schema(
            "sensor_msgs/msg/JointState",
            "ros2msg",
            schema_text("sensor_msgs/msg/JointState").encode(),
        )
        channel = writer.register_channel("/js", "cdr", sid)
        writer.add_message(channel, log_time=0, data=payload, publish_time=0)
        writer.add_message(channel, log_time=1, data=payload[:-8], publish_time=1)
        writer.finish()
    contents = read_mcap(path)
    with pytest.raises(CorruptFileError, match="message 1 on /js is not a valid") as info:
        contents.joint_states("/js")
    assert str(path) in info.value.message


def _messages(path: Path) -> list[Any]:
    from mcap.reader import make_reader

    with path.open("rb") as f:
        return list(make_reader(f).iter_messages())


def test_output_errors_are_input_errors(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError, match="does not exist"):
        McapOutput(tmp_path / "no" / "such" / "x.mcap").__enter__()
