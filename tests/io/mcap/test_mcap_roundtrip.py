"""MCAP round trips: rtcli writes, rtcli / rosbags / mcap_ros2 read the same numbers."""

# mypy: disable-error-code="no-untyped-call"
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from rtcli.io.mcap import McapOutput, read_mcap
from rtcli.io.ros2_types import (
    BRIDGE_VOLTAGES,
    CONTROL_PARAMETERS,
    CONTROL_STATE,
    FLAT_TYPES,
    MOTOR_VOLTAGE,
    TRACKING_ERROR,
    FlatType,
    known_schema,
    normalize_schema,
    schema_text,
)

N = 40
NAMES2 = ("turntable", "arm")
NAMES3 = ("rotation_motor", "turntable", "arm")


def sample_data(n: int = N, seed: int = 1) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    flats = {}
    for ftype in (TRACKING_ERROR, CONTROL_PARAMETERS, CONTROL_STATE, BRIDGE_VOLTAGES):
        flats[ftype.name] = rng.standard_normal((n, len(ftype.fields)))
    voltage = rng.uniform(-10, 10, (n, 10))
    voltage[:, 8:] = rng.integers(0, 2, (n, 2))
    flats[MOTOR_VOLTAGE.name] = voltage
    return {
        "t": np.arange(n, dtype=np.int64) * 7_000_000 + 1_500_000_000,
        "q": rng.standard_normal((n, 2)),
        "dq": rng.standard_normal((n, 2)),
        "q3": rng.standard_normal((n, 3)),
        "dq3": rng.standard_normal((n, 3)),
        "tau3": rng.standard_normal((n, 3)),
        "force": rng.standard_normal((n, 3)),
        "torque": rng.standard_normal((n, 3)),
        "flats": flats,
        "tfs": np.arange(n) * 0.007,
        "traj": rng.standard_normal((3, n, 2)),
    }


def write_sample(path: Path, d: dict[str, Any], force: bool = False) -> None:
    with McapOutput(path, force=force) as out:
        out.add_metadata("rtcli", {"version": "0.1.0", "command": "rtcli test", "seed": "1"})
        out.add_attachment("profile.yaml", "application/yaml", b"name: rt-robot\n")
        out.write_joint_trajectory(
            "/trajectory",
            0,
            NAMES2,
            time_from_start=d["tfs"],
            positions=d["traj"][0],
            velocities=d["traj"][1],
            accelerations=d["traj"][2],
        )
        out.write_joint_states(
            "/desired/joint_states", d["t"], NAMES2, position=d["q"], velocity=d["dq"]
        )
        out.write_joint_states(
            "/measured/joint_states",
            d["t"],
            NAMES3,
            position=d["q3"],
            velocity=d["dq3"],
            effort=d["tau3"],
        )
        for name, values in d["flats"].items():
            topic = "/" + name.rsplit("/", 1)[1].lower()
            out.write_flat(topic, name, d["t"], values)
        out.write_wrench("/force_sensor/wrench", d["t"], "force_sensor", d["force"], d["torque"])


def flat_topic(name: str) -> str:
    return "/" + name.rsplit("/", 1)[1].lower()


@pytest.fixture
def sample(tmp_path: Path) -> tuple[Path, dict[str, Any]]:
    d = sample_data()
    path = tmp_path / "sample.mcap"
    write_sample(path, d)
    return path, d


def test_round_trip_every_type(sample: tuple[Path, dict[str, Any]]) -> None:
    path, d = sample
    contents = read_mcap(path)
    assert contents.profile == "ros2"
    assert contents.metadata["rtcli"]["seed"] == "1"
    assert contents.attachments["profile.yaml"].data == b"name: rt-robot\n"
    assert contents.attachments["profile.yaml"].media_type == "application/yaml"

    js = contents.joint_states("/desired/joint_states")
    np.testing.assert_array_equal(js.t_ns, d["t"])
    assert js.names == NAMES2
    np.testing.assert_array_equal(js.position, d["q"])
    np.testing.assert_array_equal(js.velocity, d["dq"])
    assert js.effort.shape == (N, 0)

    measured = contents.joint_states("/measured/joint_states")
    assert measured.names == NAMES3
    np.testing.assert_array_equal(measured.effort, d["tau3"])

    for name, values in d["flats"].items():
        series = contents.flat(flat_topic(name), name)
        np.testing.assert_array_equal(series.t_ns, d["t"])
        assert list(series.values) == list(FLAT_TYPES[name].field_names)
        np.testing.assert_array_equal(series.matrix(), values)
    saturated = contents.flat("/motorvoltage", MOTOR_VOLTAGE).values["arm_saturated"]
    assert saturated.dtype == np.bool_

    w = contents.wrenches("/force_sensor/wrench")
    assert w.frame_id == "force_sensor"
    np.testing.assert_array_equal(w.force, d["force"])
    np.testing.assert_array_equal(w.torque, d["torque"])

    traj = contents.joint_trajectory("/trajectory")
    assert traj.joint_names == NAMES2
    np.testing.assert_array_equal(traj.time_from_start_ns, np.round(d["tfs"] * 1e9))
    np.testing.assert_allclose(traj.time_from_start, d["tfs"], rtol=0, atol=1e-9)
    for got, want in zip(
        (traj.positions, traj.velocities, traj.accelerations), d["traj"], strict=True
    ):
        np.testing.assert_array_equal(got, want)
    assert traj.effort.shape == (N, 0)


