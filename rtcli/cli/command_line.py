"""How rtcli reads its command line and shows its help, once for every command.

Exit codes (the README's table):

- 2 when the command line cannot be read: an unknown command or option, a missing or extra
  argument, a value not of the option's type or not one of its choices, a non-finite
  number, a malformed ``AXIS=VALUE``, an unknown axis name;
- 1 when a value is read but cannot be used: out of its range (``--seed -1``), an
  unsupported output format, any problem with a file; 3 a run diverged; 4 a gate failed.

Either way exactly one ``Error: …`` line goes to stderr (and at most one ``Hint: …``),
never a box or a traceback; ``rtcli`` or a group without its command prints the help to
stderr and exits 2. Ranges are checked by rtcli, not by typer's ``min=``, so that
they exit 1 like every other unusable value.

Help reads like git's or ruff's: plain text wrapped at word boundaries, ``-h`` and
``--help``, each argument and option by a metavar saying what it is (``FILE.mcap...``,
``--load KG``) and no type placeholders (``<float>``, ``<bool>``). Every command is
registered with ``cls=RtcliCommand``; the root group is an `RtcliGroup`.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from enum import Enum
from typing import Any, TypeVar

import typer
from typer.core import TyperCommand, TyperGroup

from rtcli.cli.errors import print_error
from rtcli.core.errors import RtcliError

HELP_OPTIONS = ["-h", "--help"]
CONTEXT_SETTINGS: dict[str, Any] = {"help_option_names": HELP_OPTIONS}
"""The root app's: every command takes -h and --help (subcommands inherit them)."""

E = TypeVar("E", bound=Enum)


def number(text: str) -> float:
    """Parse a finite float option value; BadParameter (exit 2) otherwise."""
    try:
        value = float(text)
    except ValueError:
        raise typer.BadParameter(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise typer.BadParameter(f"{text!r} is not a finite number")
    return value


def model_error(text: str) -> str:
    """Parse a --model-error value: F, GROUP=F or a comma-separated list of them
    (`rtcli.core.control.model_error`); BadParameter (exit 2) when it does not read."""
    from rtcli.api.inputs import model_error_syntax

    problem = model_error_syntax(text)
    if problem:
        raise typer.BadParameter(problem)
    return text


def integer(text: str) -> int:
    """Parse an integer option value; BadParameter (exit 2) otherwise."""
    try:
        return int(text)
    except ValueError:
        raise typer.BadParameter(f"{text!r} is not an integer") from None


def choice(kind: type[E]) -> Callable[[str], E]:
    """A parser for an option whose values are the members of the enum `kind`."""
    names = [str(member.value) for member in kind]

    def parse(text: str) -> E:
        for member in kind:
            if text == str(member.value):
                return member
        raise typer.BadParameter(f"{text!r} is not one of {', '.join(names)}")

    return parse


def _argument_name(param: Any) -> str:
    name = str(param.metavar or param.name.upper())
    if param.nargs != 1 and not name.endswith("..."):
        name += "..."
    return name


_HELD_HYPHEN = "\u2011"
"""A non-breaking hyphen: stands in for '-' while help text is wrapped."""


_ClickHelpFormatter: Any = typer.Context.formatter_class


class HelpFormatter(_ClickHelpFormatter):  # type: ignore[misc]  # click's, via typer
    """Click's help formatter, wrapping at spaces only: never inside ``four-waves.yaml`` or
    ``--model-error`` (textwrap breaks after hyphens)."""

    def write_usage(self, prog: str, args: str = "", prefix: str | None = None) -> None:
        super().write_usage(prog, args.replace("-", _HELD_HYPHEN), prefix)

    def write_text(self, text: str) -> None:
        super().write_text(text.replace("-", _HELD_HYPHEN))

    def write_dl(self, rows: Sequence[tuple[str, str]], *args: Any, **kwargs: Any) -> None:
        held = [(a.replace("-", _HELD_HYPHEN), b.replace("-", _HELD_HYPHEN)) for a, b in rows]
        super().write_dl(held, *args, **kwargs)

    def getvalue(self) -> str:
        return str(super().getvalue()).replace(_HELD_HYPHEN, "-")


class RtcliContext(typer.Context):
    """The context of every rtcli command: help through `HelpFormatter`."""

    formatter_class = HelpFormatter


def _help(param: Any) -> str:
    return str(getattr(param, "help", None) or "")


class RtcliCommand(TyperCommand):
    """A command whose help lists arguments by their metavar, without type placeholders,
    and whose usage line reads ``rtcli plot [OPTIONS] FILE.mcap...``. Options show their
    help text only: defaults and "required" are said in it, in words (typer's bracketed
    ``[default: 0.0]`` would wrap mid-bracket)."""

    context_class = RtcliContext

    def collect_usage_pieces(self, ctx: Any) -> list[str]:
        pieces = [self.options_metavar] if self.options_metavar else []
        for param in self.get_params(ctx):
            if param.param_type_name == "argument":
                name = _argument_name(param)
                pieces.append(name if param.required else f"[{name}]")
        return pieces

    def format_options(self, ctx: Any, formatter: Any) -> None:
        arguments, options = [], []
        for param in self.get_params(ctx):
            if param.param_type_name == "argument":
                arguments.append((_argument_name(param), _help(param)))
            elif (record := param.get_help_record(ctx)) is not None:
                options.append((record[0], _help(param)))
        for title, rows in (("Arguments", arguments), ("Options", options)):
            if rows:
                with formatter.section(title):
                    formatter.write_dl(rows)


def _one_line(text: str) -> str:
    return " ".join(text.split())


COMMAND_ORDER = (
    "profile",
    "model",
    "trajectory",
    "teach",
    "feedforward",
    "replay",
    "report",
    "compare",
    "plot",
    "inspect",
)
"""How `rtcli --help` lists the commands: in the order of the pipeline (others last)."""


class RtcliGroup(TyperGroup):
    """The root group: every error of every command ends here as one ``Error:`` line and
    its exit code (see the module's docstring). Sub-groups use it too, for their help."""

    context_class = RtcliContext

    def list_commands(self, ctx: Any) -> list[str]:
        names = super().list_commands(ctx)
        return sorted(names, key=lambda n: COMMAND_ORDER.index(n) if n in COMMAND_ORDER else 99)

    def main(
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        windows_expand_args: bool = True,
        **extra: Any,
    ) -> Any:
        try:
            result = super().main(
                args,
                prog_name,
                complete_var,
                standalone_mode=False,
                windows_expand_args=windows_expand_args,
                **extra,
            )
            code = result if isinstance(result, int) else 0
        except RtcliError as error:
            print_error(error)
            code = error.exit_code
        except typer.TyperException as error:  # the option parser's: exit 2 (usage)
            code = error.exit_code
            context = getattr(error, "ctx", None)
            if type(error).__name__ == "NoArgsIsHelpError":  # as typer tells it apart
                typer.echo(error.format_message(), err=True)
            else:
                typer.echo(f"Error: {_one_line(error.format_message())}", err=True)
                if context is not None:
                    typer.echo(f"Hint: see '{context.command_path} --help'", err=True)
        except typer.Abort:
            typer.echo("Interrupted.", err=True)
            code = 130
        if standalone_mode:
            sys.exit(code)
        return code
