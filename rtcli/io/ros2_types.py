"""The ROS 2 message types rtcli writes and reads: definitions, schema texts, fixed layouts.

Standard types (`sensor_msgs/msg/JointState`, `trajectory_msgs/msg/JointTrajectory`,
`geometry_msgs/msg/WrenchStamped`, `std_msgs/msg/String` of /robot_description, and the
types they use) are defined by their `.msg`
files, copied verbatim with their comments into ``rtcli/io/interfaces/`` (see the README
there). The "flat" rtcli types: `rtcli_msgs/msg/<Name>` is a `std_msgs/Header header`
followed by named scalar fields. A flat type is one `flat_type(...)` declaration; it
registers itself.

Schema texts are the `ros2msg` form exactly as rosbag2 records it (`schema_text`), which
Foxglove, `ros2 bag`, mcap_ros2 and rosbags parse. The reader (`known_schema`) compares
definitions, not texts: it also accepts them without comments or with ``MSG: pkg/msg/Type``
lines, as rtcli wrote them before it followed rosbag2 (so older files still read).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from importlib import resources

from rtcli.core.control.parameters import PARAMETER_NAMES
from rtcli.io.cdr import PRIMITIVES, Field, FixedLayout, LayoutBuilder, MsgDef

_SEPARATOR = "=" * 80
_HEADER = "std_msgs/msg/Header"
_BUILTIN_TYPES = frozenset(PRIMITIVES) | {"string", "wstring"}

STANDARD_TYPES = (
    "builtin_interfaces/msg/Time",
    "builtin_interfaces/msg/Duration",
    "std_msgs/msg/Header",
    "std_msgs/msg/String",
    "sensor_msgs/msg/JointState",
    "trajectory_msgs/msg/JointTrajectoryPoint",
    "trajectory_msgs/msg/JointTrajectory",
    "geometry_msgs/msg/Vector3",
    "geometry_msgs/msg/Wrench",
    "geometry_msgs/msg/WrenchStamped",
)
"""The standard types rtcli knows, each defined by its `.msg` file."""


# --- .msg texts -------------------------------------------------------------------------------


def _normal_type(token: str, package: str) -> str:
    base = re.sub(r"\[.*\]$", "", token)
    suffix = token[len(base) :]
    if base in _BUILTIN_TYPES or base.startswith(("string<=", "wstring<=")):
        return token
    parts = base.split("/")
    if len(parts) == 1:
        parts = [package, "msg", parts[0]]
    elif len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    return "/".join(parts) + suffix


def normalize_schema(type_name: str, text: str) -> dict[str, tuple[str, ...]]:
    """Parse a `ros2msg` schema to {full type name: normalised field lines}.

    Comments, blank lines and spacing are dropped and type names spelled in full, so that
    the same definitions written by `ros2 bag`, mcap_ros2 or rtcli compare equal.
    """
    blocks: dict[str, tuple[str, ...]] = {}
    for index, block in enumerate(re.split(r"^={3,}\s*$", text, flags=re.MULTILINE)):
        lines = [re.sub(r"#.*", "", line).split() for line in block.splitlines()]
        words = [w for w in lines if w]
        name = type_name
        if words and words[0][0] == "MSG:" and len(words[0]) == 2:
            name = _normal_type(words[0][1], "")
            words = words[1:]
        elif index > 0:
            raise ValueError(f"definition {index + 1} has no 'MSG: type' line")
        package = name.split("/")[0]
        body = tuple(" ".join([_normal_type(w[0], package), *w[1:]]) for w in words)
        if name in blocks and blocks[name] != body:
            raise ValueError(f"{name} is defined twice, differently")
        blocks[name] = body
    return blocks


def parse_msg(type_name: str, text: str) -> MsgDef:
    """The fields of one `.msg` text, types spelled in full. Only what rtcli's codec handles:
    primitives, strings, message types and unbounded sequences of them."""
    fields = []
    for line in normalize_schema(type_name, text)[type_name]:
        words = line.split()
        base = words[0].removesuffix("[]")
        if len(words) != 2 or "[" in base or "<=" in base:
            raise ValueError(f"{type_name}: {line!r} is beyond rtcli's codec")
        fields.append(Field(words[1], base, words[0].endswith("[]")))
    return MsgDef(type_name, tuple(fields))


def _interface_file(type_name: str) -> str:
    """The `.msg` text of a standard type, e.g. interfaces/std_msgs/msg/Header.msg."""
    package, _, message = type_name.split("/")
    folder = resources.files("rtcli.io") / "interfaces" / package / "msg"
    return (folder / f"{message}.msg").read_text(encoding="utf-8")


MSG_TEXTS: dict[str, str] = {name: _interface_file(name) for name in STANDARD_TYPES}
"""The `.msg` text of every type rtcli knows, by full name; flat types add theirs."""

MSG_DEFS: dict[str, MsgDef] = {name: parse_msg(name, MSG_TEXTS[name]) for name in STANDARD_TYPES}
"""Every message definition rtcli knows, by full name; flat types add themselves."""


# --- flat rtcli types -------------------------------------------------------------------------

FLAT_SCALARS = frozenset(PRIMITIVES) - {"char", "byte"}


@dataclass(frozen=True)
class FlatType:
    """`rtcli_msgs/msg/<Name>`: a header, then `fields` as ordered (name, primitive type);
    `comment` heads its `.msg` text (what the fields are, their units)."""

    name: str
    fields: tuple[tuple[str, str], ...]
    comment: str = ""

    @property
    def field_names(self) -> tuple[str, ...]:
        return tuple(f for f, _ in self.fields)

    @property
    def msgdef(self) -> MsgDef:
        return MsgDef(self.name, (Field("header", _HEADER), *(Field(f, t) for f, t in self.fields)))

    @property
    def msg_text(self) -> str:
        """The type's `.msg` text: the comment, then ``std_msgs/Header header`` and the fields."""
        lines = [f"# {line}".rstrip() for line in self.comment.splitlines()]
        lines += [""] if lines else []
        lines += ["std_msgs/Header header", *(f"{t} {f}" for f, t in self.fields)]
        return "\n".join(lines) + "\n"


