"""The README is true: its fresh-machine commands and tour run as a shell runs them, its
commands are the ones CI runs, and its option lists are the commands' own."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from typer.main import get_command

from rtcli.cli.app import app

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _shell_blocks() -> list[str]:
    return re.findall(r"```sh\n(.*?)```", README, flags=re.S)


def tour_lines() -> list[str]:
    """Every `rtcli …` line of the README's shell blocks, as written."""
    return [
        line
        for block in _shell_blocks()
        for line in block.splitlines()
        if line.startswith("rtcli ")
    ]


def tour_commands() -> list[list[str]]:
    """Every `rtcli …` line of the README's tour, comment stripped, as argv."""
    return [shlex.split(line.split("#", 1)[0])[1:] for line in tour_lines()]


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


# --- the option lists ---------------------------------------------------------------------------


def readme_signatures() -> dict[tuple[str, ...], str]:
    """The `rtcli …` signature of each bullet of the README's Commands section, by path."""
    section = README.split("\n## Commands\n", 1)[1].split("\n## ", 1)[0]
    bullets = re.findall(r"^- `(rtcli [^`]+)`", section, flags=re.M | re.S)
    root = get_command(app)
    out = {}
    for bullet in bullets:
        words = " ".join(bullet.split()).split(" ")[1:]
        command: Any = root
        path: list[str] = []
        while words and words[0] in getattr(command, "commands", {}):
            command = command.commands[words[0]]
            path.append(words.pop(0))
        out[tuple(path)] = " ".join(words)
    return out


def _parse(
    signature: str,
) -> tuple[list[tuple[str, bool]], dict[str, tuple[str | None, bool, bool]]]:
    """([(argument metavar, required)], {option: (metavar, required, repeatable)}) of a
    signature such as ``FILE.mcap... -o FIG.png [--what WHAT] [--x X]...``."""
    arguments: list[tuple[str, bool]] = []
    options: dict[str, tuple[str | None, bool, bool]] = {}
    tokens = re.findall(r"\[[^\]]+\](?:\.\.\.)?|\S+", signature)
    while tokens:
        token = tokens.pop(0)
        if token.startswith("["):
            words = token[1 : token.index("]")].split()
            if words[0].startswith("-"):
                metavar = words[1] if len(words) > 1 else None
                options[words[0]] = (metavar, False, token.endswith("..."))
            else:
                arguments.append((words[0], False))
        elif token.startswith("-"):  # a required option, always with a value
            options[token] = (tokens.pop(0), True, False)
        else:
            arguments.append((token, True))
    return arguments, options


def _expected(command: Any) -> tuple[list[tuple[str, bool]], dict[str, Any]]:
    arguments, options = [], {}
    for p in command.params:
        if p.param_type_name == "argument":
            name = p.metavar
            if p.nargs != 1 and not name.endswith("..."):
                name += "..."
            arguments.append((name, bool(p.required)))
        elif p.name != "help":
            options[p.name] = p
    return arguments, options


def test_every_command_is_in_the_readme() -> None:
    leaves = []

    def walk(path: tuple[str, ...], command: Any) -> None:
        subs = getattr(command, "commands", None)
        if subs is None:
            leaves.append(path)
        for name, sub in (subs or {}).items():
            walk((*path, name), sub)

    walk((), get_command(app))
    assert sorted(readme_signatures()) == sorted(leaves)


def test_the_readme_option_lists_are_the_commands_own() -> None:
    root = get_command(app)
    for path, signature in readme_signatures().items():
        command: Any = root
        for word in path:
            command = command.commands[word]
        where = " ".join(["rtcli", *path])
        arguments, options = _parse(signature)
        expected_arguments, expected = _expected(command)
        assert arguments == expected_arguments, where
        seen = set()
        for name, (metavar, required, repeatable) in options.items():
            (param,) = [p for p in expected.values() if name in p.opts]
            seen.add(param.name)
            assert metavar == param.metavar, (where, name)
            assert required == bool(param.required), (where, name)
            assert repeatable == bool(param.multiple), (where, name)
        assert seen == set(expected), (where, set(expected) - seen)


# --- the walk -----------------------------------------------------------------------------------


def _sh(command: str, cwd: Path) -> None:
    done = subprocess.run(
        ["bash", "-c", command], cwd=cwd, capture_output=True, text=True, timeout=900, check=False
    )
    assert done.returncode == 0, (command, done.stdout[-2000:], done.stderr[-2000:])


@pytest.mark.slow
def test_the_fresh_machine_commands_and_the_tour_run_in_a_shell(tmp_path: Path) -> None:
    """Each README line through bash, with the environment activated as the README says.

    With RTCLI_FRESH_VENV_TEST=1 (set by .ci/run) the first fresh-machine block runs
    literally in a copy of the project: a new venv, `pip install .` (the runtime
    dependencies only, which the test extras of CI's own venv would hide) and the first
    replay, about a minute and a half. Without it (a developer's run of the suite) the
    venv running the tests stands in for the new one: the same installed console script,
    in a folder without the project beside it, so that the suite stays near a minute.
    """
    fresh_block = _shell_blocks()[0].strip()
    if os.environ.get("RTCLI_FRESH_VENV_TEST") == "1":
        project = tmp_path / "rtcli"
        shutil.copytree(
            ROOT,
            project,
            ignore=shutil.ignore_patterns(".venv", ".git", "*cache*", "*.mcap", "*.png"),
        )
        _sh(fresh_block, project)
        bin_dir = project / ".venv" / "bin"
    else:
        bin_dir = Path(sys.executable).parent
        assert (bin_dir / "rtcli").is_file(), "the console script is installed"
        replay = fresh_block.split(" && ")[-1]
        assert replay.startswith(".venv/bin/rtcli ")
        (tmp_path / "first").mkdir()
        _sh(replay.replace(".venv/bin/", f"{bin_dir}/", 1), tmp_path / "first")
    tour = tmp_path / "tour"
    tour.mkdir()
    for line in tour_lines():
        _sh(f"source {shlex.quote(str(bin_dir / 'activate'))} && {line}", tour)
    for name in ("path.mcap", "voltages.mcap", "adaptive-2.mcap", "errors.png", "teach.mcap"):
        assert (tour / name).stat().st_size > 0
