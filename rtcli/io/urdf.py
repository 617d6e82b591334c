"""The robot as a URDF: the text for `/robot_description` and for `export --urdf`.

One tree, base → turntable (revolute about z) → arm (prismatic along x) → tip (fixed)
→ payload (fixed, when there is one), its numbers from
`rtcli.core.mechanics.rigid_body.rigid_body_model` (frames and conventions there: the arm
joint's zero is on the turntable's axis, so every radius of the lumped model is x plus an
offset along the arm). The joints take the axis names of rtcli's files (`turntable`,
`arm`), so a `sensor_msgs/msg/JointState` of [turntable, arm] positions moves the model
in Foxglove's 3D panel or RViz (through robot_state_publisher).

Same profile and load, same bytes: the elements and attributes in a fixed order, every
number printed by `repr` (the shortest text that reads back to the same double), no date,
host or version. The output is XML 1.0 that any URDF parser reads.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence

from rtcli.core.errors import InvalidInputError
from rtcli.core.mechanics.rigid_body import (
    JointLimits,
    RigidBodyModel,
    RigidLink,
    rigid_body_model,
)
from rtcli.core.paths.trajectory import JOINT_NAMES
from rtcli.core.profile import Profile

TIP_LINK = "tip_link"
"""The frame at the arm's tip (radius x + tip_offset): the force sensor's end."""
FIXED_JOINTS: tuple[str, str] = ("tip_joint", "payload_joint")
"""The fixed joints arm → tip and tip → payload."""
COLORS: dict[str, tuple[float, float, float, float]] = {
    "base_link": (0.35, 0.35, 0.38, 1.0),
    "turntable_link": (0.70, 0.72, 0.75, 1.0),
    "arm_link": (0.15, 0.40, 0.75, 1.0),
    "payload_link": (0.90, 0.45, 0.10, 1.0),
}
"""RGBA per link, as `<material>` colours (Foxglove and RViz draw them)."""
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
"""Characters that XML 1.0 cannot hold at all (escaped or not)."""


def _number(value: float) -> str:
    """A double as its shortest round-trip text; −0.0 printed as 0.0."""
    value = float(value) + 0.0
    if not math.isfinite(value):
        raise ValueError(f"a URDF number must be finite, got {value!r}")
    return repr(value)


def _numbers(values: Sequence[float]) -> str:
    return " ".join(_number(v) for v in values)


def _origin(parent: ET.Element, xyz: Sequence[float]) -> None:
    ET.SubElement(parent, "origin", xyz=_numbers(xyz), rpy="0.0 0.0 0.0")


def _geometry(parent: ET.Element, link: RigidLink) -> None:
    geometry = ET.SubElement(parent, "geometry")
    shape = link.shape
    if shape.kind == "cylinder":
        radius, length = shape.size
        ET.SubElement(geometry, "cylinder", radius=_number(radius), length=_number(length))
    elif shape.kind == "box":
        ET.SubElement(geometry, "box", size=_numbers(shape.size))
    else:
        ET.SubElement(geometry, "sphere", radius=_number(shape.size[0]))


def _link(robot: ET.Element, link: RigidLink) -> None:
    element = ET.SubElement(robot, "link", name=link.name)
    if link.mass > 0.0:
        inertial = ET.SubElement(element, "inertial")
        _origin(inertial, link.center_of_mass)
        ET.SubElement(inertial, "mass", value=_number(link.mass))
        ixx, iyy, izz = link.inertia
        ET.SubElement(
            inertial,
            "inertia",
            ixx=_number(ixx),
            ixy="0.0",
            ixz="0.0",
            iyy=_number(iyy),
            iyz="0.0",
            izz=_number(izz),
        )
    visual = ET.SubElement(element, "visual")
    _origin(visual, link.shape_origin)
    _geometry(visual, link)
    ET.SubElement(visual, "material", name=link.name.removesuffix("_link"))
    collision = ET.SubElement(element, "collision")
    _origin(collision, link.shape_origin)
    _geometry(collision, link)


def _joint(
    robot: ET.Element,
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: Sequence[float],
    axis: Sequence[float] | None = None,
    limits: JointLimits | None = None,
) -> None:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    _origin(joint, xyz)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    if axis is not None:
        ET.SubElement(joint, "axis", xyz=_numbers(axis))
    if limits is not None:
        ET.SubElement(
            joint,
            "limit",
            lower=_number(limits.lower),
            upper=_number(limits.upper),
            effort=_number(limits.effort),
            velocity=_number(limits.velocity),
        )


def check_joint_names(joint_names: Sequence[str]) -> tuple[str, str]:
    """The two joint names [turntable, arm], refused (InvalidInputError) unless they are
    two different non-empty names, free of white space and of the fixed joints' names."""
    names = tuple(joint_names)
    problems = []
    if len(names) != 2:
        problems.append(f"{len(names)} names, expected 2 (turntable, arm)")
    else:
        for name in names:
            if not name or _NOT_XML.search(name) or any(c.isspace() for c in name):
                problems.append(f"{name!r} is not a joint name (no spaces, not empty)")
            elif name in FIXED_JOINTS:
                problems.append(f"{name!r} is the URDF's own fixed joint")
        if names[0] == names[1]:
            problems.append(f"both joints named {names[0]!r}")
    if problems:
        raise InvalidInputError("joint names: " + "; ".join(problems))
    return names[0], names[1]


