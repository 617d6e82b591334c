"""ROS 2 type description hashes (``RIHS01_<sha256>``, REP 2016): what rosbag2 (Iron on)
records per topic as ``type_description_hash`` and in an MCAP channel's
``topic_type_hash``.

The hash is the SHA-256 of a JSON text: the type's description (its name and fields, each
field's type id, capacity, string capacity and nested type name) and, sorted by name, every
type it refers to, as rosidl_generator_type_description writes it (Python's `json.dumps`
with its default separators). Field type ids are type_description_interfaces/FieldType's
constants: a primitive's own, +48 for a fixed-size array, +144 for an unbounded sequence;
a nested type is 1.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Any

from rtcli.io.cdr import Field, MsgDef

FIELD_TYPE_IDS = {
    "int8": 2,
    "uint8": 3,
    "int16": 4,
    "uint16": 5,
    "int32": 6,
    "uint32": 7,
    "int64": 8,
    "uint64": 9,
    "float32": 10,
    "float64": 11,
    "char": 13,
    "bool": 15,
    "byte": 16,
    "string": 17,
}
"""type_description_interfaces/msg/FieldType: FIELD_TYPE_<name> of each primitive."""
NESTED_TYPE = 1
ARRAY_OFFSET = 48
UNBOUNDED_SEQUENCE_OFFSET = 144


def _field(field: Field, describe: Any) -> dict[str, Any]:
    nested = ""
    if field.type in FIELD_TYPE_IDS:
        type_id = FIELD_TYPE_IDS[field.type]
    else:
        type_id = NESTED_TYPE
        nested = field.type
        describe(nested)
    capacity = 0
    if field.array is not None:
        type_id += ARRAY_OFFSET
        capacity = field.array
    elif field.sequence:
        type_id += UNBOUNDED_SEQUENCE_OFFSET
    return {
        "name": field.name,
        "type": {
            "type_id": type_id,
            "capacity": capacity,
            "string_capacity": 0,
            "nested_type_name": nested,
        },
    }


def type_hash(types: Mapping[str, MsgDef], type_name: str) -> str:
    """``RIHS01_`` and the hex SHA-256 of the type's description (`types`: every
    definition it uses, by full name; KeyError for one missing)."""
    described: dict[str, dict[str, Any]] = {}

    def describe(name: str) -> dict[str, Any]:
        if name not in described:
            described[name] = {}  # claimed before its fields, so that a cycle ends
            fields = [_field(f, describe) for f in types[name].fields]
            if not fields:
                empty = Field("structure_needs_at_least_one_member", "uint8")
                fields = [_field(empty, describe)]
            described[name].update(type_name=name, fields=fields)
        return described[name]

    root = describe(type_name)
    document = {
        "type_description": root,
        "referenced_type_descriptions": [
            described[name] for name in sorted(described) if name != type_name
        ],
    }
    return "RIHS01_" + hashlib.sha256(json.dumps(document).encode("utf-8")).hexdigest()
