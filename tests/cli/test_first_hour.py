"""What a new user meets in the first hour: shipped names from any folder, `trajectory
list`, the wrong kind of YAML, a taught path that misses its points, messages that say
what happened, and `model modes --json`."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from rtcli.cli.app import app
from rtcli.io.mcap import read_mcap
from rtcli.io.robot_files import read_trajectory
from rtcli.io.shipped import shipped_file

TRAJECTORIES = shipped_file("trajectories", "skew-sine.yaml").parent
SWEEPS = shipped_file("sweeps", "load-model-error.yaml").parent
PROFILE = shipped_file("profiles", "rt-robot.yaml")


def run(*args: str | Path) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exception is None or isinstance(result.exception, SystemExit)
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture
def elsewhere(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder without profiles/ or trajectories/ beside it."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_shipped_specs_and_scripts_by_name_from_any_folder(elsewhere: Path) -> None:
    code, out, _ = run("trajectory", "skew-sine", "four-waves.yaml", "-o", "four.mcap")
    assert code == 0 and out.startswith("four.mcap: 3401 samples")
    code, out, _ = run("trajectory", "skew-sine", "skew-sine", "-o", "one.mcap")  # no suffix
    assert code == 0 and out.startswith("one.mcap: 1001 samples")
    code, out, _ = run("replay", "skew-sine.yaml", "-o", "run.mcap", "-q", "-p", "rt-robot")
    assert code == 0 and out.startswith("run.mcap: 1001 samples, RMS error")
    # a file of that name in the current folder comes first
    (elsewhere / "skew-sine.yaml").write_text((TRAJECTORIES / "four-waves.yaml").read_text())
    code, out, _ = run("trajectory", "skew-sine", "skew-sine.yaml", "-o", "local.mcap")
    assert code == 0 and out.startswith("local.mcap: 3401 samples")
    np.testing.assert_array_equal(
        read_trajectory(read_mcap(elsewhere / "local.mcap")).q,
        read_trajectory(read_mcap(elsewhere / "four.mcap")).q,
    )


def test_an_unknown_name_lists_the_shipped_ones(elsewhere: Path) -> None:
    code, out, err = run("trajectory", "skew-sine", "five-waves.yaml", "-o", "x.mcap")
    assert (code, out) == (1, "")
    assert err.splitlines() == [
        "Error: five-waves.yaml: no such trajectory spec file",
        "Hint: shipped trajectory specs, usable by name from any folder: four-waves.yaml, "
        "skew-sine.yaml; 'rtcli trajectory list' describes them",
    ]
    code, _, err = run("replay", "-p", "big-robot.yaml", "-o", "x.mcap")
    assert code == 1 and err.splitlines() == [
        "Error: big-robot.yaml: no such profile file",
        "Hint: shipped profiles, usable by name from any folder: rt-robot.yaml",
    ]


def test_trajectory_list_describes_every_shipped_file() -> None:
    code, out, _ = run("trajectory", "list")
    assert code == 0
    lines = out.splitlines()
    specs = lines.index(
        "trajectory specs (use 'rtcli trajectory skew-sine' or 'rtcli replay' with it), "
        f"in {TRAJECTORIES}:"
    )
    scripts = lines.index(
        "operator scripts (teach it with 'rtcli teach', then replay the teach file), "
        f"in {TRAJECTORIES}:"
    )
    sweeps = lines.index(f"sweep specs (run it with 'rtcli sweep'), in {SWEEPS}:")
    assert specs == 0 < scripts < sweeps
    shipped = sorted(TRAJECTORIES.glob("*.yaml")) + sorted(SWEEPS.glob("*.yaml"))
    assert len(shipped) == 6
    for path in shipped:
        description = yaml.safe_load(path.read_text())["description"]
        (line,) = [line for line in lines if line.split()[0] == path.name]
        assert line.endswith(f"  {description}")
        section = sweeps if path.parent == SWEEPS else scripts if "operator" in path.name else specs
        assert max(s for s in (specs, scripts, sweeps) if s < lines.index(line)) == section


@pytest.mark.parametrize(
    ("argv", "error", "hint"),
    [
        (
            ["replay", "SCRIPT", "-o", "x.mcap"],
            "SCRIPT: this is an operator script, not a trajectory spec",
            "teach it with 'rtcli teach', then replay the teach file",
        ),
        (
            ["replay", "PROFILE", "-o", "x.mcap"],
            "PROFILE: this is a profile, not a trajectory spec",
            "give it with --profile (check it with 'rtcli profile check')",
        ),
        (
            ["teach", "SPEC", "-o", "x.mcap"],
            "SPEC: this is a trajectory spec, not an operator script",
            "use 'rtcli trajectory skew-sine' or 'rtcli replay' with it",
        ),
        (
            ["profile", "check", "SCRIPT"],
            "SCRIPT: this is an operator script, not a profile",
            "teach it with 'rtcli teach', then replay the teach file",
        ),
    ],
)
def test_the_wrong_kind_of_yaml_names_the_command_that_takes_it(
    elsewhere: Path, argv: list[str], error: str, hint: str
) -> None:
    files = {
        "SCRIPT": TRAJECTORIES / "operator-four-points.yaml",
        "PROFILE": PROFILE,
        "SPEC": TRAJECTORIES / "four-waves.yaml",
    }
    argv = [str(files.get(a, a)) for a in argv]
    for k, v in files.items():
        error = error.replace(k, str(v))
    code, out, err = run(*argv)
    assert code == 1 and out == ""
    assert err.splitlines()[0] == f"Error: {error}"
    if argv[0] != "profile":
        assert err.splitlines()[1:] == [f"Hint: {hint}"]
    assert not (elsewhere / "x.mcap").exists()


def _fast_hand(folder: Path) -> Path:
    """One point, a hand too fast for the robot's limits: the path misses the point."""
    script = yaml.safe_load((TRAJECTORIES / "operator-four-points.yaml").read_text())
    script["points"] = [{"turntable": 0.3, "arm": 0.2}]
    script["hand"]["speed"] = 1.0
    script["rest_after"] = 0.3
    path = folder / "operator-fast.yaml"
    path.write_text(yaml.safe_dump(script))
    return path