_ROS2_FIELD_NAME = re.compile(r"(?!.*__)(?!.*_$)[a-z][a-z0-9_]*")
"""rosidl's rule for field names: lower case, no double or trailing underscore."""

FLAT_TYPES: dict[str, FlatType] = {}
"""Every flat type, by full name."""


def flat_type(name: str, fields: Iterable[tuple[str, str]], comment: str = "") -> FlatType:
    """Declare and register a flat type.

    Field names follow rosidl (lower case, e.g. ``kp_arm``); field types are ROS 2 primitives
    (no strings), so that every message of the type has one fixed byte layout. `comment`
    (lines) heads the schema text, where Foxglove and `ros2 interface` users read it.
    """
    declared = FlatType(name, tuple(fields), comment)
    if not re.fullmatch(r"rtcli_msgs/msg/[A-Z][A-Za-z0-9]*", name):
        raise ValueError(f"flat type name {name!r} is not rtcli_msgs/msg/CamelCase")
    names = declared.field_names
    if len(set(names)) != len(names) or "header" in names:
        raise ValueError(f"{name}: field names must be unique and not 'header'")
    for field, ftype in declared.fields:
        if not _ROS2_FIELD_NAME.fullmatch(field) or ftype not in FLAT_SCALARS:
            raise ValueError(f"{name}: bad field {field!r} of type {ftype!r}")
    if name in MSG_DEFS:
        raise ValueError(f"{name} is declared twice")
    FLAT_TYPES[name] = declared
    MSG_DEFS[name] = declared.msgdef
    MSG_TEXTS[name] = declared.msg_text
    return declared


