"""MCAP write/read speed: rtcli's vectorised CDR vs mcap_ros2's own writer and decoder.

Writes N JointState (/desired/joint_states) and N TrackingError (/tracking_error) messages
both ways, reads them back both ways, and prints messages/s (median of the repeats) side by
side with the ratio; also checks that both decoders give the same numbers.

Run: python benchmarks/bench_mcap.py [--samples 20000] [--repeats 7]
"""

# mypy: disable-error-code="no-untyped-call"
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rtcli.io.mcap import McapOutput, read_mcap
from rtcli.io.ros2_types import TRACKING_ERROR, schema_text

NAMES = ["turntable", "arm"]


def _data(n: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {
        "t": np.arange(n, dtype=np.int64) * 7_000_000,
        "q": rng.standard_normal((n, 2)),
        "dq": rng.standard_normal((n, 2)),
        "e": rng.standard_normal((n, 6)),
    }


def write_rtcli(path: Path, d: dict[str, np.ndarray]) -> None:
    with McapOutput(path, force=True) as out:
        out.write_joint_states(
            "/desired/joint_states", d["t"], NAMES, position=d["q"], velocity=d["dq"]
        )
        out.write_flat("/tracking_error", TRACKING_ERROR, d["t"], d["e"])


def write_mcap_ros2(path: Path, d: dict[str, np.ndarray]) -> None:
    from mcap_ros2.writer import Writer

    with path.open("wb") as f:
        writer = Writer(f)
        js = writer.register_msgdef(
            "sensor_msgs/msg/JointState", schema_text("sensor_msgs/msg/JointState")
        )
        te = writer.register_msgdef(TRACKING_ERROR.name, schema_text(TRACKING_ERROR.name))
        fields = TRACKING_ERROR.field_names
        for i, t in enumerate(d["t"].tolist()):
            header = {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": ""}
            writer.write_message(
                "/desired/joint_states",
                js,
                {
                    "header": header,
                    "name": NAMES,
                    "position": d["q"][i].tolist(),
                    "velocity": d["dq"][i].tolist(),
                    "effort": [],
                },
                log_time=t,
                publish_time=t,
                sequence=i,
            )
            row = d["e"][i].tolist()
            message = {"header": header, **dict(zip(fields, row, strict=True))}
            writer.write_message(
                "/tracking_error", te, message, log_time=t, publish_time=t, sequence=i
            )
        writer.finish()


def read_rtcli(path: Path) -> tuple[np.ndarray, np.ndarray]:
    contents = read_mcap(path)
    js = contents.joint_states("/desired/joint_states")
    te = contents.flat("/tracking_error", TRACKING_ERROR)
    return js.position, te.matrix()


def read_mcap_ros2(path: Path) -> tuple[np.ndarray, np.ndarray]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    q, e = [], []
    fields = TRACKING_ERROR.field_names
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            if channel.topic == "/desired/joint_states":
                q.append(msg.position)
            else:
                e.append([getattr(msg, k) for k in fields])
    return np.array(q), np.array(e)


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    d = _data(args.samples)
    messages = 2 * args.samples
    with tempfile.TemporaryDirectory() as tmp:
        ours, theirs = Path(tmp) / "rtcli.mcap", Path(tmp) / "mcap_ros2.mcap"
        w_ours = _median_time(lambda: write_rtcli(ours, d), args.repeats)
        w_theirs = _median_time(lambda: write_mcap_ros2(theirs, d), max(3, args.repeats // 2))
        r_ours = _median_time(lambda: read_rtcli(ours), args.repeats)
        r_theirs = _median_time(lambda: read_mcap_ros2(ours), max(3, args.repeats // 2))
        q1, e1 = read_rtcli(ours)
        q2, e2 = read_mcap_ros2(ours)
        q3, e3 = read_rtcli(theirs)
        same = all(np.array_equal(a, b) for a, b in ((q1, q2), (e1, e2), (q1, q3), (e1, e3)))
        sizes = (ours.stat().st_size, theirs.stat().st_size)
    print(f"{args.samples} JointState + {args.samples} TrackingError messages, median of repeats")
    print(f"{'':8}{'rtcli':>14}{'mcap_ros2':>14}{'ratio':>9}")
    for what, a, b in (("write", w_ours, w_theirs), ("read", r_ours, r_theirs)):
        print(f"{what:8}{messages / a:>12,.0f}/s{messages / b:>12,.0f}/s{b / a:>8.1f}x")
    print(f"file size: rtcli {sizes[0]:,} B, mcap_ros2 {sizes[1]:,} B")
    print(f"decoded numbers identical across writers and readers: {same}")


if __name__ == "__main__":
    main()
