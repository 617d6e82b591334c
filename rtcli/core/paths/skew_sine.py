"""Skew-sine (cycloidal) paths of the turntable and the arm, sampled for the 7 ms controller.

One motion of an axis by a signed stroke h (rad or m) over a duration T (s), from t0:

    s(τ) = h·(τ − sin(2πτ)/(2π)),   τ = (t − t0)/T ∈ [0, 1].

It starts and ends at rest with zero acceleration; peak velocity 2h/T at τ = ½, peak
acceleration ±2πh/T² at τ = ¼ and ¾. Jerk 4π²h/T³·cos 2πτ and snap −8π³h/T⁴·sin 2πτ are
given analytically too; the jerk jumps at both ends of a motion (the cycloid is C², not C³),
and at a motion's first and last instant (within 1e-9·T) the value from inside the motion
is returned.

How a spec becomes a path (`SkewSineSpec` → `build_path` → `SkewSinePath`):

- A *wave* is the spec's list of `segments` in order (e.g. out, then back); the path repeats
  it `waves` times.
- Segment k occupies [t0, t0 + D_k]. In it each axis moves during [t0, t0 + T_axis], with its
  own stroke (0: the axis rests) and its own duration T_axis ≤ D_k (default D_k); an axis
  that finishes early rests until the segment ends.
- Between consecutive segments the path dwells (both axes at rest) for the segment's `dwell`,
  default the spec's `dwell`. The path starts with `rest_before` and ends with `rest_after`.
- Samples are uniform: t = k·Ts from 0 to the end, and the end is the motion's end padded at
  rest to the next multiple of the sample time Ts (no padding when the total is a multiple
  within 1e-9 s). Durations therefore need not be multiples of Ts; choose them so for
  segment boundaries on samples. A consumer may ask for a finer step dt that divides the
  padded duration (e.g. Ts/n), getting the same end.

`Trajectory.segments` holds the (start, end) of every motion segment, dwells and rests
excluded; `SkewSinePath.waves` the (start, end) of every wave and `SkewSinePath.segment_wave`
the wave each segment belongs to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import (
    MAX_SAMPLES,
    MAX_SAMPLES_LONG,
    check_samples,
)
from rtcli.core.paths.path_limits import (
    PathLimits,
    PathLimitViolation,
    limit_violations,
    path_limits,
    segment_moves,
)
from rtcli.core.paths.skew_sine_spec import (
    TAU_TOLERANCE,
    TIME_TOLERANCE,
    TWO_PI,
    SkewSineSpec,
    spec_problems,
)
from rtcli.core.paths.trajectory import Trajectory
from rtcli.core.profile import Profile

# --------------------------------------------------------------------------- the path


@dataclass(frozen=True)
class SkewSinePath:
    """A spec resolved into absolute times: S motion segments over W waves.

    start: (2,) start position [rad, m]. segments: (S, 2) start and end of each motion
    segment, s. axis_duration: (S, 2) motion time of each axis in each segment, s.
    stroke: (S, 2) signed strokes [rad, m]. offset: (S, 2) position at each segment's start
    minus `start`. segment_wave: (S,) 0-based wave of each segment. segment_number: (S,)
    1-based number of each segment in the spec's list. waves: (W, 2) start of each wave's
    first segment and end of its last one, s. sample_time: Ts, s. duration: the path's end
    (the motion's end, rests included, padded to a multiple of Ts), s.
    """

    start: NDArray[np.float64]
    segments: NDArray[np.float64]
    axis_duration: NDArray[np.float64]
    stroke: NDArray[np.float64]
    offset: NDArray[np.float64]
    segment_wave: NDArray[np.int64]
    segment_number: NDArray[np.int64]
    waves: NDArray[np.float64]
    sample_time: float
    duration: float

    @property
    def end_position(self) -> NDArray[np.float64]:
        """(2,) position at the end of the path [rad, m]."""
        return np.asarray(self.start + self.offset[-1] + self.stroke[-1], dtype=np.float64)


def build_path(
    spec: SkewSineSpec,
    limits: PathLimits,
    default_sample_time: float,
    max_samples: int = MAX_SAMPLES,
) -> SkewSinePath:
    """Resolve `spec` into a path, refusing inconsistent specs (InvalidInputError), specs
    breaking `limits` (PathLimitViolation, every violation at once) and paths of more than
    `max_samples` samples (LimitViolation, before any sample is computed).

    default_sample_time: Ts (s) when the spec gives none, normally the profile's.
    """
    problems = spec_problems(spec)
    if problems:
        raise InvalidInputError("\n".join(f"{key}: {msg}" for key, msg in problems))
    violations = limit_violations(spec, limits)
    if violations:
        raise PathLimitViolation(violations, limits)
    Ts = default_sample_time if spec.sample_time is None else spec.sample_time
    if not (math.isfinite(Ts) and Ts > 0.0):
        raise InvalidInputError(f"sample time {Ts!r} s: expected a finite number > 0")

    n = len(spec.segments)
    seg_duration = np.array([seg.duration for seg in spec.segments] * spec.waves)
    dwell = np.array(
        [spec.dwell if seg.dwell is None else seg.dwell for seg in spec.segments] * spec.waves
    )
    dwell[-1] = 0.0  # after the last segment: rest_after
    starts = spec.rest_before + np.concatenate(([0.0], np.cumsum(seg_duration + dwell)[:-1]))
    segments = np.column_stack((starts, starts + seg_duration))
    one_wave = np.array(
        [
            [
                seg.duration if m is None or m.duration is None else m.duration
                for m in segment_moves(seg)
            ]
            for seg in spec.segments
        ]
    )
    stroke_one = np.array(
        [[0.0 if m is None else m.stroke for m in segment_moves(seg)] for seg in spec.segments]
    )
    axis_duration = np.tile(one_wave, (spec.waves, 1))
    stroke = np.tile(stroke_one, (spec.waves, 1))
    offset = np.vstack((np.zeros((1, 2)), np.cumsum(stroke, axis=0)[:-1]))
    segment_wave = np.repeat(np.arange(spec.waves, dtype=np.int64), n)
    waves = np.column_stack((segments[::n, 0], segments[n - 1 :: n, 1]))

    motion_end = float(segments[-1, 1]) + spec.rest_after
    check_samples(motion_end / Ts + 1.0, "the path", Ts, max_samples)
    k = round(motion_end / Ts)
    if abs(k * Ts - motion_end) > TIME_TOLERANCE:
        k = math.ceil(motion_end / Ts)
    return SkewSinePath(
        start=np.array([spec.start.turntable, spec.start.arm], dtype=np.float64),
        segments=segments,
        axis_duration=axis_duration,
        stroke=stroke,
        offset=offset,
        segment_wave=segment_wave,
        segment_number=np.tile(np.arange(1, n + 1, dtype=np.int64), spec.waves),
        waves=waves,
        sample_time=float(Ts),
        duration=max(k, 1) * Ts,
    )


def off_sample_boundaries(path: SkewSinePath) -> str | None:
    """Why a path's segment boundaries fall between samples, or None when all are on them.

    Durations need not be multiples of the sample time: each motion keeps its exact
    duration, its start and end then lie between two samples, and the path's end is padded
    at rest to the next sample. This says so (the CLI prints it as a warning), naming the
    first such boundary.
    """
    ts = path.sample_time
    times = path.segments.ravel()
    off = np.abs(times / ts - np.round(times / ts)) * ts > TIME_TOLERANCE
    if not off.any():
        return None
    k = int(np.argmax(off))
    segment, edge = divmod(k, 2)
    wave = f" of wave {path.segment_wave[segment] + 1}" if path.waves.shape[0] > 1 else ""
    return (
        f"{int(off.sum())} segment boundaries fall between samples, the first where segment "
        f"{path.segment_number[segment]}{wave} {('starts', 'ends')[edge]}, t = {times[k]:.4f} s: "
        f"durations are not multiples of the {ts * 1e3:g} ms sample time; the motions keep "
        f"their durations and the path ends padded at rest to {path.duration:.3f} s"
    )


def build_path_for_profile(
    spec: SkewSineSpec, profile: Profile, max_samples: int = MAX_SAMPLES
) -> SkewSinePath:
    """`build_path` with the limits and the sample time of `profile`."""
    return build_path(spec, path_limits(profile), profile.controller.sample_time, max_samples)


# --------------------------------------------------------------------------- evaluation


def cycloid(t: ArrayLike, stroke: ArrayLike, duration: ArrayLike) -> NDArray[np.float64]:
    """One skew-sine motion starting at t = 0 from 0, and its derivatives.

    t (s), stroke h and duration T (s) broadcast together to shape B. Returns (5, *B):
    position, velocity, acceleration, jerk, snap; at rest (0 before, h after) outside [0, T].
    """
    t_b, h, T = np.broadcast_arrays(
        np.asarray(t, dtype=np.float64),
        np.asarray(stroke, dtype=np.float64),
        np.asarray(duration, dtype=np.float64),
    )
    tau = t_b / T
    # closed interval, robust to rounding of sample times: at a motion's first and last
    # instant the jerk and snap are the values from inside the motion
    inside = (tau >= -TAU_TOLERANCE) & (tau <= 1.0 + TAU_TOLERANCE)
    tau = np.clip(tau, 0.0, 1.0)
    w = TWO_PI * tau
    sin, cos = np.sin(w), np.cos(w)
    out = np.empty((5, *t_b.shape), dtype=np.float64)
    out[0] = h * (tau - sin / TWO_PI)
    out[1] = np.where(inside, h / T * (1.0 - cos), 0.0)
    out[2] = np.where(inside, TWO_PI * h / T**2 * sin, 0.0)
    out[3] = np.where(inside, TWO_PI**2 * h / T**3 * cos, 0.0)
    out[4] = np.where(inside, -(TWO_PI**3) * h / T**4 * sin, 0.0)
    return out


@dataclass(frozen=True)
class PathSamples:
    """The path at times t (N,) s: q, dq, ddq, jerk dddq, snap ddddq, each (N, 2)
    [turntable (rad, rad/s, …), arm (m, m/s, …)]."""

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    ddq: NDArray[np.float64]
    dddq: NDArray[np.float64]
    ddddq: NDArray[np.float64]


def evaluate(path: SkewSinePath, t: ArrayLike) -> PathSamples:
    """The path and its first four derivatives at arbitrary times t (N,) s (at rest outside
    the segments, before 0 and after the end)."""
    times = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if times.ndim != 1:
        raise ValueError(f"t must be one-dimensional, got shape {times.shape}")
    idx = np.searchsorted(path.segments[:, 0], times, side="right") - 1
    started = idx >= 0
    i = np.maximum(idx, 0)
    local = np.where(started, times - path.segments[i, 0], -1.0)
    d = cycloid(local[:, None], path.stroke[i], path.axis_duration[i])  # (5, N, 2)
    d[0] += path.start[None, :] + path.offset[i]
    return PathSamples(t=times, q=d[0], dq=d[1], ddq=d[2], dddq=d[3], ddddq=d[4])


def sample_times(path: SkewSinePath, dt: float | None = None) -> NDArray[np.float64]:
    """Uniform times 0, dt, …, path.duration (s); dt defaults to the sample time Ts and must
    divide the path's duration (any Ts/n does)."""
    step = path.sample_time if dt is None else float(dt)
    if not (math.isfinite(step) and step > 0.0):
        raise InvalidInputError(f"dt {step!r} s: expected a finite number > 0")
    ratio = path.duration / step
    check_samples(ratio + 1.0, f"the path sampled every {step:g} s", step, MAX_SAMPLES_LONG)
    k = round(ratio)
    if k < 1 or abs(ratio - k) > 1e-6:
        raise InvalidInputError(
            f"dt {step:g} s does not divide the path's duration {path.duration:g} s",
            hint=f"use the sample time {path.sample_time:g} s divided by a whole number",
        )
    return np.linspace(0.0, path.duration, k + 1)


def sample_path(path: SkewSinePath, dt: float | None = None) -> PathSamples:
    """The path with jerk and snap, sampled uniformly at dt (default Ts), end included."""
    return evaluate(path, sample_times(path, dt))


def sample(path: SkewSinePath, dt: float | None = None) -> Trajectory:
    """The path as a `Trajectory` sampled uniformly at dt (default Ts), end included;
    `segments` are the motion segments (dwells and rests excluded)."""
    s = sample_path(path, dt)
    return Trajectory(
        t=s.t, q=s.q, dq=s.dq, ddq=s.ddq, segments=path.segments.copy(), waves=path.waves.copy()
    )