def urdf_text(
    bodies: RigidBodyModel, robot_name: str, joint_names: Sequence[str] = JOINT_NAMES
) -> str:
    """The URDF (XML 1.0, UTF-8 text) of a rigid-body model; joint_names [turntable, arm]."""
    turntable_joint, arm_joint = check_joint_names(joint_names)
    robot = ET.Element("robot", name=_NOT_XML.sub("\ufffd", robot_name) or "robot")
    robot.append(
        ET.Comment(
            " Generated by rtcli from the robot profile. z is the turntable's axis. The arm"
            " joint's zero is on that axis: a point at offset c along arm_link's x is at"
            f" radius x + c. Payload: {_number(bodies.load)} kg, a point mass at the tip."
            " Drive trains, springs and friction are not in this model. "
        )
    )
    links = [bodies.base, bodies.turntable, bodies.arm]
    if bodies.payload is not None:
        links.append(bodies.payload)
    for link in links:
        material = ET.SubElement(robot, "material", name=link.name.removesuffix("_link"))
        ET.SubElement(material, "color", rgba=_numbers(COLORS[link.name]))
    base, table, arm = bodies.base.name, bodies.turntable.name, bodies.arm.name
    _link(robot, bodies.base)
    _joint(
        robot,
        turntable_joint,
        "revolute",
        base,
        table,
        (0.0, 0.0, bodies.turntable_height),
        axis=(0.0, 0.0, 1.0),
        limits=bodies.turntable_limits,
    )
    _link(robot, bodies.turntable)
    _joint(
        robot,
        arm_joint,
        "prismatic",
        table,
        arm,
        (0.0, 0.0, bodies.arm_height),
        axis=(1.0, 0.0, 0.0),
        limits=bodies.arm_limits,
    )
    _link(robot, bodies.arm)
    _joint(robot, FIXED_JOINTS[0], "fixed", arm, TIP_LINK, (bodies.tip_offset, 0.0, 0.0))
    ET.SubElement(robot, "link", name=TIP_LINK)
    if bodies.payload is not None:
        _joint(robot, FIXED_JOINTS[1], "fixed", TIP_LINK, bodies.payload.name, (0.0, 0.0, 0.0))
        _link(robot, bodies.payload)
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, "unicode") + "\n"


def robot_description(
    profile: Profile, load: float = 0.0, *, joint_names: Sequence[str] = JOINT_NAMES
) -> str:
    """The URDF of the profile's robot with `load` kg at the tip (0 … max_load), the text
    to publish as `std_msgs/msg/String` on `/robot_description`; joint_names [turntable,
    arm] default to rtcli's axis names. InvalidInputError for a load or joint names that
    cannot be used."""
    return urdf_text(rigid_body_model(profile, load), profile.name, joint_names)
