"""joint_trajectory_controller's sampling of a goal, as ros2_controllers 6.9.0 does it."""

from __future__ import annotations

import numpy as np
import pytest

from rtcli.core.ros2_control.jtc_sampling import (
    NS,
    period_ns,
    sample_goal,
    update_times,
)


def quintic(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A degree-5 polynomial path and its derivatives."""
    c = np.array([0.3, -1.2, 0.7, 2.0, -1.5, 0.4])
    powers = np.arange(6)
    pos = sum(c[i] * t**i for i in powers)
    vel = sum(i * c[i] * t ** max(i - 1, 0) for i in powers[1:])
    acc = sum(i * (i - 1) * c[i] * t ** max(i - 2, 0) for i in powers[2:])
    return pos, vel, acc


def test_the_controllers_period_is_truncated_to_whole_nanoseconds() -> None:
    assert period_ns(143) == 6_993_006
    assert period_ns(1000) == 1_000_000
    assert update_times(21_000_000, 6_993_006).tolist() == [0, 6_993_006, 13_986_012, 20_979_018]


def test_the_quintic_through_each_segment_reproduces_a_quintic_path_exactly() -> None:
    """Splines through position, velocity and acceleration at both ends of a segment are
    exact on any degree-5 path, at any time within it, whatever the points' spacing."""
    points = np.array([0, 7_000_000, 21_000_000, 25_000_000, 40_000_000], dtype=np.int64)
    pos, vel, acc = quintic(points / NS)
    effort = np.column_stack([np.arange(5.0)])
    times = np.arange(0, 40_000_000, 333_333, dtype=np.int64)
    sampled = sample_goal(times, points, pos[:, None], vel[:, None], acc[:, None], effort)
    want_pos, want_vel, want_acc = quintic(times / NS)
    assert sampled.positions[:, 0] == pytest.approx(want_pos, abs=1e-12)
    assert sampled.velocities[:, 0] == pytest.approx(want_vel, abs=1e-10)
    assert sampled.accelerations[:, 0] == pytest.approx(want_acc, abs=1e-7)


def test_efforts_are_linear_between_points_and_the_last_point_holds() -> None:
    points = np.array([0, 10, 30], dtype=np.int64) * 1_000_000
    zeros = np.zeros((3, 1))
    effort = np.array([[1.0], [3.0], [-1.0]])
    times = np.array([0, 5, 10, 20, 30, 45], dtype=np.int64) * 1_000_000
    sampled = sample_goal(times, points, zeros + 2.0, zeros, zeros, effort)
    assert sampled.effort[:, 0].tolist() == pytest.approx([1.0, 2.0, 3.0, 1.0, -1.0, -1.0])
    assert sampled.positions[:, 0].tolist() == pytest.approx([2.0] * 6)
