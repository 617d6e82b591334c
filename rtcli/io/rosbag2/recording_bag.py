"""A recording written as ``ros2 bag record -s mcap`` would have recorded the robot
(`recording_bag_files`): the stand-in robot's (`rtcli.core.ros2_control.stand_in`).

Topics: sensor_msgs/msg/JointState on /joint_states at every controller update (the
joints' positions and velocities as the hardware interface reports them, the efforts
applied, and ``table_encoder``, the table's own encoder, as a joint of its own), the goal
on /<controller>/joint_trajectory when it arrived; the bag's custom_data as given (the
goal's identifier under ``rtcli.goal``, as ``--custom-data rtcli.goal=<id>`` records it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from rtcli.core.ros2_control.goal import Goal, Recording
from rtcli.core.ros2_control.joint_mapping import TABLE_ENCODER
from rtcli.io.cdr import Columns
from rtcli.io.rosbag2.bag import BagTopic, bag_files
from rtcli.io.rosbag2.metadata import VOLATILE

NS = 1_000_000_000


def goal_message(goal: Goal, stamp: int = 0) -> dict[str, Any]:
    """The goal as a trajectory_msgs/msg/JointTrajectory (header stamped `stamp` ns; 0:
    start on receipt)."""
    k = goal.points
    tfs = np.asarray(goal.time_from_start, dtype=np.int64)
    points = Columns(
        k,
        {
            "positions": goal.positions,
            "velocities": goal.velocities,
            "accelerations": goal.accelerations,
            "effort": goal.effort,
            "time_from_start": Columns(k, {"sec": tfs // NS, "nanosec": tfs % NS}),
        },
    )
    header = {"stamp": {"sec": stamp // NS, "nanosec": stamp % NS}, "frame_id": ""}
    return {"header": header, "joint_names": list(goal.joint_names), "points": points}


def recording_bag_files(
    recording: Recording, name: str, controller: str, custom_data: Mapping[str, str]
) -> dict[str, bytes]:
    """The files of a bag folder holding `recording` ({"metadata.yaml": …, "<name>_0.mcap":
    …}); its controller's topics under /<controller>/."""
    names = [*recording.joint_names]
    position, velocity, effort = recording.position, recording.velocity, recording.effort
    if recording.table_encoder is not None:
        names.append(TABLE_ENCODER)
        position = np.column_stack([position, recording.table_encoder])
        velocity = np.column_stack([velocity, np.zeros(recording.samples)])
        effort = np.column_stack([effort, np.zeros(recording.samples)])
    states = [
        {"name": names, "position": p, "velocity": v, "effort": f}
        for p, v, f in zip(position.tolist(), velocity.tolist(), effort.tolist(), strict=True)
    ]
    topics = [BagTopic("/joint_states", "sensor_msgs/msg/JointState", (VOLATILE,),
                       recording.stamps, states)]  # fmt: skip
    if recording.goal is not None and recording.goal_time is not None:
        topics.append(BagTopic(
            f"/{controller}/joint_trajectory", "trajectory_msgs/msg/JointTrajectory",
            (VOLATILE,), np.array([recording.goal_time], dtype=np.int64),
            [goal_message(recording.goal)],
        ))  # fmt: skip
    return bag_files(name, topics, custom_data)
