"""What rtcli hands a joint_trajectory_controller (`Goal`: one JointTrajectory, a point
every sample) and what a recording of its run brings back (`Recording`).

A goal is named by its content (`Goal.identifier`): the same joints, times and values give
the same identifier, whoever computes it, so that a recording of a goal can be tied to it
whether it carries the identifier in its bag's metadata or only the goal it recorded.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from rtcli.core.arrays import Array, Nanoseconds
from rtcli.core.control.schedule import Schedule
from rtcli.core.ros2_control.joint_mapping import JointMapping

IDENTIFIER_DIGITS = 16
"""Hex digits of a goal's identifier (64 bits of its SHA-256)."""


@dataclass(frozen=True, eq=False)
class Goal:
    """One trajectory_msgs/msg/JointTrajectory: joint_names (J,), time_from_start (K,)
    int64 ns, positions, velocities, accelerations (K, J; rad, m and their rates), effort
    (K, J; in `effort_unit`: "voltage", "current" or "torque")."""

    joint_names: tuple[str, ...]
    time_from_start: Nanoseconds
    positions: Array
    velocities: Array
    accelerations: Array
    effort: Array
    effort_unit: str = "voltage"

    @property
    def points(self) -> int:
        """K."""
        return int(self.time_from_start.shape[0])

    def identifier(self) -> str:
        """16 hex digits of the SHA-256 of the joint names, the effort's unit, the times
        (int64) and the values (float64), little-endian, in this order."""
        digest = hashlib.sha256()
        for name in (*self.joint_names, self.effort_unit):
            encoded = name.encode("utf-8")
            digest.update(len(encoded).to_bytes(8, "little") + encoded)
        digest.update(np.ascontiguousarray(self.time_from_start, dtype="<i8").tobytes())
        for values in (self.positions, self.velocities, self.accelerations, self.effort):
            digest.update(np.ascontiguousarray(values, dtype="<f8").tobytes())
        return digest.hexdigest()[:IDENTIFIER_DIGITS]


def goal_of(schedule: Schedule, mapping: JointMapping) -> Goal:
    """The goal that replays a schedule under a JTC: a point every sample at k Ts (exact
    nanoseconds), the joints' desired states (`JointMapping.joint_positions`) and the
    stored voltages as efforts in the mapping's unit."""
    ts_ns = round(schedule.sample_time * 1e9)
    return Goal(
        joint_names=mapping.joint_names,
        time_from_start=np.arange(schedule.samples, dtype=np.int64) * ts_ns,
        positions=mapping.joint_positions(schedule.q_d),
        velocities=mapping.joint_positions(schedule.dq_d),
        accelerations=mapping.joint_positions(schedule.ddq_d),
        effort=mapping.efforts(schedule.u_stored, mapping.motor_rates(schedule.dq_d)),
        effort_unit=str(mapping.effort),
    )


@dataclass(frozen=True, eq=False)
class ControllerStates:
    """control_msgs/msg/JointTrajectoryControllerState messages: stamps (M,) int64 ns,
    reference_time (M,) int64 ns (the reference's time_from_start: where on the goal the
    controller was), reference, feedback and error positions (M, J), output (M, J: the
    commanded efforts)."""

    stamps: Nanoseconds
    reference_time: Nanoseconds
    reference: Array
    feedback: Array
    error: Array
    output: Array


@dataclass(frozen=True, eq=False)
class Recording:
    """What a rosbag2 recording of a goal's run brings back, in the goal's joint order:
    stamps (N,) int64 ns of /joint_states (its headers' stamps), position, velocity,
    effort (N, J; effort NaN where not recorded), table_encoder (N,) rad or None (the
    table's own encoder, `joint_mapping.TABLE_ENCODER`), the goal as recorded on the
    controller's joint_trajectory topic with its log time (ns), or None, the controller's
    states or None, the bag's custom_data (the goal's identifier under "rtcli.goal")."""

    joint_names: tuple[str, ...]
    stamps: Nanoseconds
    position: Array
    velocity: Array
    effort: Array
    table_encoder: Array | None = None
    goal: Goal | None = None
    goal_time: int | None = None
    controller_states: ControllerStates | None = None
    custom_data: Mapping[str, str] = field(default_factory=dict)

    @property
    def samples(self) -> int:
        """N."""
        return int(self.stamps.shape[0])

    def goal_identifier(self) -> str | None:
        """The identifier of the goal this records: the bag's "rtcli.goal", else the
        recorded goal's own, else None."""
        if "rtcli.goal" in self.custom_data:
            return self.custom_data["rtcli.goal"]
        return None if self.goal is None else self.goal.identifier()
