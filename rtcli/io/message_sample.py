"""The first message of each channel of any MCAP file, decoded when rtcli knows how.

CDR messages with a ``ros2msg`` schema are decoded whatever their types (the schema text is
parsed, `rtcli.io.ros2msg`); JSON messages are parsed. Everything else (other encodings,
other schema languages, a schema that does not parse, a message that does not decode, a
first message beyond `MAX_SAMPLE_BYTES`) is not decoded, and the sample says why.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from rtcli.core.limits import MAX_SAMPLE_BYTES
from rtcli.io.cdr import CdrError, decode
from rtcli.io.mcap import McapContents
from rtcli.io.ros2msg import Schema, SchemaError, parse_schema

DECODED = "CDR messages with a ros2msg schema, and JSON messages"
"""What rtcli decodes, for the notes of what it does not."""


@dataclass(frozen=True)
class Sample:
    """The first message of a topic: `value` decoded (nested dicts, numpy arrays,
    `rtcli.io.cdr.Columns`, or JSON values), or None with `note` saying why not."""

    topic: str
    value: Any
    note: str = ""


def first_messages(contents: McapContents) -> list[Sample]:
    """A sample of every topic that holds messages, in the order of `contents.topics`."""
    registries: dict[tuple[str, str], Schema | str] = {}
    samples = []
    for info in contents.topics:
        if info.count == 0:
            continue
        samples.append(_sample(contents, info.topic, info.message_encoding, registries))
    return samples


def _sample(
    contents: McapContents,
    topic: str,
    encoding: str,
    registries: dict[tuple[str, str], Schema | str],
) -> Sample:
    name, schema_encoding, text = contents.schema(topic)
    size = contents.message_size(topic, 0)
    if size > MAX_SAMPLE_BYTES:
        return Sample(topic, None, f"not decoded: the first message has {size:,} bytes")
    payload = contents.payload(topic, 0)
    if encoding == "json":
        try:
            return Sample(topic, json.loads(payload))
        except (ValueError, RecursionError) as error:
            return Sample(topic, None, f"not decoded: not JSON ({str(error)[:60]})")
    if encoding != "cdr" or schema_encoding != "ros2msg":
        what = f"{encoding}-encoded messages" if encoding else "messages without an encoding"
        if encoding == "cdr":
            what += f" with a {schema_encoding or 'missing'} schema"
        return Sample(topic, None, f"not decoded: {what}; rtcli decodes {DECODED}")
    key = (name, text)
    if key not in registries:
        try:
            registries[key] = parse_schema(name, text)
        except SchemaError as error:
            registries[key] = f"not decoded: its schema does not parse ({error})"
    schema = registries[key]
    if isinstance(schema, str):
        return Sample(topic, None, schema)
    try:
        return Sample(topic, decode(schema.types, schema.name, payload))
    except (CdrError, RecursionError) as error:
        return Sample(topic, None, f"not decoded: not a valid {name} ({error})")
