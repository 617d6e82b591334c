"""Hostile inputs, generated (never committed): MCAP files with honest CRCs around content
that asks for too much or lies, and YAML that asks for unbounded work.

Each generator writes one file and returns its path. The MCAP files are assembled record by
record here (not by rtcli's writer, which refuses to write such things), so that every CRC
holds and only the content is hostile.
"""

from __future__ import annotations

import math
import os
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

MAGIC = b"\x89MCAP0\r\n"


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def _string(value: str) -> bytes:
    data = value.encode()
    return struct.pack("<I", len(data)) + data


def chunk_record(records: bytes, compression: str, declared: int | None = None) -> bytes:
    """A Chunk record holding `records`, compressed, its CRC honest; `declared` overrides
    the uncompressed size it claims."""
    if compression == "zstd":
        import zstandard

        data = zstandard.ZstdCompressor(level=19).compress(records)
    elif compression == "lz4":
        import lz4.frame

        data = lz4.frame.compress(records, compression_level=16)
    else:
        data = records
    size = len(records) if declared is None else declared
    body = struct.pack("<QQQI", 0, 0, size, zlib.crc32(records)) + _string(compression)
    return _record(0x06, body + struct.pack("<Q", len(data)) + data)


def mcap_file(path: Path, data_records: list[bytes], library: str = "hostile-test") -> Path:
    """Header, `data_records`, DataEnd (with its CRC), an empty summary, footer."""
    header = _record(0x01, _string("ros2") + _string(library))
    data = MAGIC + header + b"".join(data_records)
    data += _record(0x0F, struct.pack("<I", zlib.crc32(data)))
    footer = struct.pack("<BQQQ", 0x02, 20, 0, 0)
    path.write_bytes(data + footer + struct.pack("<I", 0) + MAGIC)
    return path


def message_record(channel: int = 1, t: int = 0, payload: bytes = b"") -> bytes:
    return _record(0x05, struct.pack("<HIQQ", channel, 0, t, t) + payload)


def channel_records() -> list[bytes]:
    text = b"int32 data"
    schema = _record(0x03, struct.pack("<H", 1) + _string("std_msgs/msg/Int32")
                     + _string("ros2msg") + struct.pack("<I", len(text)) + text)  # fmt: skip
    channel = _record(0x04, struct.pack("<HH", 1, 1) + _string("/chatter") + _string("cdr")
                      + struct.pack("<I", 0))  # fmt: skip
    return [schema, channel]


def zstd_bomb(path: Path, size: int = 256 << 20) -> Path:
    """One zstd chunk of `size` zero bytes (a few kB compressed)."""
    return mcap_file(path, [chunk_record(bytes(size), "zstd")])


def lz4_liar(path: Path, claimed: int = 1024, actual: int = 64 << 20) -> Path:
    """An lz4 chunk that claims `claimed` bytes but decompresses to `actual`."""
    return mcap_file(path, [chunk_record(bytes(actual), "lz4", declared=claimed)])


def message_bomb(path: Path, file_size: int) -> Path:
    """As many tiny messages as the content allowance of a file of about `file_size` bytes
    lets a chunk hold (each 31 bytes: no payload), compressed to a few kB, padded to
    `file_size` with an attachment."""
    from rtcli.core.limits import content_allowance

    count = content_allowance(file_size) // 31 - 100
    records = message_record() * count
    chunk = chunk_record(records, "zstd")
    padding = max(0, file_size - len(chunk) - 200)
    body = struct.pack("<QQ", 0, 0) + _string("pad") + _string("") + struct.pack("<Q", padding)
    body += bytes(padding)
    attachment = _record(0x09, body + struct.pack("<I", zlib.crc32(body)))
    return mcap_file(path, [*channel_records(), chunk, attachment])


def many_channels(path: Path, count: int = 65_535) -> Path:
    """As many channels as ids allow (16-bit), each a JointState with one message, all in
    zstd chunks: a few hundred kB asking for a channel's arrays 65,535 times."""
    import numpy as np

    from rtcli.io.cdr import encode
    from rtcli.io.ros2_types import MSG_DEFS, schema_text

    name = "sensor_msgs/msg/JointState"
    header = {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}
    values = np.array([1.0, 2.0])
    message = {"header": header, "name": ["a", "b"], "position": values, "velocity": values,
               "effort": np.zeros(0)}  # fmt: skip
    payload = encode(MSG_DEFS, name, message)
    text = schema_text(name).encode()
    records = [_record(0x03, struct.pack("<H", 1) + _string(name) + _string("ros2msg")
                       + struct.pack("<I", len(text)) + text)]  # fmt: skip
    for i in range(1, count + 1):
        body = struct.pack("<HH", i, 1) + _string(f"/t{i}") + _string("cdr") + struct.pack("<I", 0)
        records += [_record(0x04, body), message_record(i, 0, payload)]
    step = 20_000
    chunks = [
        chunk_record(b"".join(records[k : k + step]), "zstd") for k in range(0, len(records), step)
    ]
    return mcap_file(path, chunks)


