"""rtcli's own MCAP container against the `mcap` library and `mcap-ros2-support`.

The file is the one `rtcli replay` writes (every channel, message, metadata record and
attachment: `Run.to_mcap`; the true tracking error's topic beside the encoders'), for
the four-wave path (23.8 s) and for a path of about 1,000 s (the four-wave spec's wave
repeated `--waves` times: 999.6 s, 142,801 samples), fixed gains. Side by side, medians
of repeats, with ratios to rtcli:

* writing: rtcli (the run's arrays encoded as CDR a chunk at a time, zstd, indexes, every
  CRC, the atomic rename); `mcap`'s `Writer` given the very payloads of rtcli's file
  already CDR-encoded (so that only the container is compared: the same schemas,
  channels, messages, metadata and attachments, zstd chunks of the same 1 MiB, every CRC);
  `mcap-ros2-support`'s `Writer`, which encodes each message from a dict (the messages
  decoded from rtcli's file beforehand, not timed);
* reading: rtcli's reader (`read_mcap`, CRCs checked, then the run's arrays as
  `rtcli report` takes them: the path, the stored control, the run's signals); `mcap`'s
  raw message iteration (`make_reader(validate_crcs=True).iter_messages()` in file order,
  which is log-time order here: each message's payload, nothing decoded);
  `mcap-ros2-support` decoding every message into Python objects
  (`iter_decoded_messages`); on the long run only with `--ros2-long` (once: minutes).

Checks: the file of `mcap`'s writer reads back in rtcli to the same arrays (the true
error's included); rtcli's and mcap_ros2's decoded tracking errors are the same numbers.

    python benchmarks/bench_mcap.py [--repeats 7] [--long-repeats 3] [--waves 168]
        [--no-long] [--ros2-long]
"""

# mypy: disable-error-code="no-untyped-call"
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import rtcli
from rtcli.io.mcap import read_mcap
from rtcli.io.robot_files import read_run, read_stored_control, read_trajectory
from rtcli.io.ros2_types import TRACKING_ERROR

ROOT = Path(__file__).resolve().parent.parent
FOUR_WAVES = ROOT / "trajectories" / "four-waves.yaml"
CHUNK_SIZE = 1 << 20
"""rtcli's chunk size, bytes (`McapOutput`'s default): mcap's writer is given the same."""


# ------------------------------------------------------------------------------- the files


def long_spec(folder: Path, waves: int) -> Path:
    """The four-wave spec with `waves` waves (168: about 1,000 s)."""
    text = FOUR_WAVES.read_text()
    if "\nwaves: 4" not in text:
        raise SystemExit(f"{FOUR_WAVES} no longer says `waves: 4`")
    spec = folder / "long.yaml"
    spec.write_text(text.replace("\nwaves: 4", f"\nwaves: {waves}", 1))
    return spec


def run_of(spec: Path) -> rtcli.Run:
    """The fixed-gain replay of a spec's path (the feedforward computed here)."""
    return rtcli.replay(rtcli.feedforward(rtcli.skew_sine(spec)))


@dataclass(frozen=True)
class Contents:
    """What a file holds, as `mcap` reads it: header profile, schemas (id, name, encoding,
    data), channels (id, topic, message encoding, schema id, metadata), messages in file
    order (channel id, log time, publish time, sequence, payload), metadata (name, data)
    and attachments (name, media type, data, log and create time)."""

    profile: str
    schemas: list[tuple[int, str, str, bytes]]
    channels: list[tuple[int, str, str, int, dict[str, str]]]
    messages: list[tuple[int, int, int, int, bytes]]
    metadata: list[tuple[str, dict[str, str]]]
    attachments: list[tuple[str, str, bytes, int, int]]


