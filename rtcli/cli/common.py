"""Options and helpers shared by the commands: profile, output, provenance, progress."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from enum import StrEnum
from typing import Any

import typer

from rtcli.cli.command_line import integer

PROFILE_HELP = "Robot profile YAML. Default: the paper's robot (profiles/rt-robot.yaml)."
FORCE_HELP = "Overwrite the output file if it exists."

ProfileOption = typer.Option(
    None, "--profile", "-p", metavar="PROFILE.yaml", help=PROFILE_HELP, show_default=False
)
ForceOption = typer.Option(False, "--force", "-f", help=FORCE_HELP)
OutputOption = typer.Option(
    ...,
    "--output",
    "-o",
    metavar="OUT.mcap",
    help="The MCAP file to write (required).",
    show_default=False,
)
QuietOption = typer.Option(False, "--quiet", "-q", help="Show no progress bar.")


def _adaptation_options() -> tuple[Any, Any]:
    from rtcli.cli.command_line import integer, number

    every = typer.Option(
        None,
        "--update-every",
        metavar="N",
        parser=integer,
        help="Update the parameters every N samples (>= 1). Default: the profile's.",
        show_default=False,
    )
    scale = typer.Option(
        None,
        "--adaptation-scale",
        metavar="S",
        parser=number,
        help="Multiply every adaptation gain by S (> 0). Default: the profile's.",
        show_default=False,
    )
    return every, scale


UpdateEveryOption, AdaptationScaleOption = _adaptation_options()
"""The adaptation law's overrides, as `replay` and `learn` take them."""


class ErrorKind(StrEnum):
    """Which tracking error a gate or a comparison judges."""

    measured = "measured"
    true = "true"


def error_option(what: str) -> Any:
    """--error KIND: the error `what` judges (measured, the default, or true)."""
    from rtcli.cli.command_line import choice

    return typer.Option(
        "--error",
        metavar="KIND",
        parser=choice(ErrorKind),
        help=f"What {what} judges: measured (what the encoders show, the default: what a "
        "real robot can check) or true (a simulated run's q_d - q).",
    )


def goal_option() -> Any:
    """--goal FILE: the voltages or run file a recording's goal was exported from."""
    return typer.Option(
        "--goal",
        metavar="GOAL.mcap",
        help="With a rosbag2 recording (a bag folder, or its .mcap) of an exported goal: "
        "the voltages or run file 'rtcli export' was given for it.",
        show_default=False,
    )


def seed_option(what: str) -> Any:
    """``--seed N``: the seed of `what` (the API checks it is >= 0)."""
    return typer.Option(
        0, "--seed", metavar="N", parser=integer, help=f"Seed of {what}, >= 0. Default: 0."
    )


AllowLongOption = typer.Option(
    False,
    "--allow-long",
    help="Allow paths, sessions and runs of more than an hour of 7 ms samples (up to a day).",
)


NOT_RECORDED = frozenset(
    {"force", "quiet", "allow_long", "workers", "scheduler", "table", "keep_runs"}
)
"""Options that change how a command behaves or what else it writes, not what it writes
(a sweep's file is the same bytes with any executor)."""


def options_of(ctx: typer.Context) -> dict[str, str]:
    """The command's parameters as strings, for the output's metadata (no wall-clock, no
    host; --force and --quiet left out, so that they do not change the bytes)."""
    return {k: _text(v) for k, v in sorted(ctx.params.items()) if k not in NOT_RECORDED}


def command_of(ctx: typer.Context) -> str:
    """`rtcli replay` and the like."""
    return ctx.command_path


def _text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, list | tuple):
        return " ".join(_text(v) for v in value)
    return str(value)


@contextmanager
def progress_bar(label: str, quiet: bool) -> Iterator[Callable[[int, int], None] | None]:
    """A rich progress bar when stdout is a terminal and not `quiet`; else None."""
    if quiet or not sys.stdout.isatty():
        yield None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(
        TextColumn(label),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeRemainingColumn(),
        transient=True,
    ) as bar:
        task = bar.add_task(label, total=1)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update
