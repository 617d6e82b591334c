"""How the CLI turns an `RtcliError` into `Error: …` on stderr and an exit code."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager

import typer

from rtcli.core.errors import RtcliError


def print_error(error: RtcliError) -> None:
    """Print `Error: message` and the hint (if any) to stderr."""
    typer.echo(f"Error: {error.message}", err=True)
    if error.hint:
        typer.echo(f"Hint: {error.hint}", err=True)


@contextmanager
def user_errors() -> Iterator[None]:
    """Map RtcliError to its exit code and KeyboardInterrupt to 130, without a traceback."""
    try:
        yield
    except RtcliError as error:
        print_error(error)
        raise typer.Exit(error.exit_code) from None
    except KeyboardInterrupt:
        typer.echo("Interrupted.", err=True)
        sys.stderr.flush()
        raise typer.Exit(130) from None
