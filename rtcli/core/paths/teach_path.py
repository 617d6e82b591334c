"""The recorded motion of a teach session → the nominal path that replays it.

The encoders' readings of [φ, x] are smoothed by a Gaussian kernel (zero phase: the path
is not delayed), with its exact derivatives: q = Σ q_j g(t − t_j), q̇ = Σ q_j g′(t − t_j),
q̈ = Σ q_j g″(t − t_j) are the samples of one smooth function and its derivatives, which
the feedforward needs. Before the motion starts and after the command came to rest the
readings are replaced by their value at those instants, and the path is padded at rest,
so that it starts and ends exactly at rest (q̇ = q̈ = 0). The result is sampled at the
controller's Ts, on the session's own time base (sample k of the path is sample k of the
session) and checked against the design limits.

Motion segments (Trajectory.segments) are the spans where either axis moves faster than
`MOVING` of its peak speed; the whole motion is one wave.
"""

from __future__ import annotations

import math

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.errors import LimitViolation
from rtcli.core.paths.path_limits import PathLimits
from rtcli.core.paths.skew_sine_spec import LIMIT_TOLERANCE
from rtcli.core.paths.trajectory import Trajectory

SMOOTHING = 0.04
"""σ of the Gaussian kernel, s: well above the plant's 18 Hz mode and the encoder steps,
well below a human's motions."""

KERNEL_WIDTH = 4.0
"""The kernel is cut at ± this many σ."""

REST = 0.35
"""s at rest after the motion, beyond the kernel's reach."""

MOVING = 0.01
"""Share of an axis's peak speed above which it counts as moving (for the segments)."""


def gaussian_kernels(sigma: float, ts: float) -> tuple[Array, Array, Array]:
    """g, g′, g″ (2 m + 1,) sampled at multiples of ts, scaled so that a constant is kept
    (Σ g = 1) and has zero derivatives (Σ g′ = Σ g″ = 0) and a ramp keeps its slope."""
    m = math.ceil(KERNEL_WIDTH * sigma / ts)
    s = ts * np.arange(-m, m + 1)
    g = np.exp(-0.5 * (s / sigma) ** 2)
    g /= g.sum()
    d1 = -s / sigma**2 * g
    d1 /= -(d1 * s).sum()  # Σ g′(−s) s ... a ramp a·t maps to slope a
    d2 = (s**2 / sigma**4 - 1.0 / sigma**2) * g
    d2 -= d2.mean()
    d2 /= 0.5 * (d2 * s**2).sum()  # a parabola ½ a t² maps to curvature a
    return g, d1, d2


def _smooth(q: Array, kernel: Array) -> Array:
    """Σ_j q_j k(t_i − t_j) along axis 0 of (N, d), the ends extended at rest."""
    m = (kernel.shape[0] - 1) // 2
    padded = np.concatenate([np.repeat(q[:1], m, axis=0), q, np.repeat(q[-1:], m, axis=0)])
    out = np.empty_like(q)
    for i in range(q.shape[1]):
        out[:, i] = np.convolve(padded[:, i], kernel, mode="valid")
    return out


def _moving_spans(t: Array, dq: Array) -> Array:
    """(S, 2) start and end times of the spans where an axis moves."""
    peak = np.abs(dq).max(axis=0)
    moving = np.any(np.abs(dq) > MOVING * np.where(peak > 0.0, peak, np.inf), axis=1)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], moving.astype(np.int8), [0]])))
    starts, ends = edges[::2], edges[1::2] - 1
    return np.column_stack([t[starts], t[ends]]) if starts.size else np.zeros((0, 2))


def nominal_path(
    t: Array,
    q: Array,
    motion_start: int,
    motion_end: int,
    ts: float,
    sigma: float = SMOOTHING,
) -> Trajectory:
    """The nominal path of a recording q (N, 2) [φ, x] at times t = k ts (N,): smoothed,
    at rest before sample `motion_start` and from sample `motion_end` on, padded at rest
    so that the kernel ends before the last sample."""
    m = math.ceil(KERNEL_WIDTH * sigma / ts)
    k0 = max(0, min(motion_start, q.shape[0] - 1))
    k1 = max(k0, min(motion_end, q.shape[0] - 1))
    length = max(q.shape[0], k1 + m + round(REST / ts) + 1)
    held = np.empty((length, 2))
    held[:k0] = q[k0]
    held[k0 : k1 + 1] = q[k0 : k1 + 1]
    held[k1 + 1 :] = q[k1]
    g, d1, d2 = gaussian_kernels(sigma, ts)
    qs, dqs, ddqs = (_smooth(held, kernel) for kernel in (g, d1, d2))
    tt = ts * np.arange(length)
    # exactly at rest wherever the kernel sees only rest
    for lo, hi, value in ((0, max(0, k0 - m), held[0]), (k1 + m + 1, length, held[-1])):
        qs[lo:hi], dqs[lo:hi], ddqs[lo:hi] = value, 0.0, 0.0
    spans = _moving_spans(tt, dqs)
    waves = np.array([[spans[0, 0], spans[-1, 1]]]) if spans.shape[0] else np.zeros((0, 2))
    return Trajectory(t=tt, q=qs, dq=dqs, ddq=ddqs, segments=spans, waves=waves)


def check_limits(trajectory: Trajectory, limits: PathLimits) -> None:
    """Raise LimitViolation when the path leaves a position range or exceeds a design
    velocity or acceleration."""
    problems = []
    for i, (name, unit) in enumerate((("turntable", "rad"), ("arm", "m"))):
        ax = limits.axis(i)
        q, dq, ddq = trajectory.q[:, i], trajectory.dq[:, i], trajectory.ddq[:, i]
        if q.min() < ax.position_min - LIMIT_TOLERANCE or q.max() > ax.position_max + 1e-9:
            problems.append(
                f"{name} reaches {q.min():+.4f} … {q.max():+.4f} {unit}, beyond "
                f"{ax.position_min:+.4f} … {ax.position_max:+.4f} {unit}"
            )
        for what, values, bound, u in (
            ("velocity", dq, ax.velocity, f"{unit}/s"),
            ("acceleration", ddq, ax.acceleration, f"{unit}/s²"),
        ):
            peak = float(np.abs(values).max())
            if peak > bound * (1.0 + LIMIT_TOLERANCE):
                k = int(np.argmax(np.abs(values)))
                problems.append(
                    f"{name} {what} {peak:.3g} {u} at t = {trajectory.t[k]:.3f} s, "
                    f"beyond its limit {bound:.3g} {u}"
                )
    if problems:
        raise LimitViolation(
            "the taught path breaks the design limits: " + "; ".join(problems),
            hint="guide the arm more slowly (the operator's hand.speed, hand.max_force)",
        )


def passage_errors(trajectory: Trajectory, points: Array, tolerance: Array) -> Array:
    """(P, 2) how close the path passes each point (P, 2) [rad, m], in order: at the sample
    that minimises max(|Δφ|/tol_φ, |Δx|/tol_x) after the previous point's, |Δφ| and |Δx|."""
    out = np.zeros((points.shape[0], 2))
    k0 = 0
    for i, p in enumerate(points):
        err = np.abs(trajectory.q[k0:] - p)
        k = k0 + int(np.argmin(np.max(err / tolerance, axis=1)))
        out[i] = np.abs(trajectory.q[k] - p)
        k0 = k
    return out
