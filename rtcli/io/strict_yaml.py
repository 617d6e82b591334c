"""Strict YAML → frozen dataclasses, for profiles, trajectory specs and operator scripts.

YAML is parsed with a strict safe loader: no arbitrary objects, no duplicate keys, and the
limits of `rtcli.core.limits` (file size, nesting depth, values with aliases expanded)
enforced while the document is composed, before anything grows. The mapping is then checked
against the dataclass tree: unknown keys, missing keys, wrong types, NaN/inf, numbers beyond
a float or an int64, and values outside the bounds declared with
`rtcli.core.quantity.quantity` are all collected, so a user sees every problem of a file at
once, each as ``FILE: key.path: value ...: expected ...``. Values are shown cut to a few
dozen characters, never rendered whole.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
import types
import typing
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml

from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import MAX_YAML_BYTES, MAX_YAML_DEPTH, MAX_YAML_NODES
from rtcli.core.quantity import field_bounds, field_unit
from rtcli.io.input_files import read_regular

T = TypeVar("T")

Problem = tuple[str, str]
"""(key path, what is wrong), e.g. ("rotation.motor.resistance", "-1 ohm: expected > 0")."""


class ProfileError(InvalidInputError):
    """A YAML file that does not describe what it should; lists every problem found."""

    def __init__(self, source: str, problems: Sequence[Problem]) -> None:
        self.source = source
        self.problems = list(problems)
        shown = self.problems[:MAX_SHOWN_PROBLEMS]
        lines = [f"{path or '<top>'}: {message}" for path, message in shown]
        if len(self.problems) > len(shown):
            lines.append(f"... and {len(self.problems) - len(shown)} more problems")
        if len(self.problems) == 1:
            super().__init__(f"{source}: {lines[0]}")
        else:
            super().__init__(f"{source}: {len(self.problems)} problems", details=lines)


MAX_SHOWN_PROBLEMS = 25
"""Problems listed in one error; the rest are counted (a list of 10,000 wrong items is one
mistake repeated)."""


class OutOfRange:
    """A number that the loader read but no float or int64 holds (`1.0e400`, a 400-digit
    integer): kept as its description so that the key path can be named."""

    def __init__(self, description: str) -> None:
        self.description = description

    def __repr__(self) -> str:
        return self.description


class _YamlLimitError(yaml.MarkedYAMLError):
    """A document beyond the nesting or alias-expansion limit (reported as invalid YAML)."""


_INT64 = 1 << 63


class _StrictLoader(yaml.SafeLoader):
    """The safe loader, stricter: floats read as YAML 1.2 does (`2.1e11` is a number, not a
    string); duplicate keys refused; nesting, alias expansion and recursion bounded while the
    document is composed (`MAX_YAML_DEPTH`, `MAX_YAML_NODES`); numbers beyond a float or an
    int64 kept as `OutOfRange`, never a Python error."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._expanded = 0  # values composed so far, every alias counted in full
        self._sizes: dict[int, int] = {}  # id(node) -> its size with aliases expanded

    def compose_node(self, parent: Any, index: Any) -> Any:
        mark = self.peek_event().start_mark  # type: ignore[no-untyped-call]
        if self.check_event(yaml.AliasEvent):
            node = super().compose_node(parent, index)
            size = self._sizes.get(id(node))
            if size is None:
                raise _YamlLimitError(None, None, "an alias refers to its own parent", mark)
            self._count(size, mark)
            return node
        self._depth += 1
        if self._depth > MAX_YAML_DEPTH:
            raise _YamlLimitError(
                None, None, f"values nested deeper than MAX_YAML_DEPTH = {MAX_YAML_DEPTH}", mark
            )
        node = super().compose_node(parent, index)
        self._depth -= 1
        children: list[Any] = []
        if isinstance(node, yaml.SequenceNode):
            children = node.value
        elif isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        self._sizes[id(node)] = 1 + sum(self._sizes[id(c)] for c in children)
        self._count(1, mark)
        return node

    def _count(self, size: int, mark: Any) -> None:
        self._expanded += size
        if self._expanded > MAX_YAML_NODES:
            raise _YamlLimitError(
                None,
                None,
                f"more than MAX_YAML_NODES = {MAX_YAML_NODES:,} values with every alias expanded",
                mark,
            )

    def construct_mapping(self, node: Any, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, Any] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=deep)
                try:
                    first = seen.setdefault(key, key_node)
                except TypeError:
                    continue  # an unhashable key: the constructor below refuses it
                if first is not key_node:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping",
                        node.start_mark,
                        f"found the key {_describe(key)} twice (first on line "
                        f"{first.start_mark.line + 1})",
                        key_node.start_mark,
                    )
        return super().construct_mapping(node, deep=deep)


def _construct_int(loader: yaml.SafeLoader, node: Any) -> int | OutOfRange:
    text = str(node.value).replace("_", "")
    digits = sum(c.isalnum() for c in text)
    if digits > 40:  # also keeps int() away from Python's 4300-digit limit
        return OutOfRange(f"a {digits}-digit integer")
    value = yaml.constructor.SafeConstructor.construct_yaml_int(loader, node)
    if not -_INT64 <= value < _INT64:
        return OutOfRange(f"{text[:40]} (beyond ±2^63)")
    return int(value)


