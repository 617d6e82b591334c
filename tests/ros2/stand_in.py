"""The stand-in robot as a test fixture: an exported goal played on rtcli's plant under the
simulated joint_trajectory_controller, and the run recorded as a bag folder, by rtcli's
writer (as ``ros2 bag record`` would) or by rosbags' own (`write_with_rosbags`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rtcli.core.control.replay import ReplaySettings
from rtcli.core.ros2_control.goal import Recording, goal_of
from rtcli.core.ros2_control.joint_mapping import JointMapping
from rtcli.core.ros2_control.jtc_loop import JtcSettings
from rtcli.core.ros2_control.stand_in import play
from rtcli.io.rosbag2.recording_bag import recording_bag_files

CONTROLLER = "rt_trajectory_controller"


def record(goal_file: Path, folder: Path, settings: ReplaySettings) -> Recording:
    """Play the goal exported from `goal_file` (a voltages or run file) with the profile's
    gains and write the recording to `folder` (a new bag folder) with rtcli's writer."""
    import rtcli

    found = rtcli.read(goal_file)
    voltages = found.next if isinstance(found, rtcli.Run) else found
    profile, schedule = voltages.profile.profile, voltages.schedule()
    mapping = JointMapping.of(profile)
    goal = goal_of(schedule, mapping)
    _, recording = play(profile, schedule, settings, JtcSettings(mapping), goal,
                        mapping.gains(schedule.parameters))  # fmt: skip
    folder.mkdir()
    for name, data in recording_bag_files(recording, folder.name, CONTROLLER,
                                          recording.custom_data).items():  # fmt: skip
        (folder / name).write_bytes(data)
    return recording


def write_with_rosbags(
    recording: Recording, folder: Path, *, names: tuple[str, ...] = ("turntable", "arm"),
    stamps: np.ndarray | None = None, goal: bool = True, custom: bool = True,
) -> Path:  # fmt: skip
    """`recording` written by rosbags' Writer (not rtcli's): /joint_states with the table's
    encoder as a joint of its own (joint `names` given, `stamps` ns replacing its own), the
    goal when it arrived (`goal`), the identifier as custom data (`custom`)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    stamps = recording.stamps if stamps is None else stamps

    def header(ns: int) -> object:
        stamp = t["builtin_interfaces/msg/Time"](sec=int(ns) // 10**9, nanosec=int(ns) % 10**9)
        return t["std_msgs/msg/Header"](stamp=stamp, frame_id="")

    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        if custom:
            writer.set_custom_data("rtcli.goal", recording.custom_data["rtcli.goal"])
        if goal and recording.goal is not None and recording.goal_time is not None:
            kind = "trajectory_msgs/msg/JointTrajectory"
            connection = writer.add_connection(f"/{CONTROLLER}/joint_trajectory", kind,
                                               typestore=store)  # fmt: skip
            g = recording.goal
            points = [
                t["trajectory_msgs/msg/JointTrajectoryPoint"](
                    positions=g.positions[k], velocities=g.velocities[k],
                    accelerations=g.accelerations[k], effort=g.effort[k],
                    time_from_start=t["builtin_interfaces/msg/Duration"](
                        sec=int(g.time_from_start[k]) // 10**9,
                        nanosec=int(g.time_from_start[k]) % 10**9,
                    ),
                )
                for k in range(g.points)
            ]  # fmt: skip
            message = t[kind](header=header(0), joint_names=list(g.joint_names), points=points)
            writer.write(connection, recording.goal_time, store.serialize_cdr(message, kind))
        kind = "sensor_msgs/msg/JointState"
        states = writer.add_connection("/joint_states", kind, typestore=store)
        assert recording.table_encoder is not None
        for k in range(recording.samples):
            message = t[kind](
                header=header(int(stamps[k])), name=[*names, "table_encoder"],
                position=np.append(recording.position[k], recording.table_encoder[k]),
                velocity=np.append(recording.velocity[k], 0.0),
                effort=np.append(recording.effort[k], 0.0),
            )  # fmt: skip
            writer.write(states, int(recording.stamps[k]), store.serialize_cdr(message, kind))
    return folder
