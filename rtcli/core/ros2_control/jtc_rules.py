"""The rules by which joint_trajectory_controller 6.9.0 accepts or rejects a goal, as a pure
check (`goal_problem`), so that rtcli never hands a JTC a trajectory it would refuse.

`JointTrajectoryController::validate_trajectory_msg` (ros-controls/ros2_controllers, tag
6.9.0, commit 78d6508ebc82fb1692cfed6e9840b6ebfc0c6756,
joint_trajectory_controller/src/joint_trajectory_controller.cpp) checks, in this order and
stopping at the first that fails:

1. without ``allow_partial_joints_goal``, as many joint names as the controller has joints;
2. at least one joint name; 3. at least one point;
4. every joint name one of the controller's ``joints``;
5. without ``allow_nonzero_velocity_at_trajectory_end``, every velocity of the last point
   within ``std::numeric_limits<float>::epsilon()`` (1.19e-7) of zero;
6. (a header stamp other than 0 whose trajectory ends before now: rtcli stamps 0, "start on
   receipt", so this never applies);
7. per point: time_from_start strictly increasing from the second point on; positions of
   every joint, velocities and accelerations of every joint or none (without
   ``allow_integration_in_goal_trajectories``); efforts only with an ``effort`` command
   interface.

The messages are the controller's own (its RCLCPP_ERROR texts), so that a refusal here
reads as the robot's log would. What the controller does not check and rtcli does
(`value_problem`): every number finite, since a JTC would command a NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtcli.core.ros2_control.goal import Goal

FLOAT_EPSILON = float(np.finfo(np.float32).eps)
"""std::numeric_limits<float>::epsilon(): how far from zero the last point's velocities
may be (rule 5)."""


@dataclass(frozen=True)
class GoalRules:
    """The controller parameters `validate_trajectory_msg` reads: its joints, whether it
    has an ``effort`` command interface, and its three ``allow_*`` switches (JTC 6.9.0's
    defaults: all false)."""

    joints: tuple[str, ...]
    effort_command_interface: bool = True
    allow_partial_joints_goal: bool = False
    allow_nonzero_velocity_at_trajectory_end: bool = False
    allow_integration_in_goal_trajectories: bool = False


def _width(values: np.ndarray) -> int:
    """Values per point of a (K, n) field; n = 0 is the empty field."""
    return int(values.shape[1]) if values.ndim == 2 else 0


def goal_problem(goal: Goal, rules: GoalRules) -> str | None:
    """Why the JTC would reject `goal` (its own words), or None if it accepts it."""
    names = goal.joint_names
    if not rules.allow_partial_joints_goal and len(names) != len(rules.joints):
        return "Joints on incoming trajectory don't match the controller joints."
    if not names:
        return "Empty joint names on incoming trajectory."
    if goal.points == 0:
        return "Empty trajectory received."
    for name in names:
        if name not in rules.joints:
            return f"Incoming joint {name} doesn't match the controller's joints."
    if not rules.allow_nonzero_velocity_at_trajectory_end and _width(goal.velocities):
        last = goal.velocities[-1]
        for name, v in zip(names, last.tolist(), strict=False):
            if abs(v) > FLOAT_EPSILON:  # as the JTC compares (a NaN passes here)
                return f"Velocity of last trajectory point of joint {name} is not zero: {v:.15f}"
    # Points have one layout each (arrays), so a field or effort rule that fails, fails at
    # point #0, before the times are compared (from point #1 on).
    count = len(names)
    fields = (
        ("positions", goal.positions, rules.allow_integration_in_goal_trajectories),
        ("velocities", goal.velocities, True),
        ("accelerations", goal.accelerations, True),
    )
    if rules.allow_integration_in_goal_trajectories and not any(
        _width(values) for _, values, _ in fields
    ):
        return "The given trajectory has no position, velocity, or acceleration points."
    for label, values, may_be_empty in fields:
        width = _width(values)
        if width != count and not (width == 0 and may_be_empty):
            return f"Mismatch between joint_names size ({count}) and {label} ({width}) at point #0."
    if not rules.effort_command_interface and _width(goal.effort):
        return (
            "Trajectories with effort fields are only supported for controllers using the "
            "'effort' command interface."
        )
    times = np.asarray(goal.time_from_start, dtype=np.int64)
    steps = np.flatnonzero(np.diff(times) <= 0)
    if steps.size:
        i = int(steps[0]) + 1
        return (
            f"Time between points {i - 1} and {i} is not strictly increasing, it is "
            f"{times[i - 1] / 1e9:f} and {times[i] / 1e9:f} respectively"
        )
    return None


def value_problem(goal: Goal) -> str | None:
    """The first number of `goal` that is not finite (which the JTC would command as it
    is), or None."""
    for label, values in (
        ("positions", goal.positions),
        ("velocities", goal.velocities),
        ("accelerations", goal.accelerations),
        ("effort", goal.effort),
    ):
        bad = ~np.isfinite(values)
        if bad.any():
            k, j = (int(i) for i in np.argwhere(bad)[0])
            return (
                f"{label} of joint {goal.joint_names[j]} at point #{k} is {values[k, j]!r}, "
                "not a finite number"
            )
    return None