def _construct_float(loader: yaml.SafeLoader, node: Any) -> float | OutOfRange:
    value = yaml.constructor.SafeConstructor.construct_yaml_float(loader, node)
    if math.isinf(value) and "inf" not in str(node.value).lower():
        return OutOfRange(f"{str(node.value)[:40]} (beyond the largest float, 1.8e308)")
    return float(value)


_StrictLoader.add_constructor("tag:yaml.org,2002:int", _construct_int)
_StrictLoader.add_constructor("tag:yaml.org,2002:float", _construct_float)
_StrictLoader.add_implicit_resolver(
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


def read_yaml_file(
    path: Path, what: str, missing: Callable[[], InvalidInputError] | None = None
) -> str:
    """The text of a YAML input file: a regular file (a FIFO, device or folder is refused
    by name, nothing waits on a pipe) of at most `MAX_YAML_BYTES`, checked before it is
    read, UTF-8; every failure an InvalidInputError naming the file (`what`: "profile",
    "trajectory spec", ...; `missing()` the error of a file that does not exist, computed
    only then: `rtcli.io.shipped.missing_file_error` for the shipped kinds)."""

    def absent() -> InvalidInputError:
        if missing is not None:
            return missing()
        return InvalidInputError(f"{path}: no such {what} file")

    data = read_regular(
        path, f"{what} file", absent, MAX_YAML_BYTES, lambda _: _too_large(str(path), what)
    )
    return yaml_text(data, str(path), what)


def _too_large(source: str, what: str) -> InvalidInputError:
    return InvalidInputError(
        f"{source}: larger than MAX_YAML_BYTES = {MAX_YAML_BYTES:,} bytes, the limit of "
        f"a {what} file",
        hint="the limit is fixed in rtcli/core/limits.py",
    )


def yaml_text(data: bytes, source: str, what: str) -> str:
    """`data` as the UTF-8 text of a YAML input named `source`, within `MAX_YAML_BYTES`."""
    if len(data) > MAX_YAML_BYTES:
        raise _too_large(source, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise InvalidInputError(
            f"{source}: not UTF-8 text (byte 0x{data[error.start]:02x} at offset "
            f"{error.start}); a {what} is a YAML file"
        ) from None


def parse_yaml(text: str, source: str) -> Any:
    """Parse YAML text with the strict safe loader (no arbitrary objects, ever); every
    failure, a limit included, is a ProfileError naming the line."""
    return _load(text, source, lambda loader: loader.get_single_data())


def compose_yaml(text: str, source: str) -> yaml.Node | None:
    """The node tree of YAML text (scalars keep their text, as a C++ reader sees them),
    composed under `parse_yaml`'s limits and errors; duplicate keys are the caller's to
    refuse (they are refused while constructing, which this does not do)."""
    node: yaml.Node | None = _load(text, source, lambda loader: loader.get_single_node())
    return node


def _load(text: str, source: str, read: Callable[[_StrictLoader], Any]) -> Any:
    if len(text) > MAX_YAML_BYTES:
        yaml_text(text.encode("utf-8", "replace"), source, "YAML")
    loader: _StrictLoader | None = None
    try:
        loader = _StrictLoader(text)  # reads the stream: a NUL byte is refused here
        return read(loader)
    except yaml.reader.ReaderError as exc:
        code = exc.character
        shown = f"{code:#06x}" if isinstance(code, int) else repr(code)
        where = f"character {shown} at offset {exc.position}"
        problem = f"not valid YAML: {where}; YAML text holds no control characters"
        raise ProfileError(source, [("", problem)]) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ProfileError(source, [("", f"not valid YAML{where}: {problem}")]) from None
    except (ValueError, OverflowError) as exc:  # e.g. a timestamp on the 30th of February
        raise ProfileError(source, [("", f"not valid YAML: {_describe(str(exc))}")]) from None
    finally:
        if loader is not None:
            loader.dispose()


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


_SHOWN = 60
"""Characters of a value shown in a message."""


def _describe(value: Any) -> str:
    """A short text of a parsed value that never renders more than `_SHOWN` characters
    of it (a value may be an alias expansion of millions of items)."""
    parts: list[str] = []
    _describe_into(value, parts, [_SHOWN + 1])
    text = "".join(parts)
    return text if len(text) <= _SHOWN else text[: _SHOWN - 3] + "..."


def _describe_into(value: Any, parts: list[str], budget: list[int]) -> None:
    if budget[0] <= 0:
        return
    if isinstance(value, list | tuple | dict):
        opening, closing = ("{", "}") if isinstance(value, dict) else ("[", "]")
        parts.append(opening)
        budget[0] -= 1
        items = value.items() if isinstance(value, dict) else enumerate(value)
        for i, (key, item) in enumerate(items):
            if budget[0] <= 0:
                return
            if i:
                parts.append(", ")
                budget[0] -= 2
            if isinstance(value, dict):
                _describe_into(key, parts, budget)
                parts.append(": ")
                budget[0] -= 2
            _describe_into(item, parts, budget)
        parts.append(closing)
        budget[0] -= 1
        return
    text = repr(value[: budget[0]] if isinstance(value, str | bytes) else value)
    text = text[: budget[0]]
    parts.append(text)
    budget[0] -= len(text)


def _join(path: str, key: str) -> str:
    if len(key) > 40:
        key = key[:37] + "..."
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
    if isinstance(data, OutOfRange) and tp in (float, int):
        expected = "a finite number" if tp is float else "an integer within ±2^63"
        problems.append((path, f"{data.description}: too large, expected {expected}"))
        return math.nan if tp is float else 0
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