def test_a_taught_path_that_misses_its_points_is_a_failure(elsewhere: Path) -> None:
    script = _fast_hand(elsewhere)
    code, out, err = run("teach", script, "-o", "teach.mcap")
    assert (code, out) == (1, "")
    error, hint = err.splitlines()
    assert error.startswith("Error: the taught path misses point(s) 1 of 1 (worst passage ")
    assert error.endswith("tolerance 0.001 rad, 0.001 m); teach.mcap is not written")
    assert hint.startswith("Hint: the guided motion was clamped at the design limits for ")
    assert hint.endswith("--allow-missed-points writes the path anyway")
    assert not (elsewhere / "teach.mcap").exists()
    code, out, err = run("teach", script, "-o", "teach.mcap", "--allow-missed-points")
    assert code == 0
    assert out.splitlines()[1].startswith("misses point(s) 1 of 1 (worst passage ")
    assert "passes" not in out
    assert err.startswith("Warning: the guided motion was clamped")
    teach = read_mcap(elsewhere / "teach.mcap").metadata["teach"]
    assert max(json.loads(teach["passage_error"])[0]) > 0.001


def test_a_duration_between_samples_is_said(elsewhere: Path) -> None:
    spec = (TRAJECTORIES / "skew-sine.yaml").read_text().replace("duration: 2.8", "duration: 2.801")
    assert spec != (TRAJECTORIES / "skew-sine.yaml").read_text()
    (elsewhere / "odd.yaml").write_text(spec)
    code, out, err = run("trajectory", "skew-sine", "odd.yaml", "-o", "odd.mcap")
    assert code == 0 and out.startswith("odd.mcap: 1002 samples, 7.007 s")
    assert err == (
        "Warning: 3 segment boundaries fall between samples, the first where segment 1 "
        "ends, t = 3.1510 s: durations are not multiples of the 7 ms sample time; the "
        "motions keep their durations and the path ends padded at rest to 7.007 s\n"
    )
    code, _, err = run("replay", "odd.yaml", "-o", "odd-run.mcap", "-q")
    assert code == 0 and err.startswith("Warning: 3 segment boundaries fall between samples")
    code, _, err = run("trajectory", "skew-sine", "skew-sine.yaml", "-o", "even.mcap")
    assert code == 0 and err == ""