def _float64(*names: str) -> list[tuple[str, str]]:
    return [(n, "float64") for n in names]


TRACKING_ERROR = flat_type(
    "rtcli_msgs/msg/TrackingError",
    _float64(
        "rotation_motor",
        "turntable",
        "arm",
        "rotation_motor_velocity",
        "turntable_velocity",
        "arm_velocity",
    ),
    "Tracking error e = q_d - q of the control model's coordinates: rotation_motor (rad,\n"
    "motor side), turntable (rad), arm (m); *_velocity: its derivative (rad/s, m/s).",
)

MOTOR_VOLTAGE = flat_type(
    "rtcli_msgs/msg/MotorVoltage",
    [
        *_float64(
            "rotation_feedforward",
            "rotation_feedback",
            "rotation_command",
            "rotation_applied",
            "arm_feedforward",
            "arm_feedback",
            "arm_command",
            "arm_applied",
        ),
        ("rotation_saturated", "bool"),
        ("arm_saturated", "bool"),
    ],
    "Motor voltages (V) of the rotation and the arm motor: the model part (feedforward),\n"
    "the PD part (feedback), their sum (command), what the amplifier applies (applied);\n"
    "*_saturated: whether the amplifier clipped the command.",
)

CONTROL_PARAMETERS = flat_type(
    "rtcli_msgs/msg/ControlParameters",
    _float64(*PARAMETER_NAMES),
    "The adapted control parameters: the paper's 17 (V per unit of what they multiply),\n"
    "the control model's A, B, C, F (_r rotation, _t translation) and the feedback gains\n"
    "Kp, Kd; and the payload (kg) the structure 'payload' identifies.",
)
"""ROS 2 field names are lower case (rosidl rejects ``A_R``), so the paper's ``A_R`` is
``a_r`` and ``Kp_arm`` is ``kp_arm``."""

CONTROL_STATE = flat_type(
    "rtcli_msgs/msg/ControlState",
    _float64(
        "rotation_motor",
        "turntable",
        "arm",
        "rotation_motor_velocity",
        "turntable_velocity",
        "arm_velocity",
        "rotation_motor_acceleration",
        "turntable_acceleration",
        "arm_acceleration",
    ),
    "Desired control-model coordinates: rotation_motor, turntable (rad), arm (m), and their\n"
    "first two derivatives (/s, /s^2).",
)

BRIDGE_VOLTAGES = flat_type(
    "rtcli_msgs/msg/BridgeVoltages",
    _float64(*(f"bridge_{i}" for i in range(1, 7))),
    "The six strain-gauge bridge voltages of the 3-D force sensor, V.",
)


def message_type(name: str, fields: Iterable[tuple[str, str, str]], comment: str) -> str:
    """Declare and register an rtcli type of header and named fields that may be strings
    (one message layout per value, unlike a flat type): `fields` as (name, type, comment);
    returns its full name."""
    if not re.fullmatch(r"rtcli_msgs/msg/[A-Z][A-Za-z0-9]*", name) or name in MSG_DEFS:
        raise ValueError(f"message type name {name!r} is taken or not rtcli_msgs/msg/CamelCase")
    lines = [f"# {line}".rstrip() for line in comment.splitlines()]
    lines += ["", "std_msgs/Header header  # stamp: as the message's log time"]
    for field, ftype, doc in fields:
        if not _ROS2_FIELD_NAME.fullmatch(field) or ftype not in FLAT_SCALARS | {"string"}:
            raise ValueError(f"{name}: bad field {field!r} of type {ftype!r}")
        lines.append(f"{ftype} {field}" + (f"  # {doc}" if doc else ""))
    text = "\n".join(lines) + "\n"
    MSG_TEXTS[name] = text
    MSG_DEFS[name] = parse_msg(name, text)
    return name


def _sweep_run_fields() -> list[tuple[str, str, str]]:
    from rtcli.core.study.sweep import COLUMNS

    return [(c.name, c.kind, f"{c.unit}: {c.doc}" if c.unit else c.doc) for c in COLUMNS]