def test_topic_table(sample: tuple[Path, dict[str, Any]]) -> None:
    path, d = sample
    contents = read_mcap(path)
    info = {t.topic: t for t in contents.topics}
    assert info["/trajectory"].count == 1
    assert info["/desired/joint_states"].type_name == "sensor_msgs/msg/JointState"
    assert info["/desired/joint_states"].count == N
    assert info["/trackingerror"].start_ns == d["t"][0]
    assert contents.start_ns == 0
    assert contents.end_ns == d["t"][-1]


def test_same_inputs_same_bytes(tmp_path: Path) -> None:
    write_sample(tmp_path / "a.mcap", sample_data())
    write_sample(tmp_path / "b.mcap", sample_data())
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_small_chunks_and_no_compression(tmp_path: Path) -> None:
    d = sample_data(500)
    for compression in ("", "lz4", "zstd"):
        path = tmp_path / f"c{compression}.mcap"
        with McapOutput(path, compression=compression, chunk_size=2000) as out:
            out.write_joint_states("/js", d["t"], NAMES2, position=d["q"], velocity=d["dq"])
            out.write_flat("/e", TRACKING_ERROR, d["t"], d["flats"][TRACKING_ERROR.name])
        contents = read_mcap(path)
        np.testing.assert_array_equal(contents.joint_states("/js").position, d["q"])
        np.testing.assert_array_equal(contents.flat("/e").matrix(), d["flats"][TRACKING_ERROR.name])
        assert_mcap_library_reads(path)


def assert_mcap_library_reads(path: Path) -> None:
    """mcap's own readers: all CRCs valid, summary consistent, messages in log-time order."""
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader

    with path.open("rb") as f:
        records = list(StreamReader(f, validate_crcs=True).records)
    assert records
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        times = [m.log_time for _, _, m in reader.iter_messages(log_time_order=False)]
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == len(times)
    assert times == sorted(times)


def test_mcap_library_reads_it(sample: tuple[Path, dict[str, Any]]) -> None:
    path, _ = sample
    assert_mcap_library_reads(path)


