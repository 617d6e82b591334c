"""How joint_trajectory_controller samples a goal: its clock, its splines, its efforts.

From ros2_controllers 6.9.0 (joint_trajectory_controller, commit 94e74de of 2026-08-18):

- the controller runs at the controller_manager's integer ``update_rate`` (Hz); its period
  is ``rclcpp::Duration(0, uint32(1e9 / rate))`` ns, truncated (143 Hz: 6 993 006 ns, not
  7 ms: the goal's points and the controller's ticks drift apart by 7 µs a sample);
- a goal stamped 0 starts at the first update after it arrives; each update advances the
  trajectory's time by the period (``traj_time_ += period``) and samples the trajectory
  twice: at ``traj_time_`` (the desired state the PID's error is formed against) and at
  ``traj_time_ + period`` (``command_next_``, whose effort is the feed-forward written to
  the hardware: the controller reads its efforts one period ahead, as the RT robot's board
  reads its table one sample ahead);
- between two points (``Trajectory::interpolate_between_points``, ``splines``) positions
  with velocities and accelerations follow the quintic through both ends' position,
  velocity and acceleration; efforts are interpolated linearly; at or beyond the last
  point the last point holds.

`sample_goal` does this for arrays of times, vectorized, with the same coefficients.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtcli.core.arrays import Array, Nanoseconds

NS = 1_000_000_000


def period_ns(update_rate: int) -> int:
    """The controller's period, ns: 1e9 / rate truncated, as rclcpp::Duration takes it."""
    return int(1e9 / float(update_rate))


@dataclass(frozen=True)
class Sampled:
    """A goal sampled at M times: positions, velocities, accelerations, effort (M, J)."""

    positions: Array
    velocities: Array
    accelerations: Array
    effort: Array


def sample_goal(
    times: Nanoseconds,
    point_times: Nanoseconds,
    positions: Array,
    velocities: Array,
    accelerations: Array,
    effort: Array,
) -> Sampled:
    """The trajectory of K points (point_times (K,) ns from its start, strictly
    increasing, the first 0; values (K, J)) at `times` (M,) ns from its start, ≥ 0."""
    times = np.asarray(times, dtype=np.int64)
    last = point_times.shape[0] - 1
    # the segment [t_i, t_i+1) holding each time; beyond the last point: the last point
    i = np.searchsorted(point_times, times, side="right") - 1
    beyond = i >= last
    i = np.clip(i, 0, max(last - 1, 0))
    if last == 0:
        return Sampled(
            *(np.repeat(a[:1], times.shape[0], axis=0) for a in (
                positions, velocities, accelerations, effort))
        )  # fmt: skip
    t0, t1 = point_times[i], point_times[i + 1]
    duration = ((t1 - t0) / NS)[:, None]
    s = ((times - t0) / NS)[:, None]
    p0, p1 = positions[i], positions[i + 1]
    v0, v1 = velocities[i], velocities[i + 1]
    a0, a1 = accelerations[i], accelerations[i + 1]
    T2, T3, T4, T5 = duration**2, duration**3, duration**4, duration**5
    c0, c1, c2 = p0, v0, 0.5 * a0
    c3 = (-20.0 * p0 + 20.0 * p1 - 3.0 * a0 * T2 + a1 * T2 - 12.0 * v0 * duration
          - 8.0 * v1 * duration) / (2.0 * T3)  # fmt: skip
    c4 = (30.0 * p0 - 30.0 * p1 + 3.0 * a0 * T2 - 2.0 * a1 * T2 + 16.0 * v0 * duration
          + 14.0 * v1 * duration) / (2.0 * T4)  # fmt: skip
    c5 = (-12.0 * p0 + 12.0 * p1 - a0 * T2 + a1 * T2 - 6.0 * v0 * duration
          - 6.0 * v1 * duration) / (2.0 * T5)  # fmt: skip
    s2, s3, s4, s5 = s**2, s**3, s**4, s**5
    pos = c0 + s * c1 + s2 * c2 + s3 * c3 + s4 * c4 + s5 * c5
    vel = c1 + s * 2.0 * c2 + s2 * 3.0 * c3 + s3 * 4.0 * c4 + s4 * 5.0 * c5
    acc = 2.0 * c2 + s * 6.0 * c3 + s2 * 12.0 * c4 + s3 * 20.0 * c5
    eff = effort[i] + s * ((effort[i + 1] - effort[i]) / duration)
    held = beyond[:, None]
    return Sampled(
        positions=np.where(held, positions[last], pos),
        velocities=np.where(held, velocities[last], vel),
        accelerations=np.where(held, accelerations[last], acc),
        effort=np.where(held, effort[last], eff),
    )


def update_times(goal_duration: int, period: int) -> Nanoseconds:
    """The trajectory times (ns) of the controller's updates over a goal lasting
    `goal_duration` ns: 0, period, 2 period, … up to and including the last point's time."""
    return np.arange(goal_duration // period + 1, dtype=np.int64) * period
