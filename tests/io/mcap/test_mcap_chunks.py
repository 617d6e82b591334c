"""Reading by the chunk: files of many small chunks, written by mcap's own writer, read the
same as the messages decoded one by one, whatever their chunks, spacing and order; a
channel whose layout changes in a later chunk, stamps that are not the log times, files
that grow or shrink while they are read."""

# mypy: disable-error-code="no-untyped-call"
from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rtcli.io.cdr import decode, encode
from rtcli.io.mcap import CorruptFileError, McapFileError, read_mcap
from rtcli.io.mcap.reader import _parse
from rtcli.io.mcap.source import open_source
from rtcli.io.ros2_types import MSG_DEFS, TRACKING_ERROR, schema_text

JOINT_STATE = "sensor_msgs/msg/JointState"
NAMES = ["turntable", "arm"]
N = 600


def _header(t: int, frame_id: str = "") -> dict[str, Any]:
    return {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": frame_id}


def joint_state(t: int, i: int, names: list[str] = NAMES, stamp: int | None = None) -> bytes:
    return encode(
        MSG_DEFS,
        JOINT_STATE,
        {
            "header": _header(t if stamp is None else stamp),
            "name": names,
            "position": np.array([0.1 * i, -0.2 * i]),
            "velocity": np.array([i + 0.5, i - 0.5]),
            "effort": np.zeros(0),
        },
    )


def tracking(t: int, i: int, frame_id: str = "") -> bytes:
    values = {name: float(i * k) for k, (name, _) in enumerate(TRACKING_ERROR.fields, 1)}
    return encode(MSG_DEFS, TRACKING_ERROR.name, {"header": _header(t, frame_id), **values})


def write(path: Path, messages: list[tuple[str, int, bytes]], chunk_size: int = 2000) -> Path:
    """`messages` (topic, log time, payload) in the order given, by mcap's writer, in
    chunks of about `chunk_size` bytes."""
    from mcap.writer import Writer

    types = {"/js": JOINT_STATE, "/err": TRACKING_ERROR.name}
    with path.open("wb") as f:
        writer = Writer(f, chunk_size=chunk_size, enable_data_crcs=True)
        writer.start(profile="ros2", library="test-writer")
        channels = {}
        for topic, name in types.items():
            schema = writer.register_schema(name, "ros2msg", schema_text(name).encode())
            channels[topic] = writer.register_channel(topic, "cdr", schema)
        sequence = dict.fromkeys(types, 0)
        for topic, t, payload in messages:
            writer.add_message(
                channels[topic], log_time=t, data=payload, publish_time=t, sequence=sequence[topic]
            )
            sequence[topic] += 1
        writer.finish()
    return path


def interleaved(n: int = N, every: int = 3) -> list[tuple[str, int, bytes]]:
    """/js at every step, /err at all but every `every`-th: unevenly spaced in the chunks
    (gathered) for `every` > 1; evenly spaced (viewed in place) for 1."""
    out = []
    for i in range(n):
        t = 1_000_000 * i
        out.append(("/js", t, joint_state(t, i)))
        if every == 1 or i % every != 1:
            out.append(("/err", t, tracking(t, i)))
    return out


def expected_states(messages: list[tuple[str, int, bytes]]) -> tuple[Any, ...]:
    mine = sorted(((t, p) for topic, t, p in messages if topic == "/js"), key=lambda m: m[0])
    decoded = [decode(MSG_DEFS, JOINT_STATE, p) for _, p in mine]
    return (
        np.array([t for t, _ in mine]),
        np.array([m["position"] for m in decoded]),
        np.array([m["velocity"] for m in decoded]),
    )


@pytest.mark.parametrize("every", [3, 1], ids=["gathered", "viewed"])
def test_many_chunks_read_as_the_messages_decoded_one_by_one(tmp_path: Path, every: int) -> None:
    messages = interleaved(every=every)
    contents = read_mcap(write(tmp_path / "many.mcap", messages))
    assert contents.container.chunks > 50
    js = contents.joint_states("/js")
    t, position, velocity = expected_states(messages)
    np.testing.assert_array_equal(js.t_ns, t)
    np.testing.assert_array_equal(js.position, position)
    np.testing.assert_array_equal(js.velocity, velocity)
    assert js.names == tuple(NAMES) and js.effort.shape == (N, 0)
    errors = contents.flat("/err")
    k = np.array([i for i in range(N) if every == 1 or i % every != 1])
    for j, (name, _) in enumerate(TRACKING_ERROR.fields, 1):
        np.testing.assert_array_equal(errors.values[name], k * float(j))
    for i in (0, 1, 7, N - 1):
        assert contents.payload("/js", i) == joint_state(1_000_000 * i, i)


def test_arrays_given_are_read_only_and_shared(tmp_path: Path) -> None:
    contents = read_mcap(write(tmp_path / "f.mcap", interleaved(50)))
    js = contents.joint_states("/js")
    with pytest.raises(ValueError, match="read-only"):
        js.position[0, 0] = 1.0
    assert contents.joint_states("/js").position is js.position
    assert contents.flat("/err").t_ns is not None


def test_messages_out_of_log_time_order_across_chunks(tmp_path: Path) -> None:
    messages = interleaved(300)
    rng = np.random.default_rng(3)
    shuffled = [messages[i] for i in rng.permutation(len(messages))]
    contents = read_mcap(write(tmp_path / "shuffled.mcap", shuffled))
    js = contents.joint_states("/js")
    t, position, _ = expected_states(messages)
    np.testing.assert_array_equal(js.t_ns, t)
    np.testing.assert_array_equal(js.position, position)
    assert contents.payload("/js", 5) == joint_state(5_000_000, 5)


def test_a_layout_that_changes_in_a_later_chunk(tmp_path: Path) -> None:
    """The first chunks are kept as numbers, then a message with other names: the whole
    channel is decoded one by one, and the change is reported."""
    messages = interleaved()
    t = 1_000_000 * (N - 10)
    messages[-20] = ("/js", t, joint_state(t, N - 10, ["turntable", "other"]))
    contents = read_mcap(write(tmp_path / "changed.mcap", messages))
    with pytest.raises(McapFileError, match="the list of joint names changes"):
        contents.joint_states("/js")
    assert contents.payload("/js", 3) == joint_state(3_000_000, 3)


def test_a_frame_id_that_changes_in_a_later_chunk_reads_the_same_numbers(tmp_path: Path) -> None:
    messages = interleaved()
    last = [i for i, m in enumerate(messages) if m[0] == "/err"][-1]
    t = messages[last][1]
    messages[last] = ("/err", t, tracking(t, N - 1, "elsewhere"))
    contents = read_mcap(write(tmp_path / "frame.mcap", messages))
    values = contents.flat("/err").values
    k = np.array([i for i in range(N) if i % 3 != 1])
    np.testing.assert_array_equal(values["turntable"], 2.0 * k)


def test_stamps_apart_from_log_times_in_another_tool_s_file(tmp_path: Path) -> None:
    """Allowed in a foreign file (its views give the numbers), damage in a file that says
    it is rtcli's; payloads keep their stamps either way."""
    messages = [("/js", 1000 * i, joint_state(1000 * i, i, stamp=7 * i + 3)) for i in range(200)]
    path = write(tmp_path / "stamps.mcap", messages)
    contents = read_mcap(path)
    np.testing.assert_array_equal(contents.joint_states("/js").position[:, 0], 0.1 * np.arange(200))
    assert contents.payload("/js", 150) == messages[150][2]
    pretending = dataclasses.replace(contents, metadata={"rtcli": {}})
    with pytest.raises(CorruptFileError, match="message 0 on /js is stamped 3 ns but logged at 0"):
        pretending.joint_states("/js")


def test_a_file_that_grows_while_it_is_read_is_read_as_it_was(tmp_path: Path) -> None:
    path = write(tmp_path / "grows.mcap", interleaved(100))
    before = read_mcap(path).joint_states("/js").position.copy()
    with open_source(path) as source:
        size = source.size
        with path.open("ab") as handle:
            handle.write(b"\0" * 100_000)
        contents = _parse(source, path, known_types_only=True)
    assert source.size == size < path.stat().st_size
    np.testing.assert_array_equal(contents.joint_states("/js").position, before)


def test_a_file_that_shrinks_while_it_is_read(tmp_path: Path) -> None:
    path = write(tmp_path / "shrinks.mcap", interleaved(100))
    with open_source(path) as source:
        os.truncate(path, source.size // 2)
        with pytest.raises(McapFileError, match=r"shrank while it was read|truncated"):
            _parse(source, path, known_types_only=True)
