"""The README is true: its tour runs, its commands are the ones CI runs."""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rtcli.cli.app import app

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _shell_blocks() -> list[str]:
    return re.findall(r"```sh\n(.*?)```", README, flags=re.S)


def tour_commands() -> list[list[str]]:
    """Every `rtcli …` line of the README's tour, comment stripped, as argv."""
    lines = []
    for block in _shell_blocks():
        for line in block.splitlines():
            if line.startswith("rtcli "):
                lines.append(shlex.split(line.split("#", 1)[0])[1:])
    return lines


def test_the_readme_has_a_tour_and_two_fresh_machine_commands() -> None:
    assert len(tour_commands()) >= 10
    fresh = [b.strip() for b in _shell_blocks()[:2]]
    assert "rtcli replay" in fresh[0]
    assert "pytest" in fresh[1]


def test_ci_runs_the_readme_install_and_test_command() -> None:
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    install, test = _shell_blocks()[1].strip().split(" && ", 2)[1:]
    assert install in ci
    assert test in ci


@pytest.mark.slow
def test_every_command_of_the_tour_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for folder in ("profiles", "trajectories"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    for argv in tour_commands():
        result = runner.invoke(app, [*argv, "--quiet"] if argv[0] == "replay" else argv)
        assert result.exit_code == 0, (argv, result.output)
    for name in ("path.mcap", "voltages.mcap", "adaptive-2.mcap", "errors.png", "teach.mcap"):
        assert (tmp_path / name).stat().st_size > 0
