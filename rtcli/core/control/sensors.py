"""What the controller board reads every sample: the encoders (quantized) and the rotation
motor's tachogenerator (noisy), and the tracking errors it forms from them.

The turntable has no tacho, and the arm motor's tacho sees the motor, not the carriage
(the ball screw's compliance lies between): their error rates are the backward
differences of their encoder errors. The rotation motor's comes from its tacho.
Differencing the encoder alone would lag q̇_d by half a sample, a bias ∝ q̈_d that the
adaptation would integrate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rtcli.core.arrays import Vector


@dataclass(frozen=True)
class Sensors:
    """Encoder resolutions of [φm, φ, x] (rad, rad, m; 0: exact) and the tacho noise of
    [rotation motor, arm motor] (rad/s RMS; 0: none)."""

    resolution: Vector
    tacho_noise: Vector

    def quantize(self, y: Vector) -> Vector:
        """Encoder readings (3,) of exact positions y (3,): the nearest step, half to even."""
        exact = self.resolution <= 0.0
        step = np.where(exact, 1.0, self.resolution)
        return np.asarray(np.where(exact, y, np.round(y / step) * step), dtype=np.float64)


def nearest_step(value: float, step: float) -> float:
    """The encoder's reading of a position: `step` × the integer nearest value / step, half
    to even (C's nearbyint, signed zeros and all); `step` ≤ 0 reads exactly."""
    if step <= 0.0:
        return value
    ratio = value / step
    if not math.isfinite(ratio):
        return ratio * step
    return math.copysign(float(round(ratio)), ratio) * step


@dataclass(frozen=True)
class Reading:
    """One sample's readings y of [φm, φ, x] and the errors e = q_d − y, ė (3 each)."""

    y: list[float]
    e: list[float]
    de: list[float]


def read_sensors(
    resolution: list[float],
    q_now: list[float],
    q_d: list[float],
    motor_rate: float,
    motor_speed: float,
    previous_e: list[float] | None,
    ts: float,
) -> Reading:
    """The readings of true positions q_now (3) against the desired q_d (3), encoders of
    `resolution` (3): e = q_d − y, ė of φ and x the backward differences of e over ts (s;
    0 at the first sample, when `previous_e` is None), ė of φm the desired motor rate less
    the tacho's `motor_speed` (rad/s, its noise included). The operations of `_loop.c`, in
    its order, on Python floats."""
    y = [nearest_step(q, r) for q, r in zip(q_now, resolution, strict=True)]
    e = [d - m for d, m in zip(q_d, y, strict=True)]
    if previous_e is None:
        de = [0.0, 0.0, 0.0]
    else:
        de = [(a - b) / ts for a, b in zip(e, previous_e, strict=True)]
    de[0] = motor_rate - motor_speed
    return Reading(y, e, de)
