"""How the CLI turns an `RtcliError` into `Error: …` on stderr and an exit code, and an
interrupt (SIGINT, SIGTERM, SIGHUP) into exit 128 + the signal's number.

An interrupt before an output is committed stops the command: its temporary file is
removed and nothing is written (130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP). Once the
output's commit has begun (`rtcli.api.outputs.commit_begun`) the output is complete, and an
interrupt is ignored: the command finishes (it has nothing left to do but print) and its
exit code says how the write went. This holds for the commands that write one output, last;
one that writes several in turn in this process must decide for itself what an interrupt
between them means.
"""

from __future__ import annotations

import shlex
import signal
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import FrameType

import typer

from rtcli.api.outputs import commit_begun
from rtcli.core.errors import NO_VALUE, Option, RtcliError

HANDLED_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)
"""The signals that stop a command cleanly (SIGHUP does not exist on every system)."""


class Interrupted(BaseException):
    """A handled signal arrived while the command ran (not an Exception: nothing may
    swallow it on the way out)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """128 + the signal's number, as a shell reports a process killed by it."""
        return 128 + self.signum


def _on_signal(signum: int, frame: FrameType | None) -> None:
    if not commit_begun():
        raise Interrupted(signum)


def install_signal_handlers() -> None:
    """SIGINT, SIGTERM and SIGHUP raise `Interrupted` (until an output's commit begins)."""
    for signum in HANDLED_SIGNALS:
        signal.signal(signum, _on_signal)


def report_interrupt(interrupt: Interrupted, written: Sequence[Path] = ()) -> int:
    """Print what happened (and which outputs of a command that writes several in turn are
    complete); the exit code."""
    name = signal.Signals(interrupt.signum).name
    done = (
        f"{', '.join(map(str, written))} {'is' if len(written) == 1 else 'are'} complete; "
        "nothing more was written"
        if written
        else "no output was written"
    )
    typer.echo(f"Interrupted ({name}): {done}.", err=True)
    sys.stderr.flush()
    return interrupt.exit_code


SPELLINGS = {"axes": "--axis", "output": "-o", "folder": "-o"}
"""API keywords whose option is not ``--`` and the keyword with hyphens."""


class CommandLineDialect:
    """Options as typed: ``--load 60 kg``, ``--force``, ``--model-error``."""

    def option(self, option: Option) -> str:
        flag = SPELLINGS.get(option.name, "--" + option.name.replace("_", "-"))
        value = option.value
        if value is NO_VALUE or value is True:
            return flag
        text = (
            f"{flag} {value:g}" if isinstance(value, float) else f"{flag} {shlex.quote(str(value))}"
        )
        return f"{text} {option.unit}" if option.unit else text


COMMAND_LINE = CommandLineDialect()
"""The command line's words for the options an error names."""


def print_error(error: RtcliError) -> None:
    """Print `Error: message` in the command line's words, its details indented below
    it, and the hint (if any) to stderr: one ``Error:`` line, at most one ``Hint:``."""
    message, hint = error.render(COMMAND_LINE)
    typer.echo(f"Error: {message}", err=True)
    for line in error.details:
        typer.echo(f"  {line}", err=True)
    if hint:
        typer.echo(f"Hint: {hint}", err=True)


@contextmanager
def user_errors() -> Iterator[None]:
    """Map RtcliError to its exit code and an interrupt to 128 + its signal, without a
    traceback."""
    try:
        yield
    except RtcliError as error:
        print_error(error)
        raise typer.Exit(error.exit_code) from None
    except KeyboardInterrupt:
        raise typer.Exit(report_interrupt(Interrupted(signal.SIGINT))) from None
    except Interrupted as interrupt:
        raise typer.Exit(report_interrupt(interrupt)) from None
