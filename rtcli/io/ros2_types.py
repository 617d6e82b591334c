"""The ROS 2 message types rtcli writes and reads: definitions, schema texts, fixed layouts.

Standard types (`sensor_msgs/msg/JointState`, `trajectory_msgs/msg/JointTrajectory`,
`geometry_msgs/msg/WrenchStamped`) and the "flat" rtcli types: `rtcli_msgs/msg/<Name>` is a
`std_msgs/Header header` followed by named scalar fields. A flat type is one `flat_type(...)`
declaration; it registers itself.

Schema texts are in the `ros2msg` form that `ros2 bag`, mcap_ros2 and rosbags parse: the
message definition, then each dependency after a line of 80 ``=`` and ``MSG: pkg/msg/Type``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

from rtcli.core.seraji import PARAMETER_NAMES
from rtcli.io.cdr import PRIMITIVES, Field, FixedLayout, LayoutBuilder, MsgDef

_SEPARATOR = "=" * 80


def _msg(name: str, *fields: tuple[str, str] | tuple[str, str, bool]) -> MsgDef:
    return MsgDef(name, tuple(Field(*f) for f in fields))


TIME = _msg("builtin_interfaces/msg/Time", ("sec", "int32"), ("nanosec", "uint32"))
DURATION = _msg("builtin_interfaces/msg/Duration", ("sec", "int32"), ("nanosec", "uint32"))
HEADER = _msg("std_msgs/msg/Header", ("stamp", TIME.name), ("frame_id", "string"))
JOINT_STATE = _msg(
    "sensor_msgs/msg/JointState",
    ("header", HEADER.name),
    ("name", "string", True),
    ("position", "float64", True),
    ("velocity", "float64", True),
    ("effort", "float64", True),
)
JOINT_TRAJECTORY_POINT = _msg(
    "trajectory_msgs/msg/JointTrajectoryPoint",
    ("positions", "float64", True),
    ("velocities", "float64", True),
    ("accelerations", "float64", True),
    ("effort", "float64", True),
    ("time_from_start", DURATION.name),
)
JOINT_TRAJECTORY = _msg(
    "trajectory_msgs/msg/JointTrajectory",
    ("header", HEADER.name),
    ("joint_names", "string", True),
    ("points", JOINT_TRAJECTORY_POINT.name, True),
)
VECTOR3 = _msg("geometry_msgs/msg/Vector3", ("x", "float64"), ("y", "float64"), ("z", "float64"))
WRENCH = _msg("geometry_msgs/msg/Wrench", ("force", VECTOR3.name), ("torque", VECTOR3.name))
WRENCH_STAMPED = _msg(
    "geometry_msgs/msg/WrenchStamped", ("header", HEADER.name), ("wrench", WRENCH.name)
)

MSG_DEFS: dict[str, MsgDef] = {
    m.name: m
    for m in (
        TIME,
        DURATION,
        HEADER,
        JOINT_STATE,
        JOINT_TRAJECTORY_POINT,
        JOINT_TRAJECTORY,
        VECTOR3,
        WRENCH,
        WRENCH_STAMPED,
    )
}
"""Every message definition rtcli knows, by full name; flat types add themselves."""


# --- flat rtcli types -------------------------------------------------------------------------

FLAT_SCALARS = frozenset(PRIMITIVES) - {"char", "byte"}


@dataclass(frozen=True)
class FlatType:
    """`rtcli_msgs/msg/<Name>`: a header, then `fields` as ordered (name, primitive type)."""

    name: str
    fields: tuple[tuple[str, str], ...]

    @property
    def field_names(self) -> tuple[str, ...]:
        return tuple(f for f, _ in self.fields)

    @property
    def msgdef(self) -> MsgDef:
        return MsgDef(
            self.name, (Field("header", HEADER.name), *(Field(f, t) for f, t in self.fields))
        )


_ROS2_FIELD_NAME = re.compile(r"(?!.*__)(?!.*_$)[a-z][a-z0-9_]*")
"""rosidl's rule for field names: lower case, no double or trailing underscore."""

FLAT_TYPES: dict[str, FlatType] = {}
"""Every flat type, by full name."""


def flat_type(name: str, fields: Iterable[tuple[str, str]]) -> FlatType:
    """Declare and register a flat type.

    Field names follow rosidl (lower case, e.g. ``kp_arm``); field types are ROS 2 primitives
    (no strings), so that every message of the type has one fixed byte layout.
    """
    declared = FlatType(name, tuple(fields))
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
)
"""e = q_d - q (rad, rad, m) and its derivative (rad/s, rad/s, m/s)."""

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
)
"""Motor voltages (V): model part, PD part, their sum, after amplifier saturation."""

CONTROL_PARAMETERS = flat_type("rtcli_msgs/msg/ControlParameters", _float64(*PARAMETER_NAMES))
"""The control parameters (`rtcli.core.seraji.PARAMETER_NAMES`): the paper's 17 — model
A, B, C, F (R rotation, T translation) and the feedback gains Kp, Kd — and the payload
(kg). ROS 2 field names are lower case (rosidl rejects ``A_R``), so the paper's ``A_R``
is ``a_r`` and ``Kp_arm`` is ``kp_arm``."""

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
)
"""Control-model coordinates (rad, rad, m) and their first two derivatives."""

BRIDGE_VOLTAGES = flat_type(
    "rtcli_msgs/msg/BridgeVoltages", _float64(*(f"bridge_{i}" for i in range(1, 7)))
)
"""The six strain-gauge bridge voltages of the force sensor (V)."""


# --- schema texts -----------------------------------------------------------------------------


def _ref(type_name: str) -> str:
    """How a field's type is written in .msg text (``pkg/Type`` for message types)."""
    if type_name in PRIMITIVES or type_name == "string":
        return type_name
    package, _, message = type_name.split("/")
    return f"{package}/{message}"


def _definition(msgdef: MsgDef) -> str:
    return "".join(f"{_ref(f.type)}{'[]' if f.sequence else ''} {f.name}\n" for f in msgdef.fields)


def _dependencies(msgdef: MsgDef) -> list[MsgDef]:
    """Message types used by `msgdef`, depth first, each once, in first-use order."""
    found: list[MsgDef] = []

    def visit(m: MsgDef) -> None:
        for f in m.fields:
            dep = MSG_DEFS.get(f.type)
            if dep is not None and dep not in found:
                found.append(dep)
                visit(dep)

    visit(msgdef)
    return found


def schema_text(type_name: str) -> str:
    """The `ros2msg` schema of a known type, dependencies included."""
    msgdef = MSG_DEFS[type_name]
    parts = [_definition(msgdef)]
    for dep in _dependencies(msgdef):
        parts.append(f"{_SEPARATOR}\nMSG: {dep.name}\n{_definition(dep)}")
    return "".join(parts)


_BUILTIN_TYPES = frozenset(PRIMITIVES) | {"string", "wstring"}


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
