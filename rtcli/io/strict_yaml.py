"""Strict YAML → frozen dataclasses, for profiles, trajectory specs and operator scripts.

YAML is parsed with the safe loader only. The mapping is then checked against the
dataclass tree: unknown keys, missing keys, wrong types, NaN/inf and values outside the
bounds declared with `rtcli.core.quantity.quantity` are all collected, so a user sees
every problem of a file at once, each as ``FILE: key.path: value ...: expected ...``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
import types
import typing
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import yaml

from rtcli.core.errors import InvalidInputError
from rtcli.core.quantity import field_bounds, field_unit

T = TypeVar("T")

Problem = tuple[str, str]
"""(key path, what is wrong), e.g. ("rotation.motor.resistance", "-1 ohm: expected > 0")."""


class ProfileError(InvalidInputError):
    """A YAML file that does not describe what it should; lists every problem found."""

    def __init__(self, source: str, problems: Sequence[Problem]) -> None:
        self.source = source
        self.problems = list(problems)
        lines = [f"{source}: {path or '<top>'}: {message}" for path, message in self.problems]
        super().__init__("\n".join(lines))


class _SafeLoader(yaml.SafeLoader):
    """The safe loader, reading floats as YAML 1.2 does: `2.1e11` is a number, not a string."""


_SafeLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def parse_yaml(text: str, source: str) -> Any:
    """Parse YAML text with the safe loader (no arbitrary objects, ever)."""
    try:
        return yaml.load(text, Loader=_SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ProfileError(source, [("", f"not valid YAML{where}: {problem}")]) from None


def text_digest(text: str) -> str:
    """'sha256:<hex>' of a YAML text: identifies a profile, spec or script in outputs."""
    return "sha256:" + hashlib.sha256(text.encode("utf-8")).hexdigest()


def load_dataclass(
    cls: type[T],
    data: Any,
    source: str,
    extra_checks: Callable[[T], list[Problem]] | None = None,
) -> T:
    """Build `cls` from parsed YAML `data`, or raise ProfileError listing every problem."""
    problems: list[Problem] = []
    obj = _build(cls, data, "", problems)
    if not problems and extra_checks is not None:
        problems.extend(extra_checks(obj))
    if problems:
        raise ProfileError(source, problems)
    return typing.cast(T, obj)


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _build(tp: Any, data: Any, path: str, problems: list[Problem]) -> Any:
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return _build_dataclass(tp, data, path, problems)
    origin = typing.get_origin(tp)
    if origin is tuple:
        return _build_tuple(tp, data, path, problems)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if data is None:
            return None
        return _build(args[0], data, path, problems)
    if tp is float:
        return _build_float(data, path, problems)
    if tp is int:
        if isinstance(data, bool) or not isinstance(data, int):
            problems.append((path, f"{_describe(data)}: expected an integer"))
            return 0
        return data
    if tp is str:
        if not isinstance(data, str):
            problems.append((path, f"{_describe(data)}: expected a string"))
            return ""
        return data
    if tp is bool:
        if not isinstance(data, bool):
            problems.append((path, f"{_describe(data)}: expected true or false"))
            return False
        return data
    raise TypeError(f"strict_yaml cannot build {tp!r}")  # a programming error, not a user's


def _build_float(data: Any, path: str, problems: list[Problem]) -> float:
    if isinstance(data, bool) or not isinstance(data, int | float):
        problems.append((path, f"{_describe(data)}: expected a number"))
        return math.nan
    value = float(data)
    if not math.isfinite(value):
        problems.append((path, f"{_describe(data)}: expected a finite number"))
    return value


def _build_tuple(tp: Any, data: Any, path: str, problems: list[Problem]) -> tuple[Any, ...]:
    args = typing.get_args(tp)
    if not isinstance(data, list):
        problems.append((path, f"{_describe(data)}: expected a list"))
        return ()
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_build(args[0], v, f"{path}[{i}]", problems) for i, v in enumerate(data))
    if len(data) != len(args):
        problems.append((path, f"{_describe(data)}: expected a list of {len(args)} items"))
        return ()
    return tuple(
        _build(a, v, f"{path}[{i}]", problems)
        for i, (a, v) in enumerate(zip(args, data, strict=True))
    )


def _build_dataclass(cls: type[Any], data: Any, path: str, problems: list[Problem]) -> Any:
    if not isinstance(data, dict):
        problems.append((path, f"{_describe(data)}: expected a mapping of {cls.__name__} keys"))
        return None
    hints = typing.get_type_hints(cls)
    known = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in known:
            problems.append(
                (_join(path, str(key)), f"unknown key; expected one of: {', '.join(known)}")
            )
    values: dict[str, Any] = {}
    complete = True
    for name, f in known.items():
        key_path = _join(path, name)
        if name not in data:
            has_default = (
                f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
            )
            if not has_default:
                problems.append((key_path, "missing"))
                complete = False
            continue
        before = len(problems)
        value = _build(hints[name], data[name], key_path, problems)
        if len(problems) == before and isinstance(value, float):
            why = field_bounds(f).violation(value)
            if why is not None:
                unit = field_unit(f)
                shown = f"{value:g} {unit}".strip()
                problems.append((key_path, f"{shown}: expected {why}"))
        if value is None and len(problems) > before:
            complete = False
        values[name] = value
    if not complete:
        return None
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:  # a __post_init__ refusing a combination
        problems.append((path, str(exc)))
        return None
