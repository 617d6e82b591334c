"""What every refusal of a hostile input must show: the documented exit code, exactly one
`Error:` line that names the problem, no traceback, bounded memory, nothing left behind."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

from typer.testing import CliRunner

from rtcli.cli.app import app
from rtcli.io.profile_yaml import shipped_file
from tests.hostile.corpus import Outcome, run_rtcli

PROFILE = shipped_file("profiles", "rt-robot.yaml")
FOUR_WAVES = shipped_file("trajectories", "four-waves.yaml")
SKEW_SINE = shipped_file("trajectories", "skew-sine.yaml")
OPERATOR = shipped_file("trajectories", "operator-four-points.yaml")
RECORDED = shipped_file("trajectories", "operator-recorded-force.yaml")

PEAK_MB = 300.0
"""Peak resident memory of rtcli on any input file under 1 MB (issue 13)."""


def edited(text: str, old: str, new: str) -> str:
    """`text` with the one line matching the regular expression `old` replaced by `new`."""
    changed, count = re.subn(old, new, text, count=1, flags=re.MULTILINE)
    assert count == 1, old
    return changed


def assert_refused(outcome: Outcome, code: int, *needles: str) -> str:
    """One `Error:` line naming the problem (each needle in the error text), the exit code,
    no traceback, nothing on stdout, memory under `PEAK_MB`; returns the error text."""
    errors = [line for line in outcome.stderr.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1, outcome.stderr
    assert "Traceback" not in outcome.stderr + outcome.stdout, outcome.stderr
    assert outcome.code == code, (outcome.code, outcome.stderr)
    assert outcome.stdout == "", outcome.stdout
    for needle in needles:
        assert needle in outcome.stderr, (needle, outcome.stderr)
    assert outcome.peak_mb <= PEAK_MB, outcome.peak_mb
    return outcome.stderr


def refused_in_child(
    args: list[str | Path],
    folder: Path,
    code: int,
    *needles: str,
    prelude: str = "",
    env: Mapping[str, str] | None = None,
    timeout: float = 600.0,
) -> str:
    """`rtcli ARGS` in a child process (after `prelude`, with `env`), refused as
    `assert_refused` says within `timeout` s (a hang fails the test), and nothing new left
    in `folder` (its working directory, where any output would go)."""
    before = sorted(folder.iterdir())
    outcome = run_rtcli(args, folder, prelude, env, timeout=timeout)
    text = assert_refused(outcome, code, *needles)
    assert sorted(folder.iterdir()) == before
    return text


def cli(args: list[str | Path]) -> Outcome:
    """`rtcli ARGS` in this process (typer's runner): no traceback may escape."""
    result = CliRunner().invoke(app, [str(a) for a in args])
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return Outcome(result.exit_code, result.stdout, result.stderr, 0.0)


def refused(args: list[str | Path], folder: Path, code: int, *needles: str) -> str:
    """`refused_in_child` for cases where memory is not at stake, run in this process."""
    before = sorted(folder.iterdir())
    text = assert_refused(cli(args), code, *needles)
    assert sorted(folder.iterdir()) == before
    return text
