"""The robot in every file rtcli writes, for Foxglove's 3D panel and RViz: the URDF on
/robot_description and the joints' states on /joint_states.

| topic | type | in |
|---|---|---|
| /robot_description | std_msgs/msg/String: the URDF (`rtcli.io.urdf`), one message at t = 0 | all |
| /joint_states | sensor_msgs/msg/JointState [turntable, arm]: the encoders' φ and x | run, teach |

/robot_description is latched as rosbag2 records a latched publisher (robot_state_
publisher's): its channel offers ``transient_local`` durability (`metadata.LATCHED`), so
that `ros2 bag play` republishes it to subscribers that join later. /joint_states carries
the URDF's joint names at the sample rate, so that the model moves as the run or the
teach session did.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Array
from rtcli.core.errors import InvalidInputError
from rtcli.core.paths.trajectory import JOINT_NAMES
from rtcli.core.profile import Profile
from rtcli.io.cdr import CdrError, decode
from rtcli.io.mcap import McapContents, McapOutput
from rtcli.io.ros2_types import MSG_DEFS
from rtcli.io.rosbag2.bag import channel_metadata
from rtcli.io.rosbag2.metadata import LATCHED
from rtcli.io.urdf import robot_description

ROBOT_DESCRIPTION = "/robot_description"
JOINT_STATES = "/joint_states"
STRING = "std_msgs/msg/String"
MAX_DESCRIPTION_BYTES = 1 << 20
"""Bytes of a /robot_description message read back (rtcli's URDF is a few kB)."""


def write_robot_description(out: McapOutput, profile: Profile, load: float = 0.0) -> None:
    """/robot_description: the URDF of the profile's robot with `load` kg at the tip, one
    latched message at t = 0."""
    out.write_messages(
        ROBOT_DESCRIPTION,
        STRING,
        [0],
        [{"data": robot_description(profile, load)}],
        channel_metadata=channel_metadata(STRING, (LATCHED,)),
    )


def write_joint_states(out: McapOutput, t_ns: NDArray[np.int64], q: Array, dq: Array) -> None:
    """/joint_states of the URDF's joints [turntable, arm]: encoder readings (K, 3) of
    [φm, φ, x] and their rates, at their times (K,) ns."""
    out.write_joint_states(JOINT_STATES, t_ns, JOINT_NAMES, position=q[:, 1:], velocity=dq[:, 1:])


def read_robot_description(contents: McapContents) -> str | None:
    """The URDF text on a file's /robot_description (its first message), None without one;
    InvalidInputError for one that is not a std_msgs/msg/String within
    `MAX_DESCRIPTION_BYTES`."""
    if not contents.has_topic(ROBOT_DESCRIPTION):
        return None
    where = f"{contents.path}: {ROBOT_DESCRIPTION}"
    name = contents.topic_type(ROBOT_DESCRIPTION)
    if name != STRING:
        raise InvalidInputError(f"{where} holds {name or 'schemaless messages'}, not {STRING}")
    counts = {t.topic: t.count for t in contents.topics}
    if counts.get(ROBOT_DESCRIPTION, 0) == 0:
        return None
    size = contents.message_size(ROBOT_DESCRIPTION, 0)
    if size > MAX_DESCRIPTION_BYTES:
        raise InvalidInputError(
            f"{where}: a message of {size:,} bytes, more than MAX_DESCRIPTION_BYTES = "
            f"{MAX_DESCRIPTION_BYTES:,}"
        )
    try:
        text: str = decode(MSG_DEFS, STRING, contents.payload(ROBOT_DESCRIPTION, 0))["data"]
    except CdrError as error:
        raise InvalidInputError(f"{where}: not a valid {STRING} ({error})") from None
    return text
