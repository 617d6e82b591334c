"""`rtcli teach` end to end: the file, and teach → feedforward → replay."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from rtcli.cli import teach_cmd
from rtcli.cli.app import app
from rtcli.io.mcap import read_mcap
from rtcli.io.robot_files import read_provenance, read_run, read_trajectory

TRAJECTORIES = Path(__file__).resolve().parents[2] / "trajectories"
SESSION = TRAJECTORIES / "operator-four-points.yaml"


def _app() -> typer.Typer:
    """The rtcli app, with `teach` registered if app.py does not (yet) register it."""
    if not any(c.name == "teach" for c in app.registered_commands):
        app.command("teach")(teach_cmd.teach)
    return app


def _run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(_app(), list(args))
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture(scope="module")
def taught(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("teach") / "teach.mcap"
    code, stdout, stderr = _run("teach", str(SESSION), "-o", str(out), "--seed", "3")
    assert code == 0, stdout + stderr
    assert "passes the 4 points (worst passage " in stdout
    return out


def test_teach_file_holds_the_session_and_the_path(taught: Path) -> None:
    contents = read_mcap(taught)
    for topic in (
        "/trajectory",
        "/desired/joint_states",
        "/measured/joint_states",
        "/force_sensor/bridges",
        "/force_sensor/wrench",
    ):
        assert contents.has_topic(topic), topic
    assert contents.topic_type("/force_sensor/wrench") == "geometry_msgs/msg/WrenchStamped"
    wrench = contents.wrenches("/force_sensor/wrench")
    bridges = contents.flat("/force_sensor/bridges")
    assert bridges.t_ns.shape == wrench.t_ns.shape
    assert np.abs(np.asarray(wrench.force)).max() > 10.0  # N: the operator pushed
    info = read_provenance(contents)
    assert info.kind == "teach" and info.seed == 3 and info.command.endswith("teach")
    teach = contents.metadata["teach"]
    assert teach["clamped"] == "false" and teach["clamped_samples_arm"] == "0"
    path = read_trajectory(contents)
    np.testing.assert_allclose(np.diff(path.t), 0.007, rtol=1e-6)
    assert "spec.yaml" in contents.attachments


def test_same_seed_same_bytes(
    taught: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    files = []
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        monkeypatch.chdir(tmp_path / name)
        assert _run("teach", str(SESSION), "-o", "teach.mcap", "--seed", "3")[0] == 0
        files.append((tmp_path / name / "teach.mcap").read_bytes())
    assert files[0] == files[1]


def test_teach_feedforward_replay_tracks_like_a_skew_sine(taught: Path, tmp_path: Path) -> None:
    voltages, run, reference = (tmp_path / n for n in ("v.mcap", "run.mcap", "ref.mcap"))
    assert _run("feedforward", str(taught), "-o", str(voltages))[0] == 0
    assert _run("replay", str(voltages), "-o", str(run), "-q")[0] == 0
    spec = TRAJECTORIES / "skew-sine.yaml"
    assert _run("replay", str(spec), "-o", str(reference), "-q")[0] == 0
    taught_rms = np.sqrt(np.mean(read_run(read_mcap(run)).e ** 2, axis=0))
    skew_rms = np.sqrt(np.mean(read_run(read_mcap(reference)).e ** 2, axis=0))
    # similar speeds (the session's peaks 0.5 rad/s, 0.22 m/s; the skew-sine's 0.71, 0.36)
    ratio = taught_rms / skew_rms
    assert np.all((ratio > 1.0 / 4.0) & (ratio < 4.0)), (taught_rms, skew_rms)


def test_existing_output_and_bad_script_are_refused(taught: Path, tmp_path: Path) -> None:
    code, _, stderr = _run("teach", str(SESSION), "-o", str(taught))
    assert code == 1 and "exists; use --force" in stderr
    bad = tmp_path / "operator-bad.yaml"
    bad.write_text(SESSION.read_text().replace("arm: 0.25}", "arm: 0.5}"))
    code, _, stderr = _run("teach", str(bad), "-o", str(tmp_path / "x.mcap"))
    assert code == 1
    assert f"Error: {bad}: points[1].arm: 0.5 m: expected" in stderr
    assert not (tmp_path / "x.mcap").exists()
    code, _, stderr = _run("teach", str(tmp_path / "none.yaml"), "-o", str(tmp_path / "x.mcap"))
    assert code == 1 and "no such operator script" in stderr


def test_recorded_force_session(tmp_path: Path) -> None:
    out = tmp_path / "rec.mcap"
    code, stdout, stderr = _run(
        "teach", str(TRAJECTORIES / "operator-recorded-force.yaml"), "-o", str(out)
    )
    assert code == 0, stdout + stderr
    path = read_trajectory(read_mcap(out))
    assert np.ptp(path.q, axis=0).min() > 0.1  # both axes moved
