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

`ForceSensor` is the profile's `force_sensor` block (`Profile.force_sensor`, `DEFAULT_SENSOR`
when a profile leaves it out). This module sits below `rtcli.core.profile` and does not
import it: the layering is one-way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rtcli.core.errors import InvalidInputError
from rtcli.core.quantity import NON_NEGATIVE, Bounds, quantity

Array = NDArray[np.float64]

GRAVITY = 9.80665
"""Standard gravity, m/s²."""

BRIDGES = 6
"""Number of strain-gauge bridges (the fields bridge_1 … bridge_6 of the bridges topic)."""

MAX_CONDITION = 100.0
"""Largest admissible condition number of the calibration matrix, its columns scaled to
unit norm (so that N and N m columns compare): beyond it the bridges cannot tell the
wrench's components apart, and C⁺ amplifies the bridge noise more than a hundredfold."""

FRAME_ID = "force_sensor"
"""frame_id of the estimated wrench."""


@dataclass(frozen=True, kw_only=True)
class Admittance:
    """Hand guiding: M a + D v = F per axis, on the force of the hand (after the sensor).

    Turntable: virtual inertia (kg m²) and damping (N m s/rad) driven by the tangential
    force × the sensor's radius; arm: virtual mass (kg) and damping (N s/m) driven by the
    radial force. The vertical force is ignored. A horizontal force below `threshold` (N)
    moves nothing (a dead zone: above it the force counts less the threshold). The guided
    motion keeps `limit_fraction` of the design velocity and acceleration limits and
    `position_margin` (m or rad) inside the stroke ends and angle limits.
    """

    turntable_inertia: float = quantity("kg m^2")
    turntable_damping: float = quantity("N m s/rad")
    arm_mass: float = quantity("kg")
    arm_damping: float = quantity("N s/m")
    threshold: float = quantity("N", NON_NEGATIVE)
    limit_fraction: float = quantity("1", Bounds(gt=0.0, le=1.0), default=0.9)
    position_margin: float = quantity("m", NON_NEGATIVE, default=0.002)


@dataclass(frozen=True, kw_only=True)
class ForceSensor:
    """The 3-D strain-gauge force sensor with its ADC, its handle and the guiding law.

    calibration: 6 rows (bridges) × 3 columns (Fx, Fy, Fz; V/N) or 6 columns (…, Mx, My,
    Mz; V/(N m)). offset: (6,) V; drift: (6,) V/s; noise: V RMS per bridge; adc_range:
    ±V; adc_resolution: V per LSB; filter_cutoff: Hz; tare_time: s; handle_mass: kg;
    handle_offset: (3,) m, its centre of mass in the sensor frame.
    """

    calibration: tuple[tuple[float, ...], ...]
    offset: tuple[float, ...]
    drift: tuple[float, ...]
    noise: float = quantity("V", NON_NEGATIVE)
    adc_range: float = quantity("V")
    adc_resolution: float = quantity("V", NON_NEGATIVE)
    filter_cutoff: float = quantity("Hz")
    tare_time: float = quantity("s")
    handle_mass: float = quantity("kg", NON_NEGATIVE)
    handle_offset: tuple[float, float, float]
    admittance: Admittance


def _column_condition(c: Array) -> float:
    norms = np.linalg.norm(c, axis=0)
    if np.any(norms == 0.0):
        return math.inf
    s = np.linalg.svd(c / norms, compute_uv=False)
    singular = s[-1] <= s[0] * max(c.shape) * np.finfo(np.float64).eps
    return math.inf if singular else float(s[0] / s[-1])


def force_sensor_problems(sensor: ForceSensor, prefix: str = "") -> list[tuple[str, str]]:
    """Cross-field problems as (key path, message): the calibration's shape and condition,
    the lengths of offset and drift, the ADC's resolution against its range."""
    key = (prefix + ".") if prefix else ""
    problems: list[tuple[str, str]] = []
    rows = sensor.calibration
    widths = sorted({len(r) for r in rows})
    if len(rows) != BRIDGES or len(widths) != 1 or widths[0] not in (3, 6):
        shape = f"{len(rows)} rows of {'/'.join(str(w) for w in widths) or 0} columns"
        problems.append(
            (
                f"{key}calibration",
                f"{shape}: expected a {BRIDGES} x 3 (forces) or {BRIDGES} x 6 (forces and "
                "moments) matrix, one row per bridge",
            )
        )
    else:
        kappa = _column_condition(np.array(rows, dtype=float))
        if not kappa <= MAX_CONDITION:
            what = "singular" if math.isinf(kappa) else f"ill-conditioned ({kappa:.3g})"
            problems.append(
                (
                    f"{key}calibration",
                    f"{what}: its condition number (columns scaled to unit norm) must be at "
                    f"most {MAX_CONDITION:g}; the bridges cannot tell the forces apart",
                )
            )
    for name in ("offset", "drift"):
        values = getattr(sensor, name)
        if len(values) != BRIDGES:
            problems.append((f"{key}{name}", f"{len(values)} values: expected {BRIDGES}, V"))
    if sensor.adc_resolution >= sensor.adc_range:
        problems.append(
            (
                f"{key}adc_resolution",
                f"{sensor.adc_resolution:g} V: expected below adc_range {sensor.adc_range:g} V",
            )
        )
    return problems


def check_force_sensor(sensor: ForceSensor, prefix: str = "force_sensor") -> None:
    """Raise InvalidInputError listing every problem of `sensor`."""
    problems = force_sensor_problems(sensor, prefix)
    if problems:
        raise InvalidInputError("\n".join(f"{k}: {m}" for k, m in problems))


DEFAULT_SENSOR = ForceSensor(
    calibration=(
        (0.0500, 0.0012, -0.0008),
        (-0.0490, 0.0010, 0.0015),
        (0.0009, 0.0510, -0.0011),
        (-0.0014, -0.0495, 0.0007),
        (0.0011, -0.0006, 0.0480),
        (-0.0007, 0.0013, -0.0505),
    ),
    offset=(0.120, -0.080, 0.050, 0.150, -0.110, 0.070),
    drift=(2.0e-5, -1.0e-5, 1.5e-5, -2.0e-5, 1.0e-5, 0.5e-5),
    noise=0.002,
    adc_range=10.0,
    adc_resolution=20.0 / 4096.0,
    filter_cutoff=10.0,
    tare_time=0.2,
    handle_mass=0.4,
    handle_offset=(0.06, 0.0, -0.02),
    admittance=Admittance(
        turntable_inertia=3.0,
        turntable_damping=30.0,
        arm_mass=10.0,
        arm_damping=100.0,
        threshold=1.0,
        limit_fraction=0.9,
        position_margin=0.002,
    ),
)
"""The sensor of the default profile (the numbers of its `force_sensor` block)."""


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
