"""Reading a YAML document as a C++ reader (yaml-cpp, rosbag2's) sees it, strictly: the
composed node tree (scalars keep their text: ``custom_data: {id: 0123}`` is the text
"0123", not the octal 83), each value typed on request, every refusal one line naming the
file and the key's path (``FILE: a.b[2].c: problem``)."""

from __future__ import annotations

import re
from collections.abc import Collection
from dataclasses import dataclass

import yaml

from rtcli.core.errors import InvalidInputError

_NULL = "tag:yaml.org,2002:null"
_INTEGER = re.compile(r"[-+]?[0-9]+")
_TRUE = frozenset({"true", "True", "TRUE", "yes", "Yes", "YES", "on", "On", "ON"})
_FALSE = frozenset({"false", "False", "FALSE", "no", "No", "NO", "off", "Off", "OFF"})
_SHOWN = 40


def shown(text: str) -> str:
    """A value as a message shows it: quoted, cut to a few dozen characters."""
    return repr(text if len(text) <= _SHOWN else text[: _SHOWN - 3] + "...")


@dataclass(frozen=True)
class YamlValue:
    """One node of a document: where it is (`path`, e.g. ``a.b[2]``) in which file."""

    node: yaml.Node
    path: str
    source: str

    def error(self, problem: str) -> InvalidInputError:
        """The refusal of this value: ``SOURCE: PATH: problem``."""
        where = f"{self.path}: " if self.path else ""
        return InvalidInputError(f"{self.source}: {where}{problem}")

    def _kind(self) -> str:
        if isinstance(self.node, yaml.MappingNode):
            return "a mapping"
        if isinstance(self.node, yaml.SequenceNode):
            return "a list"
        return "null" if self.is_null() else f"the value {shown(str(self.node.value))}"

    def is_null(self) -> bool:
        """Whether the value is YAML's null (``~``, ``null`` or nothing)."""
        return isinstance(self.node, yaml.ScalarNode) and self.node.tag == _NULL

    def _child(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def mapping(self, known: Collection[str] | None) -> dict[str, YamlValue]:
        """The mapping's values by key; refused: another kind of value, a key that is not
        text, a key given twice, a key not in `known` (None: any key)."""
        if not isinstance(self.node, yaml.MappingNode):
            raise self.error(f"expected a mapping, got {self._kind()}")
        out: dict[str, YamlValue] = {}
        for key_node, value_node in self.node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == _NULL:
                raise self.error("a key that is not text")
            key = str(key_node.value)
            if key in out:
                raise YamlValue(key_node, self._child(key), self.source).error(
                    f"given twice (first on line {out[key].node.start_mark.line + 1})"
                )
            if known is not None and key not in known:
                raise YamlValue(key_node, self._child(key), self.source).error("unknown key")
            out[key] = YamlValue(value_node, self._child(key), self.source)
        return out

    def required(self, values: dict[str, YamlValue], key: str) -> YamlValue:
        """values[key] of this mapping, refused as missing."""
        if key not in values:
            raise InvalidInputError(f"{self.source}: {self._child(key)}: missing")
        return values[key]

    def sequence(self) -> list[YamlValue]:
        """The list's items (refused: another kind of value)."""
        if not isinstance(self.node, yaml.SequenceNode):
            raise self.error(f"expected a list, got {self._kind()}")
        return [
            YamlValue(item, f"{self.path}[{i}]", self.source)
            for i, item in enumerate(self.node.value)
        ]

    def text(self) -> str:
        """A scalar's text, as a C++ reader's ``as<std::string>()`` gives it (null refused)."""
        if not isinstance(self.node, yaml.ScalarNode) or self.is_null():
            raise self.error(f"expected text, got {self._kind()}")
        return str(self.node.value)

    def integer(self, low: int = 0, high: int = 2**63 - 1) -> int:
        """A plain decimal integer within [low, high]."""
        if (
            not isinstance(self.node, yaml.ScalarNode)
            or self.node.style is not None
            or not _INTEGER.fullmatch(str(self.node.value))
        ):
            raise self.error(f"expected an integer, got {self._kind()}")
        value = int(self.node.value)
        if not low <= value <= high:
            raise self.error(f"{value} is outside {low} … {high}")
        return value

    def boolean(self) -> bool:
        """true or false (and YAML 1.1's yes/no/on/off, as yaml-cpp reads them)."""
        plain = isinstance(self.node, yaml.ScalarNode) and self.node.style is None
        if plain and self.node.value in _TRUE:
            return True
        if plain and self.node.value in _FALSE:
            return False
        raise self.error(f"expected true or false, got {self._kind()}")
