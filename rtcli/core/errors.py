"""The error hierarchy. Every error a user can cause derives from `RtcliError`.

The CLI prints ``Error: <message>`` (and the hint, if any) and exits with `exit_code`;
no traceback reaches a user for a mistake of theirs.
"""

from __future__ import annotations


class RtcliError(Exception):
    """Root of every error rtcli raises on purpose. Exit code 1: bad input."""

    exit_code: int = 1

    def __init__(self, message: str, hint: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.hint = hint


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
