"""A sampled joint-space path of the robot's two axes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

JOINT_NAMES: tuple[str, str] = ("turntable", "arm")
"""Axis names in files and JSON: turntable φ (rad), arm x (m)."""

CONTROL_DOF_NAMES: tuple[str, str, str] = ("rotation_motor", "turntable", "arm")
"""The control model's DOFs q = [φm, φ, x] (rad, rad, m)."""


@dataclass(frozen=True)
class Trajectory:
    """Desired path sampled at times `t`.

    t: (N,) s, strictly increasing, t[0] = 0.
    q, dq, ddq: (N, 2) positions, velocities, accelerations of [turntable (rad), arm (m)].
    segments: (S, 2) start and end time of each motion segment, dwells excluded, s.
    waves: (W, 2) start and end time of each wave (out and back), s; per-wave statistics.
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    ddq: NDArray[np.float64]
    segments: NDArray[np.float64]
    waves: NDArray[np.float64]

    @property
    def duration(self) -> float:
        """Length of the path, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def samples(self) -> int:
        """Number of samples N."""
        return int(self.t.shape[0])


def zero_order_hold_average(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """The value to hold over [t_k, t_k+1) of samples u (N, ...) of a continuous signal:
    the mean across the sample (trapezoid rule), not u(t_k), which would lag the signal by
    half a sample (the last sample is held as it is)."""
    held = u.copy()
    held[:-1] = 0.5 * (u[:-1] + u[1:])
    return held
