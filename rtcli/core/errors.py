"""The error hierarchy. Every error a user can cause derives from `RtcliError`.

The CLI prints ``Error: <message>`` (the `details`, if any, indented below it, and the
hint, if any) and exits with `exit_code`; no traceback reaches a user for a mistake of
theirs.

A message that names an option names it as its reader spells it: ``--load 60 kg`` on the
command line, ``load=60 kg`` from Python. Such a message is written as words (`Words`):
text and `Option` parts, rendered by a `Dialect` (`PYTHON` here; the command line's in
`rtcli.cli.errors`). `message` and `hint` are the Python rendering; `render(dialect)`
gives any other.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import PurePath
from typing import Any, Protocol, TypeAlias

__all__ = [
    "NO_VALUE",
    "PYTHON",
    "ArgumentError",
    "ArgumentTypeError",
    "Dialect",
    "DivergedError",
    "InvalidInputError",
    "LimitViolation",
    "Option",
    "RtcliError",
    "ThresholdError",
    "UsageError",
    "Words",
    "render",
]


class _NoValue:
    def __repr__(self) -> str:
        return "NO_VALUE"


NO_VALUE: Any = _NoValue()
"""An `Option` named without a value (``--model-error`` / ``model_error``)."""


@dataclass(frozen=True)
class Option:
    """An option named in a message: `name` is its Python keyword (``load``,
    ``update_every``, ``force``), `value` what was given (`NO_VALUE`: the option alone;
    True of a flag: the flag given), `unit` written after the value."""

    name: str
    value: Any = NO_VALUE
    unit: str = ""


Words: TypeAlias = str | Sequence[str | Option]
"""A message: plain text, or text and options in order."""


class Dialect(Protocol):
    """How a caller spells an option in a message."""

    def option(self, option: Option) -> str:
        """`option` as this caller would write it."""
        ...


def _python_value(value: Any) -> str:
    if hasattr(value, "item") and not isinstance(value, str | bytes):  # a numpy scalar
        value = value.item()
    if isinstance(value, PurePath):
        value = str(value)
    if isinstance(value, float):
        return format(value, ".12g")  # load=60, not load=60.0; 0.3, not 0.30000000000000004
    return repr(value)


class PythonDialect:
    """Keyword arguments: ``load=60 kg``, ``force=True``, ``model_error``."""

    def option(self, option: Option) -> str:
        if option.value is NO_VALUE:
            return option.name
        text = f"{option.name}={_python_value(option.value)}"
        return f"{text} {option.unit}" if option.unit else text


PYTHON: Dialect = PythonDialect()
"""The API's words (`RtcliError.message` and `.hint` are rendered in them)."""


def render(words: Words, dialect: Dialect) -> str:
    """The text of `words` with each option spelled by `dialect`."""
    if isinstance(words, str):
        return words
    return "".join(p if isinstance(p, str) else dialect.option(p) for p in words)


class RtcliError(Exception):
    """Root of every error rtcli raises on purpose. Exit code 1: bad input.

    message, hint: one line each (in Python's words, see the module's docstring);
    details: lines that belong under the message (every problem of a profile); argument:
    the API argument (or command-line option) at fault, where one is.
    """

    exit_code: int = 1

    def __init__(
        self,
        message: Words,
        hint: Words | None = None,
        *,
        details: Sequence[str] = (),
        argument: str | None = None,
    ) -> None:
        self.words: Words = message if isinstance(message, str) else tuple(message)
        self.hint_words: Words | None = (
            hint if hint is None or isinstance(hint, str) else tuple(hint)
        )
        self.message, self.hint = self.render(PYTHON)
        self.details = tuple(details)
        self.argument = argument
        super().__init__("\n".join((self.message, *self.details)))

    def render(self, dialect: Dialect) -> tuple[str, str | None]:
        """The message and the hint with options spelled by `dialect`."""
        hint = None if self.hint_words is None else render(self.hint_words, dialect)
        return render(self.words, dialect), hint


class InvalidInputError(RtcliError):
    """A file or an option holds a value the tool cannot use (exit 1)."""


class UsageError(RtcliError):
    """The command line itself is wrong (exit 2, like the option parser's own errors)."""

    exit_code = 2


class DivergedError(RtcliError):
    """A simulated run left its physical bounds or produced a non-finite number (exit 3)."""

    exit_code = 3


class ThresholdError(RtcliError):
    """A `report` or `compare` gate failed (exit 4)."""

    exit_code = 4


class LimitViolation(InvalidInputError):
    """A path or a voltage table exceeds a design limit of the robot."""


class ArgumentError(InvalidInputError, ValueError):
    """An argument (a command-line option) of a value that cannot be used: out of its
    range, or not one of its choices. `argument` names it; the message reads
    ``load=60 kg: expected 0 to 50 kg`` (``--load 60 kg: …`` on the command line)."""

    def __init__(
        self,
        argument: str,
        value: Any,
        problem: Words,
        hint: Words | None = None,
        *,
        unit: str = "",
    ) -> None:
        parts = (problem,) if isinstance(problem, str) else tuple(problem)
        super().__init__((Option(argument, value, unit), ": ", *parts), hint, argument=argument)
        self.value = value


class ArgumentTypeError(ArgumentError, TypeError):
    """An API argument of the wrong type (`adaptive="no"`, `load=True`): a mistake in the
    calling code, which the command line's parser never lets through (exit 2)."""

    exit_code = 2