def test_a_stroke_longer_than_the_travel_says_so(elsewhere: Path) -> None:
    (elsewhere / "long.yaml").write_text(
        "start: {turntable: 0.0, arm: -0.25}\n"
        "segments:\n"
        "  - {duration: 3.0, arm: {stroke: 0.75}}\n"
        "  - {duration: 3.0, arm: {stroke: -0.75}}\n"
    )
    code, _, err = run("trajectory", "skew-sine", "long.yaml", "-o", "x.mcap")
    assert code == 1
    assert err.splitlines()[0] == (
        "Error: long.yaml: arm: the path spans 0.750 m (-0.250 to 0.500 m), more than the "
        "stroke of 0.635 m (-0.270 to 0.365 m); shorten the strokes (no start position fits)"
    )
    assert "move the start" not in err


def test_model_modes_json_gives_the_lowest_flexible_mode_of_each_axis() -> None:
    code, out, _ = run("model", "modes", "--json")
    assert code == 0
    positions = json.loads(out)["positions"]
    assert [p["x"] for p in positions] == [-0.27, 0.0, 0.365]
    for p in positions:
        for axis in ("rotation", "translation"):
            flexible = [m["frequency"] for m in p["modes"] if m["axis"] == axis and not m["rigid"]]
            assert p[f"lowest_{axis}_hz"] == min(flexible)
    middle = positions[1]
    assert middle["lowest_rotation_hz"] == pytest.approx(18.2, abs=0.2)  # the paper's
    translation = [p["lowest_translation_hz"] for p in positions]
    assert min(translation) > 105.0 and max(translation) < 140.0  # 110-134 Hz over the stroke
    code, out, _ = run("model", "modes", "--model", "control", "--x", "0", "--json")
    (control,) = json.loads(out)["positions"]
    assert control["lowest_translation_hz"] is None  # the 3-DOF arm is one rigid mass
    assert math.isfinite(control["lowest_rotation_hz"])


def test_a_teach_report_gives_moments_only_for_a_sensor_that_measures_them(
    tmp_path: Path,
) -> None:
    from rtcli.io.mcap import McapOutput
    from rtcli.io.profile_yaml import load_profile
    from rtcli.io.robot_files import Provenance, seconds_to_ns, write_provenance

    data = yaml.safe_load(PROFILE.read_text())
    data["force_sensor"]["calibration"] = (0.05 * np.eye(6)).tolist()  # forces and moments
    six = tmp_path / "six-axis.yaml"
    six.write_text(yaml.safe_dump(data))
    t_ns = seconds_to_ns(np.arange(5) * 0.007)
    force, torque = np.zeros((5, 3)), np.zeros((5, 3))
    force[2], torque[3] = [3.0, 4.0, 0.0], [0.0, 0.0, 2.0]
    for profile, name in ((PROFILE, "three"), (six, "six")):
        with McapOutput(tmp_path / f"{name}.mcap") as out:
            provenance = Provenance("teach", "rtcli teach", {}, 0, load_profile(profile))
            write_provenance(out, provenance)
            out.write_wrench("/force_sensor/wrench", t_ns, "force_sensor", force, torque)
    code, out, _ = run("report", tmp_path / "three.mcap")
    assert code == 0 and "force sensor: peak |F| 5 N, a 3-D sensor: no moments measured" in out
    code, out, _ = run("report", tmp_path / "six.mcap")
    assert code == 0 and "force sensor: peak |F| 5 N, peak |τ| 2 N m" in out
    code, out, _ = run("report", tmp_path / "six.mcap", "--json")
    assert json.loads(out)["force_sensor"] == {"peak_force": 5.0, "peak_torque": 2.0}