SWEEP_RUN = message_type(
    "rtcli_msgs/msg/SweepRun",
    _sweep_run_fields(),
    "One run of an rtcli sweep: its settings and what its last replay measured. Errors\n"
    "e = q_d - q of the turntable (rad), the arm (m) and the rotation motor (rad, motor\n"
    "side); voltages in V. A sweep has no time axis: run k is logged at k ms.",
)


# --- schema texts -----------------------------------------------------------------------------

_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
"""rosbag2's MSG_FIELD_TYPE_REGEX: the type of each field line of a `.msg` text."""

_ROSBAG2_PRIMITIVES = frozenset(PRIMITIVES) | {"string"}


def _dependency_names(text: str, package: str) -> list[str]:
    """The message types a `.msg` text uses, as rosbag2's parse_msg_dependencies reads them:
    spelled as the field does (``std_msgs/Header``), a bare ``Type`` prefixed with the text's
    own package; sorted, once each (rosbag2 keeps them in a std::set)."""
    found = {m.group(1) for m in _FIELD_TYPE.finditer(text)} - _ROSBAG2_PRIMITIVES
    return sorted(t if "/" in t else f"{package}/{t}" for t in found)


def schema_text(type_name: str) -> str:
    """The `ros2msg` schema of a known type, as rosbag2 records it.

    rosbag2's LocalMessageDefinitionSource::get_full_text: the type's `.msg` text, then,
    depth first and each once, every dependency after a newline, a line of 80 ``=`` and
    ``MSG: <name>`` with the name the field uses (``MSG: std_msgs/Header``): Foxglove's
    parser matches field types against that line.
    """
    seen: set[str] = set()

    def expand(full_name: str) -> str:
        text = MSG_TEXTS[full_name]
        for dep in _dependency_names(text, full_name.partition("/")[0]):
            if dep not in seen:
                seen.add(dep)
                text += f"\n{_SEPARATOR}\nMSG: {dep}\n" + expand(_normal_type(dep, ""))
        return text

    return expand(type_name)


def known_schema(type_name: str, encoding: str, text: str) -> bool:
    """Whether a schema record describes `type_name` exactly as rtcli defines it."""
    if type_name not in MSG_DEFS or encoding != "ros2msg":
        return False
    try:
        theirs = normalize_schema(type_name, text)
    except ValueError:
        return False
    ours = normalize_schema(type_name, schema_text(type_name))
    return all(theirs.get(name) == body for name, body in ours.items())


# --- fixed layouts ----------------------------------------------------------------------------


def _header(b: LayoutBuilder, frame_id: str) -> None:
    b.value("sec", "<i4")
    b.value("nanosec", "<u4")
    b.const_string(frame_id)


def flat_layout(msg_type: FlatType, frame_id: str = "") -> FixedLayout:
    """Layout of a flat type: header, then each scalar field."""
    b = LayoutBuilder()
    _header(b, frame_id)
    for field, ftype in msg_type.fields:
        b.value(field, PRIMITIVES[ftype])
    return b.build()


def joint_state_layout(
    names: tuple[str, ...], counts: tuple[int, int, int], frame_id: str = ""
) -> FixedLayout:
    """Layout of a JointState with fixed names and (position, velocity, effort) lengths."""
    b = LayoutBuilder()
    _header(b, frame_id)
    b.const_u32(len(names))
    for name in names:
        b.const_string(name)
    for field, count in zip(("position", "velocity", "effort"), counts, strict=True):
        b.sequence(field, "<f8", count)
    return b.build()


def wrench_layout(frame_id: str) -> FixedLayout:
    """Layout of a WrenchStamped: header, force (x, y, z), torque (x, y, z)."""
    b = LayoutBuilder()
    _header(b, frame_id)
    b.value("force", "<f8", 3)
    b.value("torque", "<f8", 3)
    return b.build()