def test_sequence_numbers_and_times(sample: tuple[Path, dict[str, Any]]) -> None:
    from mcap.reader import make_reader

    path, _ = sample
    with path.open("rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        seen: dict[str, list[int]] = {}
        for _, channel, message in reader.iter_messages():
            assert channel.message_encoding == "cdr"
            assert message.log_time == message.publish_time
            seen.setdefault(channel.topic, []).append(message.sequence)
        summary = reader.get_summary()
        assert summary is not None
        schemas = summary.schemas.values()
    assert all(s.encoding == "ros2msg" for s in schemas)
    assert seen["/desired/joint_states"] == list(range(N))
    assert seen["/trajectory"] == [0]


def _as_array(value: Any) -> np.ndarray:
    return np.asarray(value, dtype=np.float64)


def test_rosbags_reads_the_same_numbers(sample: tuple[Path, dict[str, Any]]) -> None:
    from rosbags.highlevel import AnyReader

    path, d = sample
    got: dict[str, list[Any]] = {}
    with AnyReader([path]) as reader:
        assert reader.message_count == 2 * N + 1 + N * len(d["flats"]) + N
        for connection, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            got.setdefault(connection.topic, []).append((timestamp, msg))
    js = got["/desired/joint_states"]
    assert [t for t, _ in js] == d["t"].tolist()
    assert [list(m.name) for _, m in js] == [list(NAMES2)] * N
    np.testing.assert_array_equal([_as_array(m.position) for _, m in js], d["q"])
    np.testing.assert_array_equal([_as_array(m.velocity) for _, m in js], d["dq"])
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in js]
    assert stamps == d["t"].tolist()
    measured = got["/measured/joint_states"]
    np.testing.assert_array_equal([_as_array(m.effort) for _, m in measured], d["tau3"])
    for name, values in d["flats"].items():
        messages = [m for _, m in got[flat_topic(name)]]
        fields = FLAT_TYPES[name].field_names
        rows = [[float(getattr(m, f)) for f in fields] for m in messages]
        np.testing.assert_array_equal(rows, values)
    w = [m for _, m in got["/force_sensor/wrench"]]
    np.testing.assert_array_equal(
        [[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for m in w], d["force"]
    )
    np.testing.assert_array_equal(
        [[m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z] for m in w], d["torque"]
    )
    ((_, traj),) = got["/trajectory"]
    assert list(traj.joint_names) == list(NAMES2)
    np.testing.assert_array_equal([_as_array(p.positions) for p in traj.points], d["traj"][0])
    np.testing.assert_array_equal([_as_array(p.accelerations) for p in traj.points], d["traj"][2])
    tfs = [p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in traj.points]
    assert tfs == np.round(d["tfs"] * 1e9).astype(np.int64).tolist()


def test_mcap_ros2_decodes_the_same_numbers(sample: tuple[Path, dict[str, Any]]) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path, d = sample
    got: dict[str, list[Any]] = {}
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            got.setdefault(channel.topic, []).append(msg)
    np.testing.assert_array_equal([m.position for m in got["/desired/joint_states"]], d["q"])
    np.testing.assert_array_equal([m.effort for m in got["/measured/joint_states"]], d["tau3"])
    for name, values in d["flats"].items():
        fields = FLAT_TYPES[name].field_names
        rows = [[float(getattr(m, f)) for f in fields] for m in got[flat_topic(name)]]
        np.testing.assert_array_equal(rows, values)
    w = got["/force_sensor/wrench"]
    assert {m.header.frame_id for m in w} == {"force_sensor"}
    np.testing.assert_array_equal(
        [[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for m in w], d["force"]
    )
    (traj,) = got["/trajectory"]
    np.testing.assert_array_equal([p.velocities for p in traj.points], d["traj"][1])


def test_reads_a_file_written_by_mcap_ros2(tmp_path: Path) -> None:
    """Another writer's CDR of the same types (no data CRC, schemas in chunks) reads the same."""
    from mcap_ros2.writer import Writer

    d = sample_data(25)
    path = tmp_path / "theirs.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        js = writer.register_msgdef(
            "sensor_msgs/msg/JointState", schema_text("sensor_msgs/msg/JointState")
        )
        te = writer.register_msgdef(TRACKING_ERROR.name, schema_text(TRACKING_ERROR.name))
        for i, t in enumerate(d["t"].tolist()):
            header = {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": ""}
            message = {"header": header, "name": list(NAMES2), "position": d["q"][i].tolist()}
            message |= {"velocity": d["dq"][i].tolist(), "effort": []}
            writer.write_message("/js", js, message, log_time=t, publish_time=t, sequence=i)
            row = dict(
                zip(TRACKING_ERROR.field_names, d["flats"][TRACKING_ERROR.name][i], strict=True)
            )
            writer.write_message("/e", te, {"header": header, **row}, log_time=t)
        writer.finish()
    contents = read_mcap(path)
    np.testing.assert_array_equal(contents.joint_states("/js").position, d["q"])
    np.testing.assert_array_equal(contents.flat("/e").matrix(), d["flats"][TRACKING_ERROR.name])


def test_generic_fallback_for_varying_frame_ids(tmp_path: Path) -> None:
    """JointStates whose layout changes between messages decode one by one, still exactly."""
    from mcap_ros2.writer import Writer

    rng = np.random.default_rng(3)
    q = rng.standard_normal((6, 2))
    path = tmp_path / "frames.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        js = writer.register_msgdef(
            "sensor_msgs/msg/JointState", schema_text("sensor_msgs/msg/JointState")
        )
        for i in range(6):
            header = {"stamp": {"sec": i, "nanosec": 0}, "frame_id": "f" * i}
            message = {"header": header, "name": list(NAMES2), "position": q[i].tolist()}
            message |= {"velocity": [], "effort": []}
            writer.write_message("/js", js, message, log_time=i * 10**9)
        writer.finish()
    states = read_mcap(path).joint_states("/js")
    np.testing.assert_array_equal(states.position, q)
    assert states.velocity.shape == (6, 0)


def test_empty_file_has_no_topics(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    with McapOutput(path) as out:
        out.add_metadata("rtcli", {"command": "nothing"})
    contents = read_mcap(path)
    assert contents.topics == ()
    assert contents.start_ns is None


def test_topic_without_messages(tmp_path: Path) -> None:
    path = tmp_path / "none.mcap"
    with McapOutput(path) as out:
        out.write_flat("/e", TRACKING_ERROR, np.zeros(0, dtype=np.int64), np.zeros((0, 6)))
        out.write_joint_states(
            "/js", [], NAMES2, position=np.zeros((0, 2)), velocity=np.zeros((0, 2))
        )
    contents = read_mcap(path)
    assert contents.flat("/e").t_ns.shape == (0,)
    assert contents.flat("/e").values["arm"].shape == (0,)
    assert contents.joint_states("/js").position.shape[0] == 0


def test_schema_texts_are_known_and_normalise() -> None:
    for name in [*FLAT_TYPES, "sensor_msgs/msg/JointState", "geometry_msgs/msg/WrenchStamped"]:
        text = schema_text(name)
        assert known_schema(name, "ros2msg", text)
        assert not known_schema(name, "ros2idl", text)
    # a ros2-style text with comments, short names and blank lines is the same definition
    ros2_style = (
        "# This is a message that holds data to describe the state of joints.\n\n"
        "std_msgs/Header header\n\nstring[] name\nfloat64[] position  # rad or m\n"
        "float64[] velocity\nfloat64[] effort\n\n" + "=" * 80 + "\nMSG: std_msgs/Header\n"
        "# Standard metadata\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
        + "=" * 80
        + "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
    )
    assert known_schema("sensor_msgs/msg/JointState", "ros2msg", ros2_style)
    changed = ros2_style.replace("float64[] effort", "float32[] effort")
    assert not known_schema("sensor_msgs/msg/JointState", "ros2msg", changed)
    assert normalize_schema("x/msg/Y", "Z[] z")["x/msg/Y"] == ("x/msg/Z[] z",)


def test_flat_type_declaration_is_checked() -> None:
    with pytest.raises(ValueError, match="declared twice"):
        from rtcli.io.ros2_types import flat_type

        flat_type(TRACKING_ERROR.name, [("a", "float64")])
    with pytest.raises(ValueError, match="bad field"):
        flat_type("rtcli_msgs/msg/Bad", [("a", "string")])


def test_writer_rejects_bad_arrays(tmp_path: Path) -> None:
    with McapOutput(tmp_path / "x.mcap") as out:
        with pytest.raises(ValueError, match="shape"):
            out.write_flat("/e", TRACKING_ERROR, [0, 1], np.zeros((2, 5)))
        with pytest.raises(ValueError, match="decrease"):
            out.write_flat("/e", TRACKING_ERROR, [1, 0], np.zeros((2, 6)))
        with pytest.raises(ValueError, match="integer"):
            out.write_flat("/e", TRACKING_ERROR, [0.5, 1.0], np.zeros((2, 6)))
        with pytest.raises(ValueError, match="differ"):
            out.write_flat("/e", TRACKING_ERROR, [0], {"arm": np.zeros(1)})
        out.write_flat("/e", TRACKING_ERROR, [0], np.zeros((1, 6)))
        with pytest.raises(ValueError, match="twice"):
            out.write_flat("/e", TRACKING_ERROR, [0], np.zeros((1, 6)))


MIXED = FlatType(
    "rtcli_msgs/msg/MixedForTest",
    (("a", "float64"), ("flag", "bool"), ("b", "float32"), ("n", "int32"), ("c", "float64")),
)


@settings(max_examples=60, deadline=None)
@given(
    values=hnp.arrays(
        np.float64,
        st.tuples(st.integers(0, 12), st.just(len(CONTROL_STATE.fields))),
        elements=st.floats(allow_nan=False, width=64),
    ),
    start=st.integers(0, 10**12),
)
def test_flat_encode_decode_property(
    tmp_path_factory: pytest.TempPathFactory, values: np.ndarray, start: int
) -> None:
    path = tmp_path_factory.mktemp("prop") / "p.mcap"
    t = start + np.arange(values.shape[0], dtype=np.int64) * 7_000_000
    with McapOutput(path) as out:
        out.write_flat("/s", CONTROL_STATE, t, values)
    series = read_mcap(path).flat("/s", CONTROL_STATE)
    np.testing.assert_array_equal(series.t_ns, t)
    np.testing.assert_array_equal(series.matrix().reshape(values.shape), values)


@settings(max_examples=40, deadline=None)
@given(
    data=st.lists(
        st.tuples(
            st.floats(allow_nan=False, width=64),
            st.booleans(),
            st.floats(allow_nan=False, width=32),
            st.integers(-(2**31), 2**31 - 1),
            st.floats(allow_nan=True, width=64),
        ),
        max_size=8,
    )
)
def test_mixed_layout_matches_generic_codec(data: list[tuple[Any, ...]]) -> None:
    """The vectorised layout and the one-message codec give the same bytes, both ways."""
    from rtcli.io.cdr import decode, encode
    from rtcli.io.ros2_types import MSG_DEFS, flat_layout

    types = {**MSG_DEFS, MIXED.name: MIXED.msgdef}
    layout = flat_layout(MIXED)
    n = len(data)

    def fill(records: np.ndarray) -> None:
        records["sec"] = np.arange(n)
        records["nanosec"] = 7
        for i, (name, _) in enumerate(MIXED.fields):
            records[name] = [row[i] for row in data]

    payloads = layout.encode(n, fill)
    for i, row in enumerate(data):
        message = {"header": {"stamp": {"sec": i, "nanosec": 7}, "frame_id": ""}}
        message |= {name: row[k] for k, (name, _) in enumerate(MIXED.fields)}
        encoded = encode(types, MIXED.name, message)
        assert encoded == payloads[i].tobytes()
        decoded = decode(types, MIXED.name, encoded)
        assert decoded["flag"] == row[1] and decoded["n"] == row[3]
    assert layout.first_mismatch(payloads) == -1


def test_reads_unchunked_messages(sample: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    """Messages outside chunks (another writer's choice) read the same."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    path, d = sample
    with path.open("rb") as f:
        messages = [
            (m.log_time, m.data)
            for _, c, m in make_reader(f).iter_messages()
            if c.topic == "/desired/joint_states"
        ]
    flat = tmp_path / "unchunked.mcap"
    with flat.open("wb") as f:
        writer = Writer(f, use_chunking=False)
        writer.start(profile="ros2", library="another-tool")
        text = schema_text("sensor_msgs/msg/JointState").encode()
        sid = writer.register_schema("sensor_msgs/msg/JointState", "ros2msg", text)
        channel = writer.register_channel("/js", "cdr", sid)
        for t, data in messages:
            writer.add_message(channel, log_time=t, data=data, publish_time=t)
        writer.finish()
    states = read_mcap(flat).joint_states("/js")
    np.testing.assert_array_equal(states.t_ns, d["t"])
    np.testing.assert_array_equal(states.position, d["q"])


@settings(max_examples=60, deadline=None)
@given(
    points=st.integers(0, 40),
    joints=st.integers(0, 4),
    frame=st.text(max_size=9),
    names=st.lists(st.text(max_size=5), max_size=3),
    seed=st.integers(0, 2**16),
)
def test_trajectory_columns_match_the_generic_codec(
    points: int, joints: int, frame: str, names: list[str], seed: int
) -> None:
    """Points as Columns encode to the bytes of the point-by-point codec, whatever the
    phase they start at (frame and joint names shift it), and decode back as Columns."""
    from rtcli.io.cdr import Columns, decode, encode
    from rtcli.io.ros2_types import MSG_DEFS

    rng = np.random.default_rng(seed)
    q, dq, ddq = (rng.standard_normal((points, joints)) for _ in range(3))
    sec = rng.integers(0, 2**31 - 1, points).astype(np.int32)
    nanosec = rng.integers(0, 10**9, points).astype(np.uint32)
    header = {"stamp": {"sec": 1, "nanosec": 2}, "frame_id": frame}
    one_by_one = [
        {
            "positions": q[i],
            "velocities": dq[i],
            "accelerations": ddq[i],
            "effort": np.zeros(0),
            "time_from_start": {"sec": int(sec[i]), "nanosec": int(nanosec[i])},
        }
        for i in range(points)
    ]
    columns = Columns(
        points,
        {
            "positions": q,
            "velocities": dq,
            "accelerations": ddq,
            "effort": np.zeros((points, 0)),
            "time_from_start": Columns(points, {"sec": sec, "nanosec": nanosec}),
        },
    )
    name = "trajectory_msgs/msg/JointTrajectory"
    expected = encode(
        MSG_DEFS, name, {"header": header, "joint_names": names, "points": one_by_one}
    )
    assert encode(MSG_DEFS, name, {"header": header, "joint_names": names, "points": columns}) == (
        expected
    )
    decoded = decode(MSG_DEFS, name, expected)["points"]
    assert len(decoded) == points
    if points > 1:
        assert isinstance(decoded, Columns)
        np.testing.assert_array_equal(decoded["positions"], q)
        np.testing.assert_array_equal(decoded["accelerations"], ddq)
        np.testing.assert_array_equal(decoded["time_from_start"]["sec"], sec)
        np.testing.assert_array_equal(decoded["time_from_start"]["nanosec"], nanosec)
