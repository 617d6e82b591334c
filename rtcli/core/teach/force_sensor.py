"""The 3-D force sensor at the arm's free end (paper §1, §2.1) and the teach-mode settings.

The sensor works on the bending principle: the wrench w on its flange bends thin beams,
strain gauges on the beams sit in six Wheatstone full bridges, and each amplified bridge
output is linear in the strain (U = U_ex · k_gauge · ε · gain), hence in w. All of this is
lumped into one calibration (sensitivity and cross-talk) matrix C, 6 × 3 (forces) or
6 × 6 (forces and moments), in V/N and V/(N m):

    v(t) = C w(t) + v0 + ḋ t + n(t),   then the ADC clips to ±range and rounds to its LSB

with v0 the bridges' offsets (V), ḋ their thermal drift (V/s) and n white noise (V RMS).

Sensor frame ("force_sensor"): x radial (along the arm, outward), y tangential (the
direction of increasing turntable angle), z vertical (up). The handle hangs beyond the
sensor, its centre of mass at `handle_offset`; its weight is part of w.

The tool's estimate: tare the offsets while nobody touches the handle (the mean of the
first `tare_time` of readings, minus the known weight's share), recover the wrench by the
pseudo-inverse ŵ = C⁺ (v − v̂0), subtract the handle's weight (and its moment), and
low-pass filter (first order, cutoff `filter_cutoff`). The handle's inertial force
(m_h · a_tip, below 0.5 N at the design accelerations) is not compensated.

The sensor's parameters, `ForceSensor`, are the profile's `force_sensor` block
(`rtcli.core.profile`, `DEFAULT_SENSOR` when a profile leaves it out).
"""

from __future__ import annotations

import math

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.profile import ForceSensor

GRAVITY = 9.80665
"""Standard gravity, m/s²."""

FRAME_ID = "force_sensor"
"""frame_id of the estimated wrench."""


# --------------------------------------------------------------------------- the signals


def calibration_matrix(sensor: ForceSensor) -> Array:
    """C (6, k), k = 3 or 6."""
    return np.array(sensor.calibration, dtype=np.float64)


def wrench_size(sensor: ForceSensor) -> int:
    """k: 3 (forces) or 6 (forces and moments)."""
    return len(sensor.calibration[0])


def applied_wrench(sensor: ForceSensor, hand_force: Array) -> Array:
    """The wrench (N, k) on the sensor from the hand's force (N, 3) in the sensor frame,
    applied at the handle, plus the handle's weight; moments about the sensor's origin."""
    f = np.atleast_2d(np.asarray(hand_force, dtype=np.float64))
    total = f + np.array([0.0, 0.0, -sensor.handle_mass * GRAVITY])
    if wrench_size(sensor) == 3:
        return np.asarray(total, dtype=np.float64)
    moment = np.cross(np.array(sensor.handle_offset), total)
    return np.asarray(np.hstack([total, moment]), dtype=np.float64)


def weight_wrench(sensor: ForceSensor) -> Array:
    """(k,) the wrench of the handle's weight alone."""
    return np.asarray(applied_wrench(sensor, np.zeros((1, 3)))[0], dtype=np.float64)


def bridge_voltages(sensor: ForceSensor, wrench: Array, t: Array, noise: Array) -> Array:
    """The ADC's readings (N, 6), V, of the bridges under `wrench` (N, k) at times t (N,) s;
    `noise` (N, 6) are standard normal draws (scaled here by the sensor's noise)."""
    v = (
        np.atleast_2d(wrench) @ calibration_matrix(sensor).T
        + np.array(sensor.offset)
        + np.asarray(t, dtype=np.float64)[:, None] * np.array(sensor.drift)
        + sensor.noise * np.asarray(noise)
    )
    v = np.clip(v, -sensor.adc_range, sensor.adc_range)
    if sensor.adc_resolution > 0.0:
        v = np.round(v / sensor.adc_resolution) * sensor.adc_resolution
    return np.asarray(v, dtype=np.float64)


def tare(sensor: ForceSensor, untouched: Array) -> Array:
    """Offsets v̂0 (6,), V, from readings (M, 6) taken while nobody touches the handle: their
    mean less what the handle's known weight contributes."""
    mean = np.asarray(untouched, dtype=np.float64).mean(axis=0)
    return np.asarray(mean - calibration_matrix(sensor) @ weight_wrench(sensor), dtype=np.float64)


def recovery_matrix(sensor: ForceSensor) -> Array:
    """C⁺ (k, 6): least-squares wrench from the six bridges."""
    return np.asarray(np.linalg.pinv(calibration_matrix(sensor)), dtype=np.float64)


def estimate_wrench(sensor: ForceSensor, voltages: Array, offset: Array) -> Array:
    """The hand's wrench (N, k) from readings (N, 6) and tared offsets (6,): C⁺ (v − v̂0)
    less the handle's weight (unfiltered)."""
    raw = (np.atleast_2d(voltages) - offset) @ recovery_matrix(sensor).T
    return np.asarray(raw - weight_wrench(sensor), dtype=np.float64)


def wrench_noise(sensor: ForceSensor) -> Array:
    """(k,) standard deviation of one unfiltered estimate: bridge noise and ADC rounding
    (LSB²/12) through C⁺."""
    var = sensor.noise**2 + sensor.adc_resolution**2 / 12.0
    pinv = recovery_matrix(sensor)
    return np.asarray(np.sqrt(var * np.sum(pinv**2, axis=1)), dtype=np.float64)


def low_pass_gain(sensor: ForceSensor, ts: float) -> float:
    """α of the first-order filter y⁺ = y + α (x − y) at sample time ts (exact for a step)."""
    return 1.0 - math.exp(-2.0 * math.pi * sensor.filter_cutoff * ts)


def low_pass(sensor: ForceSensor, x: Array, ts: float) -> Array:
    """Filter x (N, k) along time, starting from 0."""
    alpha = low_pass_gain(sensor, ts)
    y = np.zeros_like(np.asarray(x, dtype=np.float64))
    state = np.zeros(y.shape[1:])
    for k in range(y.shape[0]):
        state = state + alpha * (x[k] - state)
        y[k] = state
    return y


def dead_zone(force: Array, threshold: float) -> Array:
    """The horizontal force (2,) that moves the arm: 0 within `threshold` (N) of zero,
    shortened by the threshold beyond it (continuous)."""
    size = math.hypot(float(force[0]), float(force[1]))
    if size <= threshold:
        return np.zeros(2)
    return np.asarray(force * (1.0 - threshold / size), dtype=np.float64)
