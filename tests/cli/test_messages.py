"""Issue 20's "Tracebacks and messages": each case as the issue writes it, and the rule it
generalises (one `Error:` line, at most one `Hint:`, the number and what it is rather than a
constant's name, the remedy where there is one)."""

from __future__ import annotations

import dataclasses
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner, Result

import rtcli
from rtcli.cli.app import app
from rtcli.io.shipped import shipped_file

ROOT = Path(__file__).resolve().parents[2]


def cli(*args: str | Path) -> Result:
    result = CliRunner().invoke(app, [str(a) for a in args])
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result


def _one_error(result: Result) -> list[str]:
    lines = result.stderr.splitlines()
    assert sum(line.startswith("Error:") for line in lines) == 1, result.stderr
    assert sum(line.startswith("Hint:") for line in lines) <= 1, result.stderr
    return lines


@pytest.fixture(scope="module")
def run_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("messages") / "run.mcap"
    rtcli.replay("skew-sine.yaml").to_mcap(path)
    return path


def test_a_gate_without_its_equals_sign_says_the_form(run_file: Path) -> None:
    result = cli("report", "--max-rms", "turntable", "2e-4", run_file)
    assert result.exit_code == 2
    assert _one_error(result)[0] == (
        "Error: --max-rms 'turntable': expected AXIS=VALUE, e.g. --max-rms turntable=2e-4"
    )


def test_a_trajectory_spec_given_to_sweep_is_named_so(tmp_path: Path) -> None:
    result = cli("sweep", "four-waves.yaml", "-o", tmp_path / "s.mcap")
    assert result.exit_code == 1
    assert _one_error(result) == [
        "Error: four-waves.yaml: this is a shipped trajectory spec, not a sweep spec",
        "Hint: use 'rtcli trajectory skew-sine' or 'rtcli replay' with it",
    ]
    result = cli("replay", "load-model-error.yaml", "-o", tmp_path / "r.mcap")
    assert _one_error(result)[0].endswith("this is a shipped sweep spec, not a trajectory spec")


def test_the_rest_before_the_touch_is_the_tare_and_its_margin(tmp_path: Path) -> None:
    script = shipped_file("trajectories", "operator-four-points.yaml").read_text()
    for rest, ok in (("0.3", True), ("0.29", False)):
        path = tmp_path / f"op-{rest}.yaml"
        path.write_text(re.sub(r"(?m)^rest_before: .*$", f"rest_before: {rest}", script))
        result = cli("teach", path, "-o", tmp_path / f"t-{rest}.mcap")
        if ok:
            assert result.exit_code == 0, result.stderr  # 0.2 s + 0.1 s is 0.3 s
        else:
            assert _one_error(result)[0] == (
                f"Error: {path}: rest_before: 0.29 s: expected at least 0.3 s (the sensor's "
                "tare_time 0.2 s while nobody touches, plus 0.1 s)"
            )


def _run_with(
    monkeypatch: pytest.MonkeyPatch, path: Path, record: dict[str, str], run: rtcli.Run
) -> Path:
    original = rtcli.Run.run_record
    monkeypatch.setattr(rtcli.Run, "run_record", lambda self: {**original(self), **record})
    run.to_mcap(path)
    monkeypatch.undo()
    return path


def test_a_complete_run_that_says_it_diverged_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = rtcli.replay("skew-sine.yaml")
    lying = _run_with(monkeypatch, tmp_path / "lie.mcap", {"diverged": "true"}, run)
    result = cli("report", lying)
    assert result.exit_code == 1
    assert "None" not in result.stderr and "unknown reason" not in result.stderr
    assert _one_error(result)[0] == (
        f"Error: {lying}: metadata 'run.diverged' says the run diverged, but gives no "
        "diverged_time, diverged_axis, diverged_reason"
    )
    whole = {"diverged": "true", "diverged_time": "1.0", "diverged_axis": "arm",
             "diverged_reason": "it did"}  # fmt: skip
    complete = _run_with(monkeypatch, tmp_path / "complete.mcap", whole, run)
    assert _one_error(cli("report", complete))[0].endswith(
        f"yet it holds every sample of its path ({run.samples:,})"
    )
    with pytest.raises(rtcli.InvalidInputError, match="says the run diverged"):
        rtcli.read(complete)