# --- rtcli files with altered content (honest CRCs: rewritten by rtcli's own writer) ------

Arrays = dict[str, Any]
Edit = Callable[[Arrays], None]


def rewrite(
    source: Path,
    target: Path,
    *,
    topics: Mapping[str, Edit] | None = None,
    metadata: Mapping[str, Mapping[str, str]] | None = None,
    attachments: Mapping[str, bytes] | None = None,
) -> Path:
    """`source` (an rtcli file) written again to `target` by rtcli's writer, every CRC
    honest, with `topics[name](arrays)` editing a topic's arrays in place (``t_ns`` and its
    fields), metadata records and attachments replaced or added by those given."""
    from rtcli.io.mcap import McapOutput, read_mcap
    from rtcli.io.ros2_types import FLAT_TYPES

    contents = read_mcap(source)
    edits = dict(topics or {})
    with McapOutput(target, force=True) as out:
        for name, record in {**contents.metadata, **(metadata or {})}.items():
            out.add_metadata(name, dict(record))
        blobs = {n: a.data for n, a in contents.attachments.items()} | dict(attachments or {})
        for name, data in blobs.items():
            out.add_attachment(name, "application/yaml", data)
        for info in contents.topics:
            topic, kind = info.topic, info.type_name
            edit = edits.get(topic, lambda arrays: None)
            if kind in FLAT_TYPES:
                series = contents.flat(topic)
                arrays: Arrays = {
                    "t_ns": series.t_ns,
                    **{k: v.copy() for k, v in series.values.items()},
                }
                edit(arrays)
                t = arrays.pop("t_ns")
                out.write_flat(topic, kind, t, arrays)
            elif kind == "sensor_msgs/msg/JointState":
                js = contents.joint_states(topic)
                arrays = {
                    "t_ns": js.t_ns,
                    "position": js.position.copy(),
                    "velocity": js.velocity.copy(),
                }
                edit(arrays)
                out.write_joint_states(
                    topic,
                    arrays["t_ns"],
                    js.names,
                    position=arrays["position"],
                    velocity=arrays["velocity"],
                )
            elif kind == "trajectory_msgs/msg/JointTrajectory":
                jt = contents.joint_trajectory(topic)
                arrays = {
                    "time_from_start": jt.time_from_start.copy(),
                    "positions": jt.positions.copy(),
                    "velocities": jt.velocities.copy(),
                    "accelerations": jt.accelerations.copy(),
                }
                edit(arrays)
                out.write_joint_trajectory(topic, jt.t_ns, jt.joint_names, **arrays)
            elif kind == "geometry_msgs/msg/WrenchStamped":
                w = contents.wrenches(topic)
                out.write_wrench(topic, w.t_ns, w.frame_id, w.force, w.torque)
            elif kind == "std_msgs/msg/String":
                from rtcli.io.robot_description import read_robot_description
                from rtcli.io.rosbag2.bag import channel_metadata
                from rtcli.io.rosbag2.metadata import LATCHED

                out.write_messages(topic, kind, [0], [{"data": read_robot_description(contents)}],
                                   channel_metadata=channel_metadata(kind, (LATCHED,)))  # fmt: skip
            else:
                raise ValueError(f"cannot rewrite {topic} of {kind}")
    return target


