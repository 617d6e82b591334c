"""The command line as a whole: one exit-code rule for every command, and help that reads
like a well-kept CLI's (see rtcli.cli.command_line)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.main import get_command
from typer.testing import CliRunner

from rtcli.cli.app import app
from rtcli.cli.command_line import RtcliCommand, RtcliGroup
from rtcli.io.shipped import shipped_file

SKEW = shipped_file("trajectories", "skew-sine.yaml")
SESSION = shipped_file("trajectories", "operator-four-points.yaml")


def run(*args: str | Path) -> tuple[int, str, str]:
    result = CliRunner(env={"COLUMNS": "80"}).invoke(app, [str(a) for a in args])
    assert not isinstance(result.exception, Exception) or isinstance(
        result.exception, SystemExit
    ), result.exception
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture(scope="module")
def voltages(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("cli")
    assert run("trajectory", "skew-sine", SKEW, "-o", folder / "path.mcap")[0] == 0
    assert run("feedforward", folder / "path.mcap", "-o", folder / "v.mcap")[0] == 0
    return folder / "v.mcap"


# --- exit 2: the command line cannot be read ---------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "error", "hint_command"),
    [
        (["bogus"], "Error: No such command 'bogus'.", "rtcli"),
        (["replay", "--bogus"], "Error: No such option: --bogus", "rtcli replay"),
        (["plot"], "Error: Missing argument 'FILE.mcap...'.", "rtcli plot"),
        (["plot", "a.mcap"], "Error: Missing option '--output' / '-o'.", "rtcli plot"),
        (["inspect", "a", "b"], "Error: Got unexpected extra argument(s) (b)", "rtcli inspect"),
        (
            ["replay", "--load", "abc"],
            "Error: Invalid value for '--load': 'abc' is not a number",
            "rtcli replay",
        ),
        (
            ["replay", "--load", "nan"],
            "Error: Invalid value for '--load': 'nan' is not a finite number",
            "rtcli replay",
        ),
        (
            ["teach", "x.yaml", "-o", "t.mcap", "--seed", "1.5"],
            "Error: Invalid value for '--seed': '1.5' is not an integer",
            "rtcli teach",
        ),
        (
            ["plot", "a.mcap", "-o", "a.png", "--what", "foo"],
            "Error: Invalid value for '--what': 'foo' is not one of errors, path, voltages, "
            "parameters, heatmap",
            "rtcli plot",
        ),
        (
            ["model", "modes", "--model", "foo"],
            "Error: Invalid value for '--model' / '-m': 'foo' is not one of extended, "
            "simulation, control",
            "rtcli model modes",
        ),
        (
            ["model", "modes", "--x", "left"],
            "Error: Invalid value for '--x': 'left' is not a number",
            "rtcli model modes",
        ),
        (
            ["compare", "runs", "a.mcap", "b.mcap", "--fail-if-worse", "much"],
            "Error: Invalid value for '--fail-if-worse': 'much' is not a number",
            "rtcli compare runs",
        ),
        (["replay", "--adaptive=yes"], "Error: Option '--adaptive' does not take a value.", None),
    ],
)
def test_an_unreadable_command_line_exits_2_with_one_error_line(
    argv: list[str], error: str, hint_command: str | None
) -> None:
    code, out, err = run(*argv)
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert lines[0] == error
    if hint_command is not None:
        assert lines[1:] == [f"Hint: see '{hint_command} --help'"]
    assert len(lines) <= 2 and lines[1:2] == [line for line in lines[1:2] if "Hint: " in line]


def test_rtcli_own_usage_errors_exit_2_too(voltages: Path, tmp_path: Path) -> None:
    code, _, err = run("report", voltages, "--max-rms", "elbow=1")
    assert code == 2
    assert err.splitlines()[0].startswith("Error: --max-rms 'elbow=1': unknown axis 'elbow'")
    code, _, err = run("compare", "runs", voltages, voltages, "--axis", "elbow")
    assert code == 2
    assert err == (
        "Error: --axis 'elbow': unknown axis; known axes: turntable, arm, rotation_motor\n"
    )


# --- exit 1: read, but unusable ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "error"),
    [
        (
            ["--update-every", "0"],
            "Error: --update-every 0: expected 1 to 514,287 samples (the samples of the "
            "longest path, an hour at 7 ms: an update that never comes within a run is no "
            "adaptation)",
        ),
        (["--seed", "-1"], "Error: --seed -1: expected an integer >= 0"),
        (["--load", "60"], "Error: --load 60 kg: expected 0 to 50 kg (the arm's maximum load)"),
        (
            ["--adaptation-scale", "-2"],
            "Error: --adaptation-scale -2: expected a finite number > 0",
        ),
    ],
)
def test_replay_values_out_of_range_exit_1(
    voltages: Path, tmp_path: Path, argv: list[str], error: str
) -> None:
    out = tmp_path / "run.mcap"
    code, stdout, err = run("replay", voltages, "-o", out, "-q", *argv)
    assert (code, stdout, err) == (1, "", error + "\n")
    assert not out.exists()


def test_out_of_range_and_unusable_values_of_other_commands_exit_1(
    voltages: Path, tmp_path: Path
) -> None:
    code, _, err = run("teach", SESSION, "-o", tmp_path / "t.mcap", "--seed", "-1")
    assert (code, err) == (1, "Error: --seed -1: expected an integer >= 0\n")
    code, _, err = run("model", "modes", "--load", "60")
    assert code == 1 and err.startswith("Error: --load 60 kg: expected 0 to 50 kg")
    code, _, err = run("plot", voltages, "-o", tmp_path / "x.jpg", "--what", "voltages")
    assert code == 1
    assert err == (
        f"Error: -o {tmp_path / 'x.jpg'}: unknown image format '.jpg'; "
        "expected one of .png, .svg, .pdf\n"
    )
    code, _, err = run("compare", "runs", voltages, voltages, "--fail-if-worse", "-1")
    assert (code, err) == (1, "Error: --fail-if-worse -1: expected a percentage >= 0\n")
    code, _, err = run("inspect", tmp_path / "none.mcap")
    assert code == 1 and err.startswith(f"Error: {tmp_path / 'none.mcap'}")


def test_the_console_script_exits_like_the_tests_see_it() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "rtcli", "replay", "--update-every", "x"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2
    assert done.stderr == (
        "Error: Invalid value for '--update-every': 'x' is not an integer\n"
        "Hint: see 'rtcli replay --help'\n"
    )


# --- help ----------------------------------------------------------------------------------------


def all_commands() -> list[tuple[list[str], object]]:
    """(argv to the command, the click command) for the root, every group and command."""
    found: list[tuple[list[str], object]] = []

    def walk(argv: list[str], command: object) -> None:
        found.append((argv, command))
        for name, sub in getattr(command, "commands", {}).items():
            walk([*argv, name], sub)

    walk([], get_command(app))
    return found


def test_every_command_uses_rtcli_help_and_error_classes() -> None:
    for argv, command in all_commands():
        groups = getattr(command, "commands", None) is not None
        assert isinstance(command, RtcliGroup if groups else RtcliCommand), argv


def test_help_reads_like_a_well_kept_cli() -> None:
    for argv, command in all_commands():
        code, long, _ = run(*argv, "--help")
        assert code == 0, argv
        assert run(*argv, "-h")[1] == long, argv
        assert long.startswith(f"Usage: {' '.join(['rtcli', *argv])} [OPTIONS]"), argv
        assert not re.search(r"<[a-z][^>]*>", long), argv  # no <bool>, <float>, <path>
        assert "{" not in long.split("\n", 1)[0], argv  # no {FILE.mcap...}...
        assert "[default:" not in long and "[required]" not in long, argv
        assert "╭" not in long and "│" not in long, argv
        for line in long.splitlines():
            assert len(line) <= 80, (argv, line)
            assert not re.search(r"\w-$", line), (argv, line)  # no break inside four-waves
        if getattr(command, "commands", None) is None:
            assert re.search(r"^  Examples?:\n  (  rtcli .*\n)+", long, re.M) or argv == [
                "inspect"
            ], argv
        else:
            listing = long.split("Commands:\n", 1)[1]
            assert "..." not in listing, argv  # first sentences fit, none cut off
            assert all(line.rstrip().endswith(".") for line in listing.splitlines()), argv


def test_options_and_arguments_say_what_their_values_are() -> None:
    code, out, _ = run("replay", "--help")
    assert code == 0
    assert out.splitlines()[0] == "Usage: rtcli replay [OPTIONS] [INPUT]"
    for shown in ("--load KG", "-o, --output OUT.mcap", "--seed N", "-p, --profile PROFILE.yaml"):
        assert f"  {shown}  " in out
    assert "Default: run.mcap." in out
    code, out, _ = run("plot", "--help")
    assert out.splitlines()[0] == "Usage: rtcli plot [OPTIONS] FILE.mcap..."
    code, out, _ = run("compare", "runs", "--help")
    assert out.splitlines()[0] == "Usage: rtcli compare runs [OPTIONS] BASE.mcap OTHER.mcap..."


def test_commands_are_listed_in_the_order_of_the_pipeline() -> None:
    _, out, _ = run("--help")
    listed = [line.split()[0] for line in out.split("Commands:\n", 1)[1].splitlines()]
    assert listed[:6] == ["profile", "model", "trajectory", "teach", "feedforward", "replay"]


def test_no_arguments_prints_the_help() -> None:
    code, out, err = run()
    assert code == 2 and out == ""
    assert err.startswith("Usage: rtcli [OPTIONS] COMMAND [ARGS]...")
    for group in ("profile", "model", "trajectory", "compare"):
        code, out, err = run(group)
        assert code == 2 and err.startswith(f"Usage: rtcli {group} [OPTIONS] COMMAND"), group
