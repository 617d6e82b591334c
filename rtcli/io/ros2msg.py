"""ROS 2 ``.msg`` schema texts (MCAP schema encoding ``ros2msg``) → message definitions.

Any ``ros2msg`` schema, rtcli's or another tool's, parses into `rtcli.io.cdr.MsgDef`s for
the generic CDR codec: the top-level definition, then each dependency after a line of
``=`` and ``MSG: <name>``. Understood: comments, constants (``int32 X=1``, skipped: they
take no bytes), default values (ignored), sequences ``T[]`` and bounded ``T[<=N]``,
fixed-size arrays ``T[N]``, bounded strings ``string<=N``, type names spelled ``Type``,
``pkg/Type`` or ``pkg/msg/Type``, and the ROS 1 spellings ``Header``, ``time``,
``duration``. An empty message takes the one byte that rosidl gives it. ``wstring`` (and
everything else) is refused with a `SchemaError` that says what.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from rtcli.io.cdr import PRIMITIVES, Field, MsgDef

_ALIASES = {
    "Header": "std_msgs/msg/Header",
    "time": "builtin_interfaces/msg/Time",
    "duration": "builtin_interfaces/msg/Duration",
}
"""ROS 1 names that ROS 2 tools still write."""

_BUILTINS = (
    MsgDef("builtin_interfaces/msg/Time", (Field("sec", "int32"), Field("nanosec", "uint32"))),
    MsgDef("builtin_interfaces/msg/Duration", (Field("sec", "int32"), Field("nanosec", "uint32"))),
)
"""Defined even when a schema leaves them out (as ROS 1 style schemas do)."""

_EMPTY = (Field("structure_needs_at_least_one_member", "uint8"),)
"""What rosidl puts in a message without fields: CDR has no empty structures."""

_CONSTANT = re.compile(r"^(\S+)\s+([A-Za-z][A-Za-z0-9_]*)\s*=")
_FIELD_TYPE = re.compile(r"^(?P<base>[^\[\]]+)(?:\[(?P<bound><=)?(?P<size>\d*)\])?$")


class SchemaError(ValueError):
    """A schema text that does not parse into message definitions."""


@dataclass(frozen=True)
class Schema:
    """A parsed schema: the full name of its top-level type and every definition by name."""

    name: str
    types: dict[str, MsgDef]


def _full_name(name: str, package: str) -> str:
    if name in _ALIASES:
        return _ALIASES[name]
    parts = name.split("/")
    if len(parts) == 1:
        return f"{package}/msg/{parts[0]}"
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3:
        return name
    raise SchemaError(f"cannot read the type name {name[:60]!r}")


def _field(line: str, package: str) -> Field | None:
    """The field of one line of a definition (None for a constant)."""
    if _CONSTANT.match(line):
        return None
    words = line.split()
    if len(words) < 2:
        raise SchemaError(f"cannot read the line {line[:60]!r}")
    match = _FIELD_TYPE.match(words[0])
    if match is None:
        raise SchemaError(f"cannot read the type {words[0][:60]!r}")
    base = match["base"]
    if base.startswith("string<="):
        base = "string"
    if base.startswith("wstring"):
        raise SchemaError("wstring fields are not supported")
    if base not in PRIMITIVES and base != "string":
        base = _full_name(base, package)
    if match.group(0).endswith("]"):
        if match["bound"] or not match["size"]:
            return Field(words[1], base, sequence=True)
        return Field(words[1], base, array=int(match["size"]))
    return Field(words[1], base)


def parse_schema(type_name: str, text: str) -> Schema:
    """The definitions of a ``ros2msg`` schema for `type_name`, by full name
    (``pkg/msg/Type``), the top-level type included; SchemaError if it does not parse, names
    a type it does not define, or nests types in a circle or too deep."""
    name = _full_name(type_name, "")
    definitions = {d.name: d for d in _BUILTINS}
    for index, block in enumerate(re.split(r"^={3,}\s*$", text, flags=re.MULTILINE)):
        lines = [re.sub(r"#.*", "", line).strip() for line in block.splitlines()]
        lines = [line for line in lines if line]
        block_name = name
        if lines and lines[0].startswith("MSG:"):
            block_name = _full_name(lines[0][4:].strip(), "")
            lines = lines[1:]
        elif index > 0:
            raise SchemaError(f"definition {index + 1} has no 'MSG: type' line")
        package = block_name.split("/")[0]
        fields = tuple(f for f in (_field(line, package) for line in lines) if f is not None)
        definitions[block_name] = MsgDef(block_name, fields or _EMPTY)
    for msgdef in definitions.values():
        for f in msgdef.fields:
            if f.type not in PRIMITIVES and f.type != "string" and f.type not in definitions:
                raise SchemaError(f"{msgdef.name}.{f.name}: type {f.type} is not defined")
    if name not in definitions:
        raise SchemaError(f"no definition of {name}")
    if _height(definitions, name, (), {}) > MAX_NESTING:
        raise SchemaError(f"message types nested deeper than {MAX_NESTING}")
    return Schema(name, definitions)


MAX_NESTING = 32
"""Message types within each other (the deepest standard ones nest 5)."""


def _height(
    definitions: dict[str, MsgDef], name: str, within: tuple[str, ...], heights: dict[str, int]
) -> int:
    """How many message types deep `name` nests (1: only primitives); a type that contains
    itself (its messages would never end) is refused. Each type is measured once."""
    if name in within:
        raise SchemaError(f"{name} contains itself")
    if name not in heights:
        if len(within) > MAX_NESTING:
            raise SchemaError(f"message types nested deeper than {MAX_NESTING}")
        inner = [
            _height(definitions, f.type, (*within, name), heights)
            for f in definitions[name].fields
            if f.type in definitions
        ]
        heights[name] = 1 + max(inner, default=0)
    return heights[name]
