"""Tracking-error, control-effort, parameter and path statistics (numbers only, no I/O).

Conventions: `t` (K,) s; signals (K, k) with one column per axis or motor; spans (W, 2)
start and end times in s, a sample belongs to a span when start ≤ t ≤ end (±1 ns).
A statistic over no samples is NaN; callers decide how to show it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rtcli.core.arrays import Array

PERCENTILE = 95.0
"""The percentile of |e| that `error_statistics` reports."""

SPAN_TOLERANCE = 1e-9
"""s: span limits are stored rounded to the nanosecond."""


def rms(e: NDArray[np.float64]) -> NDArray[np.float64]:
    """Root mean square along the samples axis: (N, k) → (k,)."""
    return np.asarray(np.sqrt(np.mean(np.square(e), axis=0)), dtype=np.float64)


def encoder_floor(q_d: Array, resolution: Array) -> Array:
    """(k,) the RMS error a perfect tracker would show on the encoders along the desired
    path q_d (K, k): the RMS of q_d − quantize(q_d), each column read to the nearest step
    of its resolution (k,; 0: exact, no floor). About resolution / √12 on a path that
    moves many steps."""
    step = np.where(resolution > 0.0, resolution, 1.0)
    read = np.where(resolution > 0.0, np.round(q_d / step) * step, q_d)
    return rms(q_d - read)


def _columns(x: ArrayLike, what: str) -> Array:
    array = np.asarray(x, dtype=np.float64)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2:
        raise ValueError(f"{what}: expected shape (K,) or (K, k), got {array.shape}")
    return array


def span_rms(t: ArrayLike, e: ArrayLike, spans: ArrayLike) -> Array:
    """RMS of e over each span: t (K,) ascending, e (K, k), spans (W, 2) s → (W, k); NaN
    if empty. Linear in K (each span a slice found by bisection)."""
    e2 = _columns(e, "e")
    t = np.asarray(t, dtype=np.float64)
    s = np.asarray(spans, dtype=np.float64).reshape(-1, 2)
    lo = np.searchsorted(t, s[:, 0] - SPAN_TOLERANCE, "left")
    hi = np.searchsorted(t, s[:, 1] + SPAN_TOLERANCE, "right")
    out = np.full((s.shape[0], e2.shape[1]), np.nan)
    for w in range(s.shape[0]):
        if hi[w] > lo[w]:
            out[w] = rms(e2[lo[w] : hi[w]])
    return out


@dataclass(frozen=True)
class AxisErrorStatistics:
    """Statistics of one axis's tracking error e (its unit: rad or m).

    rms, mean: over all samples; max_abs at max_abs_time (s, first occurrence);
    p95: 95th percentile of |e| (linear interpolation); span_rms (W,): RMS of each wave,
    NaN for a wave without samples (a run that stopped early); last_span_rms: of the last
    wave (NaN without waves).
    """

    rms: float
    max_abs: float
    max_abs_time: float
    mean: float
    p95: float
    span_rms: tuple[float, ...]

    @property
    def last_span_rms(self) -> float:
        """RMS over the last wave (NaN if there is none)."""
        return self.span_rms[-1] if self.span_rms else math.nan


def error_statistics(
    t: ArrayLike, e: ArrayLike, spans: ArrayLike
) -> tuple[AxisErrorStatistics, ...]:
    """Per-axis error statistics: t (K,) s, e (K, k), spans (W, 2) s → k entries."""
    e2 = _columns(e, "e")
    t = np.asarray(t, dtype=np.float64)
    if t.shape != (e2.shape[0],):
        raise ValueError(f"t has shape {t.shape}, e has {e2.shape[0]} samples")
    if e2.shape[0] == 0:
        nan = math.nan
        per_span = (nan,) * np.asarray(spans).reshape(-1, 2).shape[0]
        return tuple(AxisErrorStatistics(nan, nan, nan, nan, nan, per_span) for _ in e2.T)
    magnitude = np.abs(e2)
    peak = np.argmax(magnitude, axis=0)
    waves = span_rms(t, e2, spans)
    return tuple(
        AxisErrorStatistics(
            rms=float(rms(e2[:, i : i + 1])[0]),
            max_abs=float(magnitude[peak[i], i]),
            max_abs_time=float(t[peak[i]]),
            mean=float(np.mean(e2[:, i])),
            p95=float(np.percentile(magnitude[:, i], PERCENTILE)),
            span_rms=tuple(float(v) for v in waves[:, i]),
        )
        for i in range(e2.shape[1])
    )


@dataclass(frozen=True)
class MotorEffort:
    """Control effort of one motor: rms and peak |u| of the applied voltage (V), and the
    share of samples (0…1) in which the amplifier saturated (applied ≠ commanded)."""

    rms: float
    peak: float
    saturated_share: float


def effort_statistics(u_applied: ArrayLike, u_command: ArrayLike) -> tuple[MotorEffort, ...]:
    """Per-motor effort: u_applied, u_command (K, m) V → m entries (NaN for K = 0)."""
    applied = _columns(u_applied, "u_applied")
    command = _columns(u_command, "u_command")
    if applied.shape != command.shape:
        raise ValueError(f"u_applied {applied.shape} and u_command {command.shape} differ")
    if applied.shape[0] == 0:
        return tuple(MotorEffort(math.nan, math.nan, math.nan) for _ in applied.T)
    saturated = np.mean(applied != command, axis=0)
    return tuple(
        MotorEffort(
            rms=float(rms(applied[:, i : i + 1])[0]),
            peak=float(np.max(np.abs(applied[:, i]))),
            saturated_share=float(saturated[i]),
        )
        for i in range(applied.shape[1])
    )


@dataclass(frozen=True)
class ParameterDrift:
    """How far each control parameter moved: initial, final, change = final − initial
    (P,), relative = change / |initial| (NaN where initial = 0); `updates` the number of
    parameter sets after the initial one."""

    initial: Array
    final: Array
    change: Array
    relative: Array
    updates: int

    @property
    def largest_relative(self) -> float:
        """max |relative| over the parameters with a non-zero initial value (0 if none)."""
        finite = np.abs(self.relative[np.isfinite(self.relative)])
        return float(finite.max()) if finite.size else 0.0


def parameter_drift(history: ArrayLike) -> ParameterDrift:
    """From a parameter history (U, P), the first row the initial set, the last the final."""
    h = np.asarray(history, dtype=np.float64)
    if h.ndim != 2 or h.shape[0] == 0:
        raise ValueError(f"history: expected shape (U ≥ 1, P), got {h.shape}")
    initial, final = h[0].copy(), h[-1].copy()
    change = final - initial
    with np.errstate(divide="ignore", invalid="ignore"):
        relative = np.where(initial != 0.0, change / np.abs(initial), np.nan)
    return ParameterDrift(initial, final, change, relative, int(h.shape[0] - 1))


@dataclass(frozen=True)
class AxisPathStatistics:
    """A path along one axis (unit rad or m): lowest and highest position, stroke = their
    difference, peak |speed| (unit/s) and peak |acceleration| (unit/s²; NaN if unknown)."""

    minimum: float
    maximum: float
    stroke: float
    peak_speed: float
    peak_acceleration: float


def path_statistics(
    q: ArrayLike, dq: ArrayLike, ddq: ArrayLike | None = None
) -> tuple[AxisPathStatistics, ...]:
    """Per-axis path statistics: q, dq, ddq (N, k) → k entries (ddq None: NaN accelerations)."""
    q2, dq2 = _columns(q, "q"), _columns(dq, "dq")
    ddq2 = None if ddq is None or np.asarray(ddq).size == 0 else _columns(ddq, "ddq")
    if q2.shape[0] == 0:
        raise ValueError("q: a path needs at least one sample")
    low, high = q2.min(axis=0), q2.max(axis=0)
    speed = np.abs(dq2).max(axis=0)
    accel = np.abs(ddq2).max(axis=0) if ddq2 is not None else np.full(q2.shape[1], np.nan)
    return tuple(
        AxisPathStatistics(
            float(low[i]),
            float(high[i]),
            float(high[i] - low[i]),
            float(speed[i]),
            float(accel[i]),
        )
        for i in range(q2.shape[1])
    )


def peak_abs(x: ArrayLike) -> Array:
    """max |x| per column: (N, k) → (k,) (NaN for N = 0)."""
    x2 = _columns(x, "x")
    if x2.shape[0] == 0:
        return np.full(x2.shape[1], np.nan)
    return np.asarray(np.abs(x2).max(axis=0), dtype=np.float64)


def ratio(value: float, base: float) -> float:
    """value / base; 1 when both are 0, inf when only the base is 0, NaN if either is NaN."""
    if math.isnan(value) or math.isnan(base):
        return math.nan
    if base == 0.0:
        return 1.0 if value == 0.0 else math.inf
    return value / base


def percent_worse(value: float, base: float) -> float:
    """How much larger `value` is than `base`, in % (negative: better; NaN if undefined)."""
    return (ratio(value, base) - 1.0) * 100.0
