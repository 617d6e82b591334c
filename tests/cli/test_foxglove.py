"""Every kind of file rtcli writes, read by Foxglove's own readers and by rosbags.

`foxglove-check` (../shared/tools/foxglove-check: @mcap/core's indexed and streaming
readers with every CRC, @foxglove/rosmsg's ros2msg parser, the CDR reader) runs when
RTCLI_FOXGLOVE_CHECK names its installed folder; `.ci/run` installs it and also sets
RTCLI_REQUIRE_FOXGLOVE_CHECK=1, so that CI fails instead of skipping when it is missing.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from rtcli.cli.app import app
from rtcli.io.mcap import read_mcap

TRAJECTORIES = Path(__file__).resolve().parents[2] / "trajectories"
KINDS = ("trajectory", "voltages", "run", "adaptive", "teach", "sweep")

SHORT_PATH = """\
description: one short skew-sine wave
start: {turntable: -0.1, arm: 0.0}
rest_before: 0.07
dwell: 0.07
rest_after: 0.07
segments:
  - {duration: 0.7, turntable: {stroke: 0.1}, arm: {stroke: 0.1}}
  - {duration: 0.7, turntable: {stroke: -0.1}, arm: {stroke: -0.1}}
"""


def _rtcli(*args: str | Path) -> None:
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One small file of each kind."""
    folder = tmp_path_factory.mktemp("foxglove")
    out = {kind: folder / f"{kind}.mcap" for kind in KINDS}
    spec = folder / "short.yaml"
    spec.write_text(SHORT_PATH)
    script = yaml.safe_load((TRAJECTORIES / "operator-four-points.yaml").read_text())
    script["points"] = [{"turntable": -0.4, "arm": -0.1}]
    script["rest_after"] = 0.3
    operator = folder / "operator-one-point.yaml"
    operator.write_text(yaml.safe_dump(script))
    _rtcli("trajectory", "skew-sine", spec, "-o", out["trajectory"])
    _rtcli("feedforward", out["trajectory"], "-o", out["voltages"])
    _rtcli("replay", out["voltages"], "-o", out["run"], "-q")
    _rtcli("replay", out["voltages"], "-o", out["adaptive"], "--adaptive", "-q")
    _rtcli("teach", operator, "-o", out["teach"])
    sweep = folder / "sweep.yaml"
    sweep.write_text("grid:\n  path: [short.yaml]\n  adaptive: [false, true]\n")
    _rtcli("sweep", sweep, "-o", out["sweep"], "-q", "--workers", "1")
    return out


def foxglove_check() -> Path:
    """The installed foxglove-check folder; skips (or fails, when CI requires it) without."""
    folder = os.environ.get("RTCLI_FOXGLOVE_CHECK")
    required = os.environ.get("RTCLI_REQUIRE_FOXGLOVE_CHECK") == "1"
    if not folder or shutil.which("node") is None:
        message = "foxglove-check not installed (set RTCLI_FOXGLOVE_CHECK, see .ci/run)"
        if required:
            pytest.fail(message + ", but RTCLI_REQUIRE_FOXGLOVE_CHECK=1")
        pytest.skip(message)
    script = Path(folder) / "validate.js"
    assert script.is_file(), f"{script} missing"
    return script


def test_foxglove_reads_and_decodes_every_kind_of_file(files: dict[str, Path]) -> None:
    script = foxglove_check()
    paths = [str(files[k]) for k in KINDS]
    done = subprocess.run(
        ["node", str(script), *paths], capture_output=True, text=True, timeout=300, check=False
    )
    assert done.returncode == 0, done.stdout + done.stderr
    reports = re.split(r"^(?=\S)", done.stdout, flags=re.MULTILINE)
    by_file = {r.splitlines()[0]: r for r in reports if r.strip()}
    assert sorted(by_file) == sorted(f"{k}.mcap" for k in KINDS)
    for kind in KINDS:
        contents = read_mcap(files[kind])
        messages = sum(t.count for t in contents.topics)
        channels = len(contents.topics)
        report = by_file[f"{kind}.mcap"]
        assert f"indexed OK: {messages} msgs, {channels} channels" in report, report
        assert f"stream OK: {messages} msgs, footer=true" in report, report


def test_rosbags_decodes_every_message_of_every_kind(files: dict[str, Path]) -> None:
    from rosbags.highlevel import AnyReader

    for kind in KINDS:
        contents = read_mcap(files[kind])
        counts = {t.topic: t.count for t in contents.topics}
        decoded = dict.fromkeys(counts, 0)
        with AnyReader([files[kind]]) as reader:
            for connection, stamp, raw in reader.messages():
                message = reader.deserialize(raw, connection.msgtype)
                if connection.topic == "/robot_description":  # a String: no header
                    assert stamp == 0 and message.data.startswith("<?xml")
                else:
                    stamp_ns = message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
                    assert stamp_ns == stamp
                decoded[connection.topic] += 1
        assert decoded == counts, kind