def contents_of(path: Path) -> Contents:
    """Everything of an MCAP file, read by `mcap` (not timed)."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        summary = reader.get_summary()
        assert summary is not None
        schemas = [(s.id, s.name, s.encoding, s.data) for s in summary.schemas.values()]
        channels = [
            (c.id, c.topic, c.message_encoding, c.schema_id, dict(c.metadata))
            for c in summary.channels.values()
        ]
        messages = [
            (m.channel_id, m.log_time, m.publish_time, m.sequence, m.data)
            for _, _, m in reader.iter_messages(log_time_order=False)
        ]
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
        attachments = [
            (a.name, a.media_type, a.data, a.log_time, a.create_time)
            for a in reader.iter_attachments()
        ]
    return Contents(header.profile, schemas, channels, messages, metadata, attachments)


# ------------------------------------------------------------------------------- writing


def write_mcap(path: Path, contents: Contents) -> None:
    """The file by `mcap`'s writer from payloads already encoded: zstd chunks of
    `CHUNK_SIZE`, every CRC (the data section's too, as rtcli writes it)."""
    from mcap.writer import CompressionType, Writer

    with path.open("wb") as f:
        writer = Writer(
            f, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD, enable_data_crcs=True
        )
        writer.start(profile=contents.profile, library="bench_mcap")
        schema_ids = {
            old: writer.register_schema(name, encoding, data)
            for old, name, encoding, data in contents.schemas
        }
        channel_ids = {
            old: writer.register_channel(topic, encoding, schema_ids[schema], metadata)
            for old, topic, encoding, schema, metadata in contents.channels
        }
        for channel, log_time, publish_time, sequence, data in contents.messages:
            writer.add_message(channel_ids[channel], log_time, data, publish_time, sequence)
        for name, data in contents.metadata:
            writer.add_metadata(name, data)
        for name, media_type, data, log_time, create_time in contents.attachments:
            writer.add_attachment(create_time, log_time, name, media_type, data)
        writer.finish()


@dataclass(frozen=True)
class Ros2Messages:
    """The messages of a file as mcap_ros2's writer takes them: per channel id, its
    topic, schema name and text; messages in file order (channel id, log time, publish
    time, sequence, the message as a dict)."""

    channels: dict[int, tuple[str, str, str]]
    messages: list[tuple[int, int, int, int, dict[str, Any]]]


def as_dict(message: Any) -> Any:
    """A decoded ROS 2 message (mcap_ros2's objects) as nested dicts and lists."""
    if hasattr(message, "__slots__"):
        return {name: as_dict(getattr(message, name)) for name in message.__slots__}
    if isinstance(message, list):
        return [as_dict(m) for m in message]
    return message


def ros2_messages(path: Path) -> Ros2Messages:
    """Every message of the file decoded by mcap_ros2, as dicts (not timed)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    channels: dict[int, tuple[str, str, str]] = {}
    messages = []
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, m, decoded in reader.iter_decoded_messages(log_time_order=False):
            assert schema is not None
            channels[channel.id] = (channel.topic, schema.name, schema.data.decode())
            messages.append((channel.id, m.log_time, m.publish_time, m.sequence, as_dict(decoded)))
    return Ros2Messages(channels, messages)


def write_mcap_ros2(path: Path, contents: Contents, ros2: Ros2Messages) -> None:
    """The file by mcap_ros2's writer, each message encoded from its dict."""
    from mcap_ros2.writer import Writer

    with path.open("wb") as f:
        writer = Writer(f, chunk_size=CHUNK_SIZE)
        schemas = {
            channel: writer.register_msgdef(name, text)
            for channel, (_, name, text) in ros2.channels.items()
        }
        topics = {channel: topic for channel, (topic, _, _) in ros2.channels.items()}
        for channel, log_time, publish_time, sequence, message in ros2.messages:
            writer.write_message(
                topics[channel],
                schemas[channel],
                message,
                log_time=log_time,
                publish_time=publish_time,
                sequence=sequence,
            )
        for name, data in contents.metadata:
            writer.add_metadata(name, data)
        for name, media_type, data, log_time, create_time in contents.attachments:
            writer.add_attachment(create_time, log_time, name, media_type, data)
        writer.finish()


# ------------------------------------------------------------------------------- reading


def read_rtcli(path: Path) -> tuple[Any, Any, Any]:
    """rtcli's reader: the file (every CRC checked), then the run's arrays as `rtcli
    report` takes them."""
    contents = read_mcap(path)
    trajectory = read_trajectory(contents)
    return trajectory, read_stored_control(contents, trajectory), read_run(contents)


def read_mcap_raw(path: Path) -> int:
    """`mcap`'s raw iteration (CRCs checked; in file order, which rtcli writes in log-time
    order: `mcap`'s default re-sorts by log time, about twice the time): bytes of every
    message's payload."""
    from mcap.reader import make_reader

    total = 0
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for _, _, message in reader.iter_messages(log_time_order=False):
            total += len(message.data)
    return total


def read_mcap_ros2(path: Path) -> list[list[float]]:
    """mcap_ros2's decoding of every message; the tracking errors' numbers."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    fields = TRACKING_ERROR.field_names
    errors = []
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        for _, channel, _, message in reader.iter_decoded_messages(log_time_order=False):
            if channel.topic == "/tracking_error":
                errors.append([getattr(message, k) for k in fields])
    return errors


# --------------------------------------------------------------------------------- timing


def alternating(ways: dict[str, Callable[[], Any]], repeats: int) -> dict[str, tuple[float, Any]]:
    """Per way, the median wall time (s) over `repeats`, the ways taken in turn within each
    repeat (so that a busy spell of the machine falls on all of them), and its last
    result."""
    times: dict[str, list[float]] = {name: [] for name in ways}
    last: dict[str, Any] = {}
    for _ in range(max(1, repeats)):
        for name, way in ways.items():
            start = time.perf_counter()
            last[name] = way()
            times[name].append(time.perf_counter() - start)
    return {name: (statistics.median(times[name]), last[name]) for name in ways}


def same_run(a: tuple[Any, Any, Any], b: tuple[Any, Any, Any]) -> bool:
    """Whether two reads of a run file gave the same arrays."""

    def arrays(read: tuple[Any, Any, Any]) -> list[np.ndarray]:
        trajectory, stored, run = read
        return [trajectory.q, stored.u_stored, stored.parameters, run.e, run.u_applied,
                run.e_true, run.de_true]  # fmt: skip

    return all(np.array_equal(x, y) for x, y in zip(arrays(a), arrays(b), strict=True))


def compare(name: str, run: rtcli.Run, folder: Path, repeats: int, ros2_repeats: int) -> None:
    """Write and read one run file every way; print the table (mcap_ros2 only if
    `ros2_repeats`)."""
    ours, theirs, ros2_file = (folder / f"{name}-{w}.mcap" for w in ("rtcli", "mcap", "ros2"))
    run.to_mcap(ours, force=True)
    contents = contents_of(ours)
    write = alternating(
        {"rtcli": lambda: run.to_mcap(ours, force=True),
         "mcap": lambda: write_mcap(theirs, contents)},
        repeats,
    )  # fmt: skip
    read = alternating({"rtcli": lambda: read_rtcli(ours), "mcap": lambda: read_mcap_raw(ours)},
                       repeats)  # fmt: skip
    checks = [
        "mcap's file reads back in rtcli to the same arrays: "
        f"{same_run(read['rtcli'][1], read_rtcli(theirs))}"
    ]
    if ros2_repeats > 0:
        ros2 = ros2_messages(ours)
        write |= alternating({"mcap_ros2": lambda: write_mcap_ros2(ros2_file, contents, ros2)},
                             ros2_repeats)  # fmt: skip
        read |= alternating({"mcap_ros2": lambda: read_mcap_ros2(ours)}, ros2_repeats)
        record = read["rtcli"][1][2]
        same = np.array_equal(np.array(read["mcap_ros2"][1]), np.hstack([record.e, record.de]))
        checks.append(f"mcap_ros2's tracking errors equal rtcli's: {same}")
    print(
        f"\n{name}: {run.samples:,} samples, {len(contents.messages):,} messages on "
        f"{len(contents.channels)} channels, {ours.stat().st_size / 1e6:.1f} MB "
        f"(mcap's file {theirs.stat().st_size / 1e6:.1f} MB); medians of {repeats}"
        + (f" (mcap_ros2: {ros2_repeats})" if ros2_repeats else ", mcap_ros2 not run")
    )
    print(f"  {'':<8}" + "".join(f"{k:>22}" for k in write))
    for what, times in (("write", write), ("read", read)):
        base = times["rtcli"][0]
        cells = [f"{t * 1e3:>10.1f} ms ({t / base:>4.1f}×)" for t, _ in times.values()]
        print(f"  {what:<8}" + "".join(f"{c:>22}" for c in cells))
    for line in checks:
        print(f"  {line}")


def machine_load() -> str:
    """The 1-minute load average against the cores (others' work shows in the timings)."""
    return f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="runs per figure, four waves")
    parser.add_argument("--long-repeats", type=int, default=3, help="runs per figure, long")
    parser.add_argument("--waves", type=int, default=168, help="waves of the long path")
    parser.add_argument("--no-long", action="store_true", help="only the four-wave run")
    parser.add_argument(
        "--ros2-long",
        action="store_true",
        help="run mcap_ros2 on the long run too (once: several minutes)",
    )
    args = parser.parse_args()
    print(f"start: {machine_load()}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        compare(
            "four-wave run", run_of(FOUR_WAVES), folder, args.repeats, max(1, args.repeats // 2)
        )
        if not args.no_long:
            run = run_of(long_spec(folder, args.waves))
            ros2 = 1 if args.ros2_long else 0
            compare(f"{args.waves}-wave run", run, folder, args.long_repeats, ros2)
    print(f"\nend: {machine_load()}")


if __name__ == "__main__":
    main()
