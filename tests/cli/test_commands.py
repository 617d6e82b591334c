"""The pipeline's commands as a user runs them: messages, exit codes, files."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from rtcli import __version__
from rtcli.cli.app import app
from rtcli.core.control.parameters import FEEDBACK_GAINS
from rtcli.core.paths.skew_sine import sample
from rtcli.io.mcap import read_mcap
from rtcli.io.profile_yaml import load_profile, shipped_file
from rtcli.io.robot_files import read_run, read_stored_control
from rtcli.io.trajectory_spec import load_skew_sine

PROFILE = shipped_file("profiles", "rt-robot.yaml")
SKEW = shipped_file("trajectories", "skew-sine.yaml")
FOUR = shipped_file("trajectories", "four-waves.yaml")


def rtcli(*args: str | Path) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of one command."""
    result = CliRunner().invoke(app, [str(a) for a in args])
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


def edited_profile(tmp_path: Path, edit: object) -> Path:
    """A copy of the default profile with `edit(data)` applied."""
    data = yaml.safe_load(PROFILE.read_text())
    edit(data)  # type: ignore[operator]
    out = tmp_path / "edited.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A trajectory, voltages and run file of the single skew-sine wave."""
    folder = tmp_path_factory.mktemp("pipeline")
    out = {name: folder / f"{name}.mcap" for name in ("path", "voltages", "run")}
    assert rtcli("trajectory", "skew-sine", SKEW, "-o", out["path"])[0] == 0
    assert rtcli("feedforward", out["path"], "-o", out["voltages"])[0] == 0
    assert rtcli("replay", out["voltages"], "-o", out["run"], "--adaptive", "-q")[0] == 0
    return out


def test_version_and_help() -> None:
    code, out, _ = rtcli("--version")
    assert code == 0 and out.strip() == f"rtcli {__version__}"
    for command in ("replay", "feedforward", "teach", "report", "inspect"):
        code, out, _ = rtcli(command, "--help")
        assert code == 0 and "Example" in out


def test_profile_check_lists_every_problem_with_file_and_key(tmp_path: Path) -> None:
    def edit(data: dict) -> None:  # type: ignore[type-arg]
        data["arm"]["moving_mass"] = -22.0
        data["arm"]["stroke_max"] = 0.9  # 1.17 m of stroke on a 1.02 m encoder
        data["controller"]["sample_time"] = 0.0
        data["rotation"]["motor"]["resistance"] = float("nan")
        data["rotation"]["motor"]["colour"] = "red"
        data["translation"]["spindle"]["lead"] = "fast"
        del data["translation"]["nut_mass"]

    bad = edited_profile(tmp_path, edit)
    code, out, err = rtcli("profile", "check", PROFILE, bad)
    assert code == 1
    assert f"{PROFILE}: ok" in out
    assert "Traceback" not in err
    lines = [line.removeprefix("Error: ") for line in err.splitlines()]
    expected = [
        f"{bad}: rotation.motor.colour: unknown key; expected one of: resistance, inductance, "
        "torque_constant, emf_constant, rotor_inertia, viscous_friction, coulomb_friction, "
        "voltage_limit, encoder_resolution, tacho_noise",
        f"{bad}: rotation.motor.resistance: nan: expected a finite number",
        f"{bad}: translation.spindle.lead: 'fast': expected a number",
        f"{bad}: translation.nut_mass: missing",
        f"{bad}: arm.moving_mass: -22 kg: expected > 0",
        f"{bad}: controller.sample_time: 0 s: expected > 0",
    ]
    for line in expected:
        assert line in lines
    assert len([line for line in lines if line.startswith(str(bad))]) == len(expected)


def test_cross_field_problems_of_a_profile(tmp_path: Path) -> None:
    def edit(data: dict) -> None:  # type: ignore[type-arg]
        data["arm"]["stroke_max"] = 0.9
        data["controller"]["adaptation"]["lyapunov_q"][0][0] = -1.0

    code, _, err = rtcli("profile", "check", edited_profile(tmp_path, edit))
    assert code == 1
    assert "arm.stroke_max: stroke 1.17 m is longer than the encoder" in err
    assert "controller.adaptation.lyapunov_q: must be positive definite" in err


