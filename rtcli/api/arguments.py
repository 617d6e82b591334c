"""The API's arguments checked where they enter: each public function passes what it was
given through these before it does anything, so that a wrong type or value is an
`ArgumentError` naming the argument (an `ArgumentTypeError`, also a `TypeError`, for the
wrong type), never a Python error from deep inside, and never silently taken for another
value (``adaptive="no"`` is not True, ``load=True`` is not 1 kg).

Types: a flag is a `bool` (numpy's included); a number is a real number, not a bool, and
finite; an integer an integral number, not a bool; a path a `str` (not empty) or an
`os.PathLike`; a choice one of its names. Ranges that need the robot (the arm's load, the
stroke) are checked against the profile by the functions that have it (`check_load`,
`check_replay_settings`).
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Callable, Collection, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from rtcli.core.errors import NO_VALUE, ArgumentError, ArgumentTypeError
from rtcli.core.limits import MAX_GENERATIONS, MAX_UPDATE_EVERY

if TYPE_CHECKING:  # light at run time: `rtcli study paper` checks its folder before numpy
    from rtcli.core.control.replay import ReplaySettings
    from rtcli.core.profile import Profile

__all__ = [
    "ArgumentError",
    "ArgumentTypeError",
    "check_generations",
    "check_load",
    "check_replay_settings",
    "check_seed",
    "choice",
    "choice_of",
    "flag",
    "integer",
    "limits",
    "optional",
    "path",
    "profile_like",
    "progress",
    "real",
    "reals",
    "replay_settings",
    "result_or_path",
    "texts",
    "wrong_type",
]

T = TypeVar("T")


def _type_name(value: Any) -> str:
    return type(value).__name__


class _Exact(str):
    """A value shown as Python wrote it (a wrong type's: ``2.0``, not a number's ``2``)."""

    def __repr__(self) -> str:
        return str(self)


def wrong_type(name: str, value: Any, expected: str) -> ArgumentTypeError:
    """The error of an argument of the wrong type: ``adaptive='no': expected True or False,
    got str`` (the value shown where it is short, else the argument alone)."""
    text = repr(value) if isinstance(value, str | bytes | int | float | type(None)) else ""
    shown = _Exact(text) if text and len(text) <= 60 else NO_VALUE
    return ArgumentTypeError(name, shown, f"expected {expected}, got {_type_name(value)}")


_refuse = wrong_type


def _is_bool(value: Any) -> bool:
    """A bool, Python's or numpy's (told apart without importing numpy)."""
    kind = type(value)
    return kind is bool or (kind.__module__ == "numpy" and kind.__name__ in ("bool_", "bool"))


def flag(name: str, value: Any) -> bool:
    """`value` of a yes/no argument: True or False, nothing else."""
    if _is_bool(value):
        return bool(value)
    raise _refuse(name, value, "True or False")


def real(name: str, value: Any, unit: str = "") -> float:
    """`value` of a numeric argument: a finite real number (int, float, numpy's), not a
    bool."""
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise _refuse(name, value, "a number" + (f" ({unit})" if unit else ""))
    number = float(value)
    if not math.isfinite(number):
        raise ArgumentError(name, value, "expected a finite number", unit=unit)
    return number


def integer(name: str, value: Any) -> int:
    """`value` of an integer argument: an integral number (int, numpy's), not a bool."""
    if _is_bool(value) or not isinstance(value, numbers.Integral):
        raise _refuse(name, value, "an integer")
    return int(value)


def optional(check: Callable[[str, Any], T], name: str, value: Any) -> T | None:
    """None, or `value` passed by `check`."""
    return None if value is None else check(name, value)


def path(name: str, value: Any) -> Path:
    """`value` of a file argument: a non-empty str or an os.PathLike of one."""
    if isinstance(value, str) or (
        isinstance(value, os.PathLike) and isinstance(os.fspath(value), str)
    ):
        text = os.fspath(value)
        if not text:
            raise ArgumentError(name, value, "an empty path names no file")
        if "\0" in text:
            raise ArgumentError(name, value, "a path holds no NUL character")
        return Path(text)
    raise _refuse(name, value, "a path (str or os.PathLike)")


def choice(name: str, value: Any, choices: Collection[str]) -> str:
    """`value` of a named choice: one of `choices` (a str)."""
    if not isinstance(value, str):
        raise _refuse(name, value, f"one of {', '.join(map(repr, choices))}")
    if value not in choices:
        raise ArgumentError(name, value, f"expected one of {', '.join(choices)}")
    return value


def choice_of(choices: Collection[str]) -> Callable[[str, Any], str]:
    """A check of a named choice among `choices` (for `optional`)."""

    def check(name: str, value: Any) -> str:
        return choice(name, value, choices)

    return check


def reals(name: str, value: Any, unit: str = "") -> tuple[float, ...]:
    """A number, or an iterable of numbers (not a str), as a tuple."""
    if isinstance(value, numbers.Real) and not _is_bool(value):
        return (real(name, value, unit),)
    if isinstance(value, str | bytes) or not isinstance(value, Iterable):
        raise _refuse(name, value, "a number or a sequence of numbers")
    return tuple(real(name, v, unit) for v in value)


def texts(name: str, value: Any) -> tuple[str, ...]:
    """A str, or an iterable of str, as a tuple."""
    if isinstance(value, str):
        return (value,)
    if not isinstance(value, Iterable):
        raise _refuse(name, value, "a str or a sequence of str")
    items = tuple(value)
    for item in items:
        if not isinstance(item, str):
            raise _refuse(name, item, "a str")
    return items


def limits(name: str, value: Any) -> dict[str, float]:
    """{axis: limit} of a gate (the axes are checked by the gate)."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise _refuse(name, value, "a mapping {axis: limit}, e.g. {'arm': 2e-4}")
    return {str(texts(name, k)[0]): real(name, v) for k, v in value.items()}


def profile_like(value: Any, name: str = "profile") -> Any:
    """A profile: None, a file (str or os.PathLike) or a `LoadedProfile`."""
    from rtcli.io.profile_yaml import LoadedProfile

    if value is None or isinstance(value, LoadedProfile):
        return value
    if isinstance(value, str | os.PathLike):
        return path(name, value)
    raise _refuse(name, value, "a profile file (str or os.PathLike) or a LoadedProfile")


def result_or_path(name: str, value: Any, kinds: tuple[type, ...], what: str) -> Any:
    """A result of one of `kinds` as it is, or a file (str or os.PathLike) as a Path."""
    if isinstance(value, kinds):
        return value
    if isinstance(value, str | os.PathLike):
        return path(name, value)
    names = ", ".join(k.__name__ for k in kinds)
    raise _refuse(name, value, f"{what} (str or os.PathLike) or one of {names}")


def progress(name: str, value: Any) -> Any:
    """A callable, or None."""
    if value is not None and not callable(value):
        raise _refuse(name, value, "a callable or None")
    return value


def check_seed(value: Any, name: str = "seed") -> int:
    """A seed: an integer >= 0 (within 64 bits)."""
    seed = integer(name, value)
    if seed < 0:
        raise ArgumentError(name, seed, "expected an integer >= 0")
    if seed >= 1 << 64:
        raise ArgumentError(name, seed, "expected an integer below 2**64")
    return seed


def check_generations(value: Any, name: str = "generations") -> int:
    """Successive replays: 1 to `MAX_GENERATIONS`."""
    generations = integer(name, value)
    if not 1 <= generations <= MAX_GENERATIONS:
        raise ArgumentError(
            name, generations,
            f"expected 1 to {MAX_GENERATIONS:,} successive replays (a fixed limit, "
            "rtcli/core/limits.py)",
        )  # fmt: skip
    return generations


def check_load(profile: Profile, value: float, name: str = "load") -> float:
    """A payload, kg: 0 to the arm's maximum load."""
    if not 0.0 <= value <= profile.arm.max_load:
        raise ArgumentError(
            name, value, f"expected 0 to {profile.arm.max_load:g} kg (the arm's maximum load)",
            unit="kg",
        )  # fmt: skip
    return value


def check_update_every(value: int | None, name: str = "update_every") -> None:
    """Samples between updates: 1 to `MAX_UPDATE_EVERY` (an hour of 7 ms samples)."""
    if value is not None and not 1 <= value <= MAX_UPDATE_EVERY:
        raise ArgumentError(
            name, value,
            f"expected 1 to {MAX_UPDATE_EVERY:,} samples (the samples of the longest path, "
            "an hour at 7 ms: an update that never comes within a run is no adaptation)",
        )  # fmt: skip


def replay_settings(
    *,
    load: Any = 0.0,
    adaptive: Any = False,
    plant: Any = "simulation",
    no_feedforward: Any = False,
    structure: Any = None,
    update_every: Any = None,
    adaptation_scale: Any = None,
    seed: Any = 0,
) -> ReplaySettings:
    """`rtcli.replay`'s options, each checked (its type, and its range where the robot
    does not matter), as the settings of a replay."""
    from rtcli.core.control.replay import PLANTS, ReplaySettings
    from rtcli.core.profile import ADAPTATION_STRUCTURES

    every = optional(integer, "update_every", update_every)
    check_update_every(every)
    scale = optional(real, "adaptation_scale", adaptation_scale)
    if scale is not None and not scale > 0.0:
        raise ArgumentError("adaptation_scale", scale, "expected a finite number > 0")
    return ReplaySettings(
        load=real("load", load, "kg"),
        plant=choice("plant", plant, PLANTS),
        feedforward=not flag("no_feedforward", no_feedforward),
        adaptive=flag("adaptive", adaptive),
        structure=optional(choice_of(ADAPTATION_STRUCTURES), "structure", structure),
        update_every=every,
        adaptation_scale=scale,
        seed=check_seed(seed),
    )


def check_replay_settings(profile: Profile, settings: ReplaySettings) -> None:
    """A replay's settings (`ReplaySettings`) against the robot, before it starts: the
    load within the arm's rating, N of update_every within 1 .. an hour of samples, the
    adaptation scale > 0 (what `replay_settings` checked, again: settings may be made
    directly)."""
    check_load(profile, settings.load)
    check_update_every(settings.update_every)
    scale = settings.adaptation_scale
    if scale is not None and not scale > 0.0:
        raise ArgumentError("adaptation_scale", scale, "expected a finite number > 0")