def swap_log_times(
    source: Path, target: Path, topic: str, i: int, j: int, library: str | None = None
) -> Path:
    """`source` copied by mcap's own writer (every CRC honest; the header names `library`,
    by default the source's) with the log times of messages `i` and `j` of `topic` swapped,
    their payloads kept."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with source.open("rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        messages = list(reader.iter_messages(log_time_order=False))
        metadata = list(reader.iter_metadata())
        attachments = list(reader.iter_attachments())
    times = [m.log_time for _, c, m in messages if c.topic == topic]
    times[i], times[j] = times[j], times[i]
    with target.open("wb") as f:
        writer = Writer(f, enable_data_crcs=True)
        writer.start(profile=header.profile, library=library or header.library)
        ids: dict[int, int] = {}
        schemas: dict[int, int] = {}
        k = 0
        for schema, channel, message in messages:
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(
                    schema.name, schema.encoding, schema.data
                )
            if channel.id not in ids:
                ids[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id]
                )
            t = message.log_time
            if channel.topic == topic:
                t = times[k]
                k += 1
            writer.add_message(
                ids[channel.id],
                log_time=t,
                data=message.data,
                publish_time=t,
                sequence=message.sequence,
            )
        for record in metadata:
            writer.add_metadata(record.name, record.metadata)
        for a in attachments:
            writer.add_attachment(0, 0, a.name, a.media_type, a.data)
        writer.finish()
    return target


# --- running rtcli in a child process, its peak memory measured ---------------------------


@dataclass(frozen=True)
class Outcome:
    """Exit code, stdout, stderr and peak resident memory (MB) of one rtcli process."""

    code: int
    stdout: str
    stderr: str
    peak_mb: float


PEAK_REPORT = """
import atexit
def _report_peak():
    with open("/proc/self/status") as status, open({path!r}, "w") as out:
        out.write(next(line for line in status if line.startswith("VmHWM:")))
atexit.register(_report_peak)
"""
"""Run first in the child: at exit, write its peak resident memory (VmHWM) to a file.

Not ru_maxrss: Linux carries the parent's resident size at fork over the exec, so a child
of a large pytest process would report pytest's memory; VmHWM is the new image's own."""


def run_rtcli(
    args: Sequence[str | Path],
    cwd: Path,
    prelude: str = "",
    env: Mapping[str, str] | None = None,
    timeout: float | None = 120.0,
) -> Outcome:
    """`python -m rtcli ARGS` in `cwd` (after `prelude`, Python run first in the child, e.g.
    to inject a fault; with `env` added to the environment), with its own peak memory; a
    child that outlives `timeout` is a failure (killed, `subprocess.TimeoutExpired`),
    never a hang."""
    with (
        tempfile.TemporaryDirectory() as scratch,
        tempfile.TemporaryFile() as out,
        tempfile.TemporaryFile() as err,
    ):
        report = Path(scratch) / "peak"
        code = f"{PEAK_REPORT.format(path=str(report))}\n{prelude}\n"
        code += "from rtcli.cli.app import main\nmain()"
        command = [sys.executable, "-c", code, *map(str, args)]
        environment = None if env is None else {**os.environ, **env}
        proc = subprocess.run(
            command, cwd=cwd, stdout=out, stderr=err, check=False, env=environment,
            timeout=timeout,
        )  # fmt: skip
        out.seek(0)
        err.seek(0)
        peak_kb = float(report.read_text().split()[1]) if report.exists() else math.inf
        return Outcome(
            proc.returncode,
            out.read().decode(errors="replace"),
            err.read().decode(errors="replace"),
            peak_kb / 1024.0,
        )


def start_rtcli(
    args: Sequence[str | Path], cwd: Path, prelude: str = "", **popen: Any
) -> subprocess.Popen[str]:
    """`rtcli ARGS` started in `cwd` (after `prelude`), not waited for: its stdout and
    stderr are pipes."""
    code = f"{prelude}\nfrom rtcli.cli.app import main\nmain()"
    return subprocess.Popen(
        [sys.executable, "-c", code, *map(str, args)], cwd=cwd, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, **popen,
    )  # fmt: skip


def processes_naming(marker: str) -> list[int]:
    """PIDs (from /proc) of the processes whose command line holds `marker` (a forked
    worker has its parent's; the janitor of a sweep's kept runs names their folder)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                cmdline = (entry / "cmdline").read_bytes().decode(errors="replace")
                state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
            except (OSError, IndexError):
                continue
            if marker in cmdline and state != "Z":
                found.append(int(entry.name))
    return found


def children_of(pid: int) -> list[int]:
    """PIDs (from /proc) of the live processes whose parent is `pid`."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                found.append(int(entry.name))
    return found


def gone_within(marker: str, seconds: float) -> list[int]:
    """The processes naming `marker` still alive after waiting up to `seconds` for none."""
    deadline = time.monotonic() + seconds
    while (alive := processes_naming(marker)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return alive