def test_profile_show_json_has_the_derived_figures() -> None:
    import json

    code, out, _ = rtcli("profile", "show", "--json")
    assert code == 0
    derived = json.loads(out)["derived"]
    assert derived["gear_ratio"] == 200.0
    f = derived["lowest_eigenfrequencies_extended"]["0 kg"]["x=+0.000"]["rotation"]
    assert f == pytest.approx(18.2, abs=0.2)


def test_model_modes_json_and_bad_position() -> None:
    import json

    code, out, _ = rtcli("model", "modes", "--model", "control", "--x", "0", "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["coordinates"] == ["phi0", "gamma", "x"]
    code, _, err = rtcli("model", "modes", "--x", "0.5")
    assert code == 1 and "Error: --x 0.5 m: outside the stroke [-0.27, 0.365] m" in err


def test_a_trajectory_file_reads_back_in_rosbags_with_the_same_numbers(
    files: dict[str, Path],
) -> None:
    from rosbags.highlevel import AnyReader

    expected = sample(load_skew_sine(SKEW, load_profile().profile).path)
    with AnyReader([files["path"]]) as reader:
        messages = {c.topic: [] for c in reader.connections}  # type: ignore[var-annotated]
        for connection, stamp, raw in reader.messages():
            messages[connection.topic].append((stamp, reader.deserialize(raw, connection.msgtype)))
    ((_, path),) = messages["/trajectory"]
    assert list(path.joint_names) == ["turntable", "arm"]
    positions = np.array([p.positions for p in path.points])
    np.testing.assert_array_equal(positions, expected.q)
    np.testing.assert_array_equal(np.array([p.velocities for p in path.points]), expected.dq)
    np.testing.assert_array_equal(np.array([p.accelerations for p in path.points]), expected.ddq)
    desired = messages["/desired/joint_states"]
    assert [t for t, _ in desired] == [round(t * 1e9) for t in expected.t]
    np.testing.assert_array_equal(np.array([m.position for _, m in desired]), expected.q)


def test_same_command_same_bytes(
    files: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    shutil.copy(files["path"], tmp_path / "first.mcap")
    assert rtcli("trajectory", "skew-sine", SKEW, "-o", files["path"], "--force")[0] == 0
    assert (tmp_path / "first.mcap").read_bytes() == files["path"].read_bytes()
    runs = []
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        monkeypatch.chdir(tmp_path / folder)
        assert rtcli("replay", files["voltages"], "-o", "run.mcap", "--adaptive", "-q")[0] == 0
        runs.append((tmp_path / folder / "run.mcap").read_bytes())
    assert runs[0] == runs[1]


def test_an_existing_output_is_kept_without_force(files: dict[str, Path]) -> None:
    before = files["run"].read_bytes()
    code, _, err = rtcli("replay", files["voltages"], "-o", files["run"], "-q")
    assert code == 1
    assert f"Error: {files['run']}: exists; use --force to overwrite" in err
    assert files["run"].read_bytes() == before


def test_a_path_beyond_the_limits_is_refused_with_the_remedy(tmp_path: Path) -> None:
    spec = tmp_path / "fast.yaml"
    spec.write_text(
        "start: {turntable: 0.0, arm: -0.2}\n"
        "segments:\n"
        "  - duration: 0.6\n"
        "    arm: {stroke: 0.39}\n"
    )
    code, _, err = rtcli("trajectory", "skew-sine", spec, "-o", tmp_path / "x.mcap")
    assert code == 1
    assert "segment 1, arm: peak velocity 1.30 m/s exceeds 1.0 m/s; lengthen the segment" in err
    assert not (tmp_path / "x.mcap").exists()


def test_feedforward_needs_a_trajectory(files: dict[str, Path], tmp_path: Path) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("not an mcap file")
    code, _, err = rtcli("feedforward", text, "-o", tmp_path / "v.mcap")
    assert code == 1 and err.startswith(f"Error: {text}")
    code, _, err = rtcli("feedforward", files["run"], "-o", tmp_path / "v.mcap")
    assert code == 0  # a run holds /trajectory too


def test_voltages_hold_the_control_states_and_initial_parameters(files: dict[str, Path]) -> None:
    stored = read_stored_control(read_mcap(files["voltages"]))
    p = load_profile().profile
    assert stored.parameters[FEEDBACK_GAINS].tolist() == [
        p.controller.pd.kp_rotation_motor,
        p.controller.pd.kp_turntable,
        p.controller.pd.kp_arm,
        p.controller.pd.kd_rotation_motor,
        p.controller.pd.kd_turntable,
        p.controller.pd.kd_arm,
    ]
    # the motor leads the turntable by the gear ratio (and a little windup)
    ratio = stored.q_d[:, 0] / np.where(stored.q_d[:, 1] == 0.0, np.nan, stored.q_d[:, 1])
    assert np.nanmedian(ratio) == pytest.approx(200.0, rel=1e-3)


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--load", "60"], "Error: --load 60 kg: expected 0 to 50 kg (the arm's maximum load)"),
        (["--adaptation-scale", "0"], "Error: --adaptation-scale 0: expected a finite number > 0"),
        (["--model-error", "-0.3"], "Error: --model-error and --model-load apply when replay"),
    ],
)
def test_replay_refuses_bad_options(
    files: dict[str, Path], tmp_path: Path, option: list[str], message: str
) -> None:
    code, _, err = rtcli("replay", files["voltages"], "-o", tmp_path / "r.mcap", *option)
    assert code == 1
    assert err.startswith(message)
    assert not (tmp_path / "r.mcap").exists()


def test_update_every_zero_is_out_of_range(files: dict[str, Path], tmp_path: Path) -> None:
    code, _, err = rtcli(
        "replay", files["voltages"], "-o", tmp_path / "r.mcap", "--update-every", "0"
    )
    assert code == 1  # read, but out of its range
    assert err.startswith("Error: --update-every 0: expected 1 to 514,287 samples (")
    assert "MAX_UPDATE_EVERY" not in err  # the number and what it is, not the constant's name


def test_voltages_of_another_profile_are_refused(files: dict[str, Path], tmp_path: Path) -> None:
    def edit(data: dict) -> None:  # type: ignore[type-arg]
        data["controller"]["pd"]["kp_arm"] = 2000.0

    other = edited_profile(tmp_path, edit)
    code, _, err = rtcli("replay", files["voltages"], "-o", tmp_path / "r.mcap", "-p", other)
    assert code == 1
    assert "was made with profile 'rt-robot'" in err and f"--profile {other} is another" in err


def test_a_diverging_run_keeps_its_samples_and_exits_3(tmp_path: Path) -> None:
    def edit(data: dict) -> None:  # type: ignore[type-arg]
        data["controller"]["pd"]["kd_rotation_motor"] = 50.0

    unstable = edited_profile(tmp_path, edit)
    out = tmp_path / "run.mcap"
    code, _, err = rtcli("replay", FOUR, "-o", out, "-p", unstable, "-q")
    assert code == 3
    assert err.startswith("Error: the run diverged at t = ")
    assert "on the turntable: tracking error" in err
    contents = read_mcap(out)
    run = contents.metadata["run"]
    assert run["diverged"] == "true" and run["diverged_axis"] == "turntable"
    assert math.isclose(
        float(run["diverged_time"]), float(err.split("t = ")[1].split(" s")[0]), abs_tol=1e-3
    )
    record = read_run(contents)
    assert 0 < record.t.shape[0] == int(run["samples"]) < 3401


def test_replaying_a_run_continues_from_its_adapted_state(
    files: dict[str, Path], tmp_path: Path
) -> None:
    first = read_mcap(files["run"])
    second_path = tmp_path / "second.mcap"
    assert rtcli("replay", files["run"], "-o", second_path, "--adaptive", "-q")[0] == 0
    second = read_mcap(second_path)
    assert second.metadata["run"]["generation"] == "2"
    np.testing.assert_array_equal(
        read_stored_control(first).parameters,
        second.flat("/control/parameters").matrix()[0],
    )


@pytest.mark.slow
def test_replay_with_no_input_is_the_papers_four_wave_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, _ = rtcli("replay", "-q")
    assert code == 0
    assert out.startswith("run.mcap: 3401 samples, RMS error turntable ")
    assert read_mcap(tmp_path / "run.mcap").has_topic("/tracking_error")


def test_feedforward_of_an_mcap_without_a_trajectory(tmp_path: Path) -> None:
    from rtcli.io.mcap import McapOutput

    empty = tmp_path / "empty.mcap"
    with McapOutput(empty) as out:
        out.add_metadata("rtcli", {"kind": "run", "version": "0.1.0"})
    code, _, err = rtcli("feedforward", empty, "-o", tmp_path / "v.mcap")
    assert code == 1
    assert err.startswith(f"Error: {empty}") and "/trajectory" in err


def test_help_starts_without_the_heavy_modules() -> None:
    import subprocess
    import sys

    probe = (
        "import sys, rtcli.cli.app; "
        "print(sorted(m for m in ('scipy', 'mcap', 'matplotlib', 'rosbags') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_a_path_where_the_arm_stands_still(tmp_path: Path) -> None:
    spec = tmp_path / "turntable-only.yaml"
    spec.write_text(
        "start: {turntable: -0.5, arm: 0.0}\n"
        "segments:\n"
        "  - {duration: 2.45, turntable: {stroke: 1.0}}\n"
        "  - {duration: 2.45, turntable: {stroke: -1.0}}\n"
    )
    code, out, _ = rtcli("replay", spec, "-o", tmp_path / "r.mcap", "-q")
    assert code == 0 and "RMS error turntable" in out


def test_without_feedforward_only_the_gains_adapt(files: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "pd.mcap"
    assert (
        rtcli("replay", files["voltages"], "-o", out, "--adaptive", "--no-feedforward", "-q")[0]
        == 0
    )
    contents = read_mcap(out)
    history = contents.flat("/control/parameters").matrix()
    assert np.array_equal(history[:, :11], np.repeat(history[:1, :11], len(history), axis=0))
    before = read_stored_control(read_mcap(files["voltages"])).u_stored
    np.testing.assert_array_equal(read_stored_control(contents).u_stored, before)


def test_a_negative_seed_is_out_of_range(tmp_path: Path) -> None:
    code, _, err = rtcli("replay", SKEW, "-o", tmp_path / "r.mcap", "--seed", "-5")
    assert code == 1 and err == "Error: --seed -5: expected an integer >= 0\n"


def test_an_unwritable_folder_is_a_clear_error(tmp_path: Path) -> None:
    code, _, err = rtcli("trajectory", "skew-sine", SKEW, "-o", "/proc/rtcli-test.mcap")
    assert code == 1
    assert err.startswith("Error: /proc/rtcli-test.mcap: cannot write: ")


def test_a_diverged_run_is_not_replayed_and_no_base_for_a_gate(tmp_path: Path) -> None:
    def edit(data: dict) -> None:  # type: ignore[type-arg]
        data["controller"]["pd"]["kd_rotation_motor"] = 50.0

    unstable = edited_profile(tmp_path, edit)
    diverged = tmp_path / "diverged.mcap"
    assert rtcli("replay", FOUR, "-o", diverged, "-p", unstable, "-q")[0] == 3
    code, _, err = rtcli("replay", diverged, "-o", tmp_path / "again.mcap", "-q")
    assert code == 1 and f"Error: {diverged} diverged at t = " in err
    healthy = tmp_path / "healthy.mcap"
    assert rtcli("replay", SKEW, "-o", healthy, "-q")[0] == 0
    code, _, err = rtcli("compare", "runs", diverged, healthy, "--fail-if-worse", "0")
    assert code == 4 and "the base run diverged" in err


def test_a_replay_without_a_c_compiler_warns_that_it_runs_the_python_loop(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rtcli.core.control import compiled_loop

    monkeypatch.setenv("RTCLI_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "no-such-compiler")
    compiled_loop._library.cache_clear()
    try:
        code, _, stderr = rtcli("replay", "skew-sine.yaml", "-o", tmp_path / "run.mcap", "-q")
    finally:
        compiled_loop._library.cache_clear()
    assert code == 0, stderr
    from rtcli.core.control.loop_build import install_hint

    assert stderr == (
        f"Warning: no C compiler: 'no-such-compiler' is not on PATH (install one: "
        f"{install_hint()}, or set CC); replays run the Python loop, about 100× slower than "
        "the compiled one\n"
    )
    assert read_run(read_mcap(tmp_path / "run.mcap")).t.shape[0] == 1001
