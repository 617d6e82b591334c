"""Recordings of an exported goal's run, back into report, compare, plot and learn; the
whole loop export → run → record → learn, five times, on the stand-in robot."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from rtcli.core.control.replay import ReplaySettings
from rtcli.core.ros2_control.goal import Recording
from tests.cli.test_commands import rtcli
from tests.ros2.stand_in import record, write_with_rosbags

SETTINGS = ReplaySettings(load=50.0, plant="extended")


@cache
def made(folder: Path) -> tuple[Path, Path, Recording]:
    """The skew-sine path's voltages with the model 30 % stiff, and a recording of its
    goal on the stand-in at 50 kg (the 11-DOF plant)."""
    goal = folder / "voltages.mcap"
    assert rtcli("feedforward", "skew-sine.yaml", "-o", goal, "--model-error", "0.3")[0] == 0
    recording = record(goal, folder / "recording", SETTINGS)
    return goal, folder / "recording", recording


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Recording]:
    return made(tmp_path_factory.mktemp("recordings"))


def report(*args: str | Path) -> dict:  # type: ignore[type-arg]
    code, out, err = rtcli("report", *args, "--json")
    assert (code, err) == (0, ""), err
    return json.loads(out)


def test_the_stand_in_and_replay_under_the_jtc_give_the_same_error(
    files: tuple[Path, Path, Recording], tmp_path: Path
) -> None:
    """The same goal, load, plant and seed: the recording's errors, formed from its joint
    states and table encoder, are the replay's own to rounding."""
    goal, folder, _ = files
    run = tmp_path / "jtc.mcap"
    code, _, err = rtcli("replay", goal, "--controller", "jtc", "--load", "50", "--plant",
                         "extended", "-o", run, "-q")  # fmt: skip
    assert code == 0, err
    recorded, replayed = report(folder, "--goal", goal), report(run)
    assert recorded["kind"] == "recording"
    assert recorded["label"].startswith("recording of goal ")
    for axis in ("turntable", "arm", "rotation_motor"):
        assert recorded["axes"][axis]["rms"] == pytest.approx(replayed["axes"][axis]["rms"],
                                                              rel=1e-9)  # fmt: skip
        assert recorded["axes"][axis]["true"] is None
    assert recorded["payload"]["identified"] == pytest.approx(
        replayed["payload"]["identified"], rel=1e-6
    )


def test_a_recording_made_by_rosbags_is_accepted(
    files: tuple[Path, Path, Recording], tmp_path: Path
) -> None:
    goal, folder, recording = files
    other = write_with_rosbags(recording, tmp_path / "rosbags")
    assert report(other, "--goal", goal)["axes"] == report(folder, "--goal", goal)["axes"]
    only_goal = write_with_rosbags(recording, tmp_path / "no-id", custom=False)
    assert (
        report(only_goal, "--goal", goal)["settings"]["goal"]
        == (recording.custom_data["rtcli.goal"])
    )
    mcap = next(other.glob("*.mcap"))
    assert report(mcap, "--goal", goal)["samples"] == recording.samples


def test_compare_and_plot_take_a_recording(
    files: tuple[Path, Path, Recording], tmp_path: Path
) -> None:
    goal, folder, _ = files
    code, out, err = rtcli("compare", "runs", folder, folder, "--goal", goal, "--json")
    assert code == 0, err
    assert json.loads(out)["runs"][1]["ratio_to_base"]["turntable"]["rms"] == pytest.approx(1.0)
    code, _, err = rtcli("plot", folder, "--goal", goal, "-o", tmp_path / "e.png")
    assert (code, err) == (0, "")


def _broken(recording: Recording, tmp_path: Path, case: str) -> Path:
    stamps = recording.stamps.copy()
    if case == "names":
        return write_with_rosbags(recording, tmp_path / case, names=("table", "carriage"))
    if case == "gap":
        stamps[300:] += 1_000_000_000
        return write_with_rosbags(recording, tmp_path / case, stamps=stamps)
    if case == "reversed":
        stamps[[200, 201]] = stamps[[201, 200]]
        return write_with_rosbags(recording, tmp_path / case, stamps=stamps)
    folder = tmp_path / case
    from rosbags.rosbag2 import StoragePlugin, Writer

    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.set_custom_data("rtcli.goal", recording.custom_data["rtcli.goal"])
    return folder


@pytest.mark.parametrize(
    ("case", "message"),
    [
        (
            "names",
            "/joint_states: has joints ['table', 'carriage', 'table_encoder']; missing "
            "turntable, arm (expected turntable, arm)",
        ),
        ("missing", "no /joint_states"),
        ("gap", "a gap of 1.00"),
        ("reversed", "stamps out of order: sample 201"),
    ],
)
def test_a_recording_that_does_not_fit_is_one_line(
    files: tuple[Path, Path, Recording], tmp_path: Path, case: str, message: str
) -> None:
    goal, _, recording = files
    broken = _broken(recording, tmp_path, case)
    code, out, err = rtcli("report", broken, "--goal", goal)
    assert code == 1 and out == ""
    assert err.startswith("Error: ") and message in err.splitlines()[0]
    assert "Traceback" not in err and len(err.splitlines()) <= 2


def test_a_recording_needs_its_goal(files: tuple[Path, Path, Recording], tmp_path: Path) -> None:
    _, folder, _ = files
    code, _, err = rtcli("report", folder)
    assert code == 1
    assert err.splitlines()[0] == (
        f"Error: {folder}: is a rosbag2 recording; rtcli reads it with the goal it ran"
    )
    other = tmp_path / "other.mcap"
    assert rtcli("feedforward", "four-waves.yaml", "-o", other)[0] == 0
    code, _, err = rtcli("report", folder, "--goal", other)
    assert code == 1
    assert "that is none of the goal file's" in err.splitlines()[0]


def test_five_cycles_of_export_run_record_learn_as_replay_generations_does(
    tmp_path: Path,
) -> None:
    """Four waves at 50 kg, the model 30 % stiff, the 11-DOF plant: learn from each
    recorded run and run the learnt goal, five times; the last run's error is
    `rtcli replay --generations 5 --controller jtc`'s (measured: equal to 1e-9; both
    1.51e-5 rad / 3.87e-6 m as the encoders show it)."""
    goal = tmp_path / "goal-0.mcap"
    assert rtcli("feedforward", "four-waves.yaml", "-o", goal, "--model-error", "0.3")[0] == 0
    for cycle in range(1, 6):
        folder = tmp_path / f"recording-{cycle}"
        record(goal, folder, SETTINGS)
        learnt = tmp_path / f"goal-{cycle}.mcap"
        code, out, err = rtcli("learn", folder, "--goal", goal, "-o", learnt)
        assert code == 0, err
        assert out.startswith(f"{learnt}: learnt from 3404 joint states over 23.8 s")
        last, goal = folder, learnt
    code, _, err = rtcli("replay", tmp_path / "goal-0.mcap", "--controller", "jtc", "--load",
                         "50", "--plant", "extended", "--generations", "5", "-o",
                         tmp_path / "jtc.mcap", "-q")  # fmt: skip
    assert code == 0, err
    recorded = report(last, "--goal", tmp_path / "goal-4.mcap")["axes"]
    replayed = report(tmp_path / "jtc-5.mcap")["axes"]
    for axis, measured in (("turntable", 1.51e-5), ("arm", 3.87e-6)):
        assert recorded[axis]["rms"] == pytest.approx(replayed[axis]["rms"], rel=0.25)
        assert recorded[axis]["rms"] == pytest.approx(measured, rel=0.25)
    assert np.isfinite(recorded["turntable"]["rms"])
