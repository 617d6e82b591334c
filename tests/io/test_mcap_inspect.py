"""`rtcli inspect`: the table for a good file, `Error: …` and exit 1 for a bad one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer
from typer.testing import CliRunner

from rtcli.cli import inspect_cmd
from rtcli.io.mcap_file import McapOutput
from rtcli.io.ros2_types import TRACKING_ERROR


def _app() -> typer.Typer:
    app = typer.Typer()
    app.command("inspect")(inspect_cmd.inspect)

    @app.callback()
    def _root() -> None:
        """Test root."""

    return app


def _good(path: Path) -> Path:
    t = np.arange(3, dtype=np.int64) * 500_000_000
    with McapOutput(path) as out:
        out.add_metadata("rtcli", {"command": "rtcli replay", "seed": "3"})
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


def test_inspect_shows_topics_metadata_attachments(tmp_path: Path) -> None:
    result = CliRunner().invoke(_app(), ["inspect", str(_good(tmp_path / "run.mcap"))])
    assert result.exit_code == 0, result.output
    out = result.stdout
    for text in (
        "/desired/joint_states",
        "sensor_msgs/msg/JointState",
        "rtcli_msgs/msg/TrackingError",
        "1.000",
        "seed=3",
        "command=rtcli replay",
        "profile.yaml",
        "application/yaml",
        "time span",
    ):
        assert text in out, text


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