def test_bogus_wave_spans_are_refused_at_the_boundary(tmp_path: Path) -> None:
    path = rtcli.skew_sine("skew-sine.yaml")
    t = path.trajectory

    def with_waves(waves: np.ndarray, name: str) -> Path:
        bogus = dataclasses.replace(path, trajectory=dataclasses.replace(t, waves=waves))
        return bogus.to_mcap(tmp_path / name)

    many = np.column_stack([np.zeros(200_000), np.full(200_000, 1e-3)])
    result = cli("report", with_waves(many, "many.mcap"))
    assert result.exit_code == 1
    assert "lists 200,000 spans; a path has at most MAX_PATH_SEGMENTS = 10,000" in result.stderr
    beyond = np.array([[0.0, 3.0], [3.0, 70.0]])
    assert (
        "holds a span beyond the path (0 to 7 s)"
        in cli("report", with_waves(beyond, "beyond.mcap")).stderr
    )
    backwards = np.array([[3.0, 6.0], [0.0, 3.0]])
    assert (
        "spans out of order or overlapping"
        in cli("report", with_waves(backwards, "backwards.mcap")).stderr
    )


def test_a_missing_output_folder_says_how_to_make_it(tmp_path: Path) -> None:
    result = cli("replay", "skew-sine.yaml", "-o", tmp_path / "newdir" / "x.mcap")
    assert result.exit_code == 1
    assert _one_error(result) == [
        f"Error: {tmp_path}/newdir/x.mcap: folder {tmp_path}/newdir does not exist",
        f"Hint: create it first: mkdir -p {tmp_path}/newdir",
    ]
    (tmp_path / "file").write_text("")
    result = cli("replay", "skew-sine.yaml", "-o", tmp_path / "file" / "x.mcap")
    assert _one_error(result) == [f"Error: {tmp_path}/file/x.mcap: {tmp_path}/file is not a folder"]


def test_profile_check_prints_one_error_line_after_the_problems(tmp_path: Path) -> None:
    text = shipped_file("profiles", "rt-robot.yaml").read_text()
    text = re.sub(r"resistance: 0.45 ", "resistance: -2 ", text, count=1)
    text = re.sub(r"pinion_inertia: 0.00005", "pinion_inertia: abc", text, count=1)
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    result = cli("profile", "check", bad)
    assert result.exit_code == 1
    assert _one_error(result) == [
        f"{bad}: rotation.motor.resistance: -2 ohm: expected > 0",
        f"{bad}: rotation.pinion_inertia: 'abc': expected a number",
        f"Error: {bad}: not a valid profile (2 problems)",
    ]
    result = cli("profile", "check", bad, "rt-robot.yaml")
    assert result.stdout == "rt-robot.yaml: ok\n"
    assert _one_error(result)[-1] == "Error: 1 of 2 profiles are not valid (2 problems)"
    result = cli("replay", "-p", bad, "-o", tmp_path / "r.mcap")  # elsewhere: the list below
    assert _one_error(result) == [
        f"Error: {bad}: 2 problems",
        "  rotation.motor.resistance: -2 ohm: expected > 0",
        "  rotation.pinion_inertia: 'abc': expected a number",
    ]


def test_margins_help_speaks_of_the_modes_its_table_shows() -> None:
    help_text = " ".join(cli("model", "margins", "--help").stdout.split())
    assert "18 Hz mode" not in help_text and "6-16 Hz" in help_text
    modes = [a.turntable_mode.frequency for a in rtcli.margins().analyses if a.turntable_mode]
    assert min(modes) >= 5.95 and max(modes) <= 16.0  # 5.99-14.5 Hz at the 7 ms delay


def test_no_progress_bar_before_a_refused_load(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rtcli.cli import replay_cmd

    drawn: list[str] = []

    def bar(label: str, quiet: bool) -> object:
        drawn.append(label)
        raise AssertionError("a progress bar was drawn")

    monkeypatch.setattr(replay_cmd, "progress_bar", bar)
    result = cli("replay", "skew-sine.yaml", "--load", "60", "-o", tmp_path / "r.mcap")
    assert result.exit_code == 1 and not drawn
    assert _one_error(result) == [
        "Error: --load 60 kg: expected 0 to 50 kg (the arm's maximum load)"
    ]


def test_the_license_is_the_one_the_metadata_names_and_types_are_shipped() -> None:
    license_text = (ROOT / "LICENSE").read_text()
    assert license_text.startswith("MIT License")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == {"text": "MIT"} and project["license-files"] == ["LICENSE"]
    assert (ROOT / "rtcli" / "py.typed").is_file()
