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

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rtcli.core.errors import InvalidInputError, LimitViolation
from rtcli.core.limits import (
    MAX_PATH_SEGMENTS,
    MAX_SAMPLE_TIME,
    MAX_SAMPLES,
    MAX_SAMPLES_LONG,
    MIN_SAMPLE_TIME,
    check_samples,
)
from rtcli.core.paths.trajectory import JOINT_NAMES, Trajectory
from rtcli.core.profile import Profile
from rtcli.core.quantity import ANY, NON_NEGATIVE, field_bounds, quantity

TWO_PI = 2.0 * math.pi
TIME_TOLERANCE = 1e-9
"""s: a duration within this of a multiple of the sample time counts as that multiple."""

LIMIT_TOLERANCE = 1e-9
"""Relative (velocity, acceleration) and absolute (position, rad or m) slack of the limits."""

TAU_TOLERANCE = 1e-9
"""A sample within this fraction of a motion's duration of its start or end belongs to it."""

AXIS_UNITS: tuple[str, str] = ("rad", "m")
"""Units of [turntable, arm] positions."""


# --------------------------------------------------------------------------- spec types


@dataclass(frozen=True, kw_only=True)
class TurntableMove:
    """The turntable's motion within a segment: stroke (rad, signed), duration (s; None: the
    segment's)."""

    stroke: float = quantity("rad", ANY)
    duration: float | None = quantity("s", default=None)


@dataclass(frozen=True, kw_only=True)
class ArmMove:
    """The arm's motion within a segment: stroke (m, signed), duration (s; None: the
    segment's)."""

    stroke: float = quantity("m", ANY)
    duration: float | None = quantity("s", default=None)


@dataclass(frozen=True, kw_only=True)
class Segment:
    """One motion segment of duration `duration` (s); an axis left out (None) rests.

    `dwell` (s): the rest between this segment and the next one (None: the spec's `dwell`);
    after the path's very last segment `rest_after` applies instead.
    """

    duration: float = quantity("s")
    turntable: TurntableMove | None = None
    arm: ArmMove | None = None
    dwell: float | None = quantity("s", NON_NEGATIVE, default=None)


@dataclass(frozen=True, kw_only=True)
class StartPosition:
    """Where the path starts: turntable angle (rad), arm position (m)."""

    turntable: float = quantity("rad", ANY)
    arm: float = quantity("m", ANY)


@dataclass(frozen=True, kw_only=True)
class SkewSineSpec:
    """A skew-sine path: one wave of `segments`, repeated `waves` times.

    sample_time (s; None: the profile's controller sample time), dwell (s, default rest
    between segments), rest_before / rest_after (s, at rest before the first and after the
    last segment).
    """

    description: str = ""
    sample_time: float | None = quantity("s", default=None)
    start: StartPosition
    segments: tuple[Segment, ...]
    waves: int = 1
    dwell: float = quantity("s", NON_NEGATIVE, default=0.0)
    rest_before: float = quantity("s", NON_NEGATIVE, default=0.0)
    rest_after: float = quantity("s", NON_NEGATIVE, default=0.0)


def _bounds_problems(obj: Any, path: str, problems: list[tuple[str, str]]) -> None:
    """The loader's per-field checks (finite, within bounds), for specs built in Python."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{path}.{f.name}" if path else f.name
        if dataclasses.is_dataclass(value):
            _bounds_problems(value, key, problems)
        elif isinstance(value, tuple):
            for i, item in enumerate(value):
                if dataclasses.is_dataclass(item):
                    _bounds_problems(item, f"{key}[{i}]", problems)
        elif isinstance(value, float) and not isinstance(value, bool):
            if not math.isfinite(value):
                problems.append((key, f"{value!r}: expected a finite number"))
            elif (why := field_bounds(f).violation(value)) is not None:
                unit = str(f.metadata.get("unit", ""))
                problems.append((key, f"{f'{value:g} {unit}'.strip()}: expected {why}"))


def spec_problems(spec: SkewSineSpec) -> list[tuple[str, str]]:
    """Cross-field problems of a spec as (key path, message); empty when it is consistent."""
    problems: list[tuple[str, str]] = []
    _bounds_problems(spec, "", problems)
    if problems:
        return problems
    if spec.waves < 1:
        problems.append(("waves", f"{spec.waves}: expected an integer >= 1"))
    if not spec.segments:
        problems.append(("segments", "empty: expected at least one segment"))
    elif spec.waves * len(spec.segments) > MAX_PATH_SEGMENTS:
        problems.append(
            (
                "waves",
                f"{spec.waves:,} waves of {len(spec.segments)} segments: "
                f"{spec.waves * len(spec.segments):,} segments, more than MAX_PATH_SEGMENTS = "
                f"{MAX_PATH_SEGMENTS:,} (rtcli/core/limits.py)",
            )
        )
    if spec.sample_time is not None and not MIN_SAMPLE_TIME <= spec.sample_time <= MAX_SAMPLE_TIME:
        problems.append(
            (
                "sample_time",
                f"{spec.sample_time:g} s: expected {MIN_SAMPLE_TIME:g} to {MAX_SAMPLE_TIME:g} s "
                "(MIN_SAMPLE_TIME, MAX_SAMPLE_TIME in rtcli/core/limits.py)",
            )
        )
    for i, seg in enumerate(spec.segments):
        for name, move in (("turntable", seg.turntable), ("arm", seg.arm)):
            if move is not None and move.duration is not None and move.duration > seg.duration:
                problems.append(
                    (
                        f"segments[{i}].{name}.duration",
                        f"{move.duration:g} s: expected <= the segment's duration "
                        f"{seg.duration:g} s",
                    )
                )
    return problems


# --------------------------------------------------------------------------- limits


@dataclass(frozen=True, kw_only=True)
class AxisLimits:
    """Design limits of one axis: velocity (unit/s), acceleration (unit/s²), position range."""

    velocity: float
    acceleration: float
    position_min: float
    position_max: float


@dataclass(frozen=True, kw_only=True)
class PathLimits:
    """Design limits of both axes (turntable in rad, arm in m)."""

    turntable: AxisLimits
    arm: AxisLimits

    def axis(self, index: int) -> AxisLimits:
        """Limits of axis 0 (turntable) or 1 (arm)."""
        return (self.turntable, self.arm)[index]


DESIGN_LIMITS = PathLimits(
    turntable=AxisLimits(
        velocity=math.pi / 2, acceleration=math.pi / 2, position_min=-math.pi, position_max=math.pi
    ),
    arm=AxisLimits(velocity=1.0, acceleration=5.0, position_min=-0.270, position_max=0.365),
)
"""The paper's design limits (Table 1, §2): arm 1 m/s, 5 m/s², x in −0.270…+0.365 m;
turntable π/2 rad/s, π/2 rad/s², ±π rad."""


def path_limits(profile: Profile) -> PathLimits:
    """The limits a path must keep, taken from a profile."""
    rot, arm = profile.rotation, profile.arm
    return PathLimits(
        turntable=AxisLimits(
            velocity=rot.velocity_limit,
            acceleration=rot.acceleration_limit,
            position_min=rot.angle_min,
            position_max=rot.angle_max,
        ),
        arm=AxisLimits(
            velocity=arm.velocity_limit,
            acceleration=arm.acceleration_limit,
            position_min=arm.stroke_min,
            position_max=arm.stroke_max,
        ),
    )


def _shown_limit(value: float) -> str:
    """A limit as the paper writes it: 1.0, 5.0, 1.57."""
    text = f"{value:.3g}"
    return text if any(c in text for c in ".e") else text + ".0"


def _round_up(value: float, decimals: int) -> float:
    """`value` rounded up at `decimals`, so that a remedy shown with them is sufficient
    (a value too large to round, e.g. from a stroke of 1e308 m, is returned as it is)."""
    scale = 10.0**decimals
    if not abs(value) * scale < 1e15:
        return value
    return math.ceil(value * scale - 1e-9) / scale


def _fixed(value: float, decimals: int) -> str:
    """`value` with `decimals` decimals, or in exponent form when it is very large."""
    return f"{value:.{decimals}f}" if abs(value) < 1e6 else f"{value:.3g}"


_LIMIT_NOUN = ("angle limit", "stroke end")
_RANGE_NOUN = ("angle range", "stroke")


def _moves(seg: Segment) -> tuple[TurntableMove | None, ArmMove | None]:
    return seg.turntable, seg.arm


def limit_violations(spec: SkewSineSpec, limits: PathLimits) -> list[str]:
    """Every way `spec` breaks `limits`, one message each (segments numbered from 1 as
    listed in the spec; the velocity and acceleration of a segment are the same in every wave).

    Within one motion an axis moves monotonically, so its extreme positions are the ends
    of its motions; the start and every segment's end are checked in every wave.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        return _limit_violations(spec, limits)


def _limit_violations(spec: SkewSineSpec, limits: PathLimits) -> list[str]:
    messages: list[str] = []
    start = (spec.start.turntable, spec.start.arm)
    # positions at every segment end of every wave: (waves, segments, 2)
    strokes = np.array(
        [[0.0 if m is None else m.stroke for m in _moves(seg)] for seg in spec.segments]
    ).reshape(-1, 2)
    per_wave = np.cumsum(strokes, axis=0)
    drift = per_wave[-1] if len(per_wave) else np.zeros(2)
    ends = (
        np.asarray(start)[None, None, :]
        + np.arange(spec.waves)[:, None, None] * drift[None, None, :]
        + per_wave[None, :, :]
    )
    # an axis whose path spans more than its travel: no start fits, so say that instead
    overlong = set()
    for axis, name in enumerate(JOINT_NAMES):
        lim, unit = limits.axis(axis), AXIS_UNITS[axis]
        reached = np.concatenate(([start[axis]], ends[:, :, axis].ravel()))
        lo, hi = float(reached.min()), float(reached.max())
        travel = lim.position_max - lim.position_min
        if hi - lo > travel + LIMIT_TOLERANCE:
            overlong.add(axis)
            messages.append(
                f"{name}: the path spans {hi - lo:.3f} {unit} ({lo:.3f} to {hi:.3f} {unit}), "
                f"more than the {_RANGE_NOUN[axis]} of {travel:.3f} {unit} "
                f"({lim.position_min:.3f} to {lim.position_max:.3f} {unit}); shorten the "
                "strokes (no start position fits)"
            )
    for axis, name in enumerate(JOINT_NAMES):
        if axis in overlong:
            continue
        lim, unit, noun = limits.axis(axis), AXIS_UNITS[axis], _LIMIT_NOUN[axis]
        p = start[axis]
        for side, excess, bound in (
            ("upper", p - lim.position_max, lim.position_max),
            ("lower", lim.position_min - p, lim.position_min),
        ):
            if excess > LIMIT_TOLERANCE:
                messages.append(
                    f"start, {name}: position {_fixed(p, 3)} {unit} is {_fixed(excess, 3)} "
                    f"{unit} beyond the {side} {noun} {_fixed(bound, 3)} {unit}; move the start by "
                    f"≥ {_fixed(_round_up(excess, 3), 3)} {unit}"
                )
    for k, seg in enumerate(spec.segments):
        where = f"segment {k + 1}"
        for axis, move in enumerate(_moves(seg)):
            if move is None:
                continue
            name, unit, lim = JOINT_NAMES[axis], AXIS_UNITS[axis], limits.axis(axis)
            T = seg.duration if move.duration is None else move.duration
            h = abs(move.stroke)
            own = move.duration is not None
            lengthen = f"lengthen the {name}'s motion" if own else "lengthen the segment"
            v = 2.0 * h / T
            if v > lim.velocity * (1.0 + LIMIT_TOLERANCE):
                t_min = 2.0 * h / lim.velocity
                messages.append(
                    f"{where}, {name}: peak velocity {_fixed(v, 2)} {unit}/s exceeds "
                    f"{_shown_limit(lim.velocity)} {unit}/s; {lengthen} to "
                    f"≥ {_fixed(_round_up(t_min, 2), 2)} s"
                )
            a = TWO_PI * h / T**2
            if a > lim.acceleration * (1.0 + LIMIT_TOLERANCE):
                t_min = math.sqrt(TWO_PI * h / lim.acceleration)
                messages.append(
                    f"{where}, {name}: peak acceleration {_fixed(a, 2)} {unit}/s² exceeds "
                    f"{_shown_limit(lim.acceleration)} {unit}/s²; {lengthen} to "
                    f"≥ {_fixed(_round_up(t_min, 2), 2)} s"
                )
            if axis in overlong:
                continue
            noun = _LIMIT_NOUN[axis]
            positions = ends[:, k, axis]
            for side, excess_w, bound in (
                ("upper", positions - lim.position_max, lim.position_max),
                ("lower", lim.position_min - positions, lim.position_min),
            ):
                worst = float(excess_w.max())
                if worst <= LIMIT_TOLERANCE:
                    continue
                wave = int(np.argmax(excess_w >= worst - LIMIT_TOLERANCE))
                prefix = f"wave {wave + 1}, {where}" if spec.waves > 1 else where
                p = float(positions[wave])
                messages.append(
                    f"{prefix}, {name}: position reaches {_fixed(p, 3)} {unit}, "
                    f"{_fixed(worst, 3)} {unit} beyond the {side} {noun} {_fixed(bound, 3)} "
                    f"{unit}; shorten the stroke or move the start by "
                    f"≥ {_fixed(_round_up(worst, 3), 3)} {unit}"
                )
    return messages


SAMPLED_TOLERANCE = 1e-6
"""Relative slack of the limits on a sampled path read from a file (its times are whole ns,
its values rounded by the writer)."""

STEP_TOLERANCE = 0.02
"""Relative slack of the limits on the steps between two samples: a step |Δq|/Δt is a mean
of the velocity over the sample (at most the peak, which may fall between samples)."""


def sampled_limit_violations(
    t: NDArray[np.float64],
    q: NDArray[np.float64],
    dq: NDArray[np.float64],
    ddq: NDArray[np.float64],
    limits: PathLimits,
) -> list[str]:
    """Every way a sampled path breaks `limits`, one message each: t (N,) s; q, dq, ddq
    (N, 2) [turntable, arm]. A position outside the range, a velocity or an acceleration
    beyond its limit, and a step between two samples faster than the velocity limit allows
    (or a velocity step faster than the acceleration limit): a path that jumps cannot be
    followed, whatever its derivatives claim."""
    messages: list[str] = []
    dt = np.diff(t)
    with np.errstate(all="ignore"):
        for axis, name in enumerate(JOINT_NAMES):
            lim, unit = limits.axis(axis), AXIS_UNITS[axis]
            x, v, a = q[:, axis], dq[:, axis], ddq[:, axis]
            outside = (x < lim.position_min - SAMPLED_TOLERANCE) | (
                x > lim.position_max + SAMPLED_TOLERANCE
            )
            if outside.any():
                k = int(np.argmax(outside))
                messages.append(
                    f"{name}: position {_fixed(float(x[k]), 3)} {unit} at t = {t[k]:.3f} s is "
                    f"outside {lim.position_min:.3f}…{lim.position_max:.3f} {unit}"
                )
            vel, acc = f"{unit}/s", f"{unit}/s²"
            for what, values, bound, u, slack, limit in (
                ("velocity", v, lim.velocity, vel, SAMPLED_TOLERANCE, "velocity"),
                ("acceleration", a, lim.acceleration, acc, SAMPLED_TOLERANCE, "acceleration"),
                ("a step", np.diff(x) / dt, lim.velocity, vel, STEP_TOLERANCE, "velocity"),
                (
                    "a velocity step",
                    np.diff(v) / dt,
                    lim.acceleration,
                    acc,
                    STEP_TOLERANCE,
                    "acceleration",
                ),
            ):
                beyond = np.abs(values) > bound * (1.0 + slack)
                if beyond.any():
                    k = int(np.argmax(beyond))
                    messages.append(
                        f"{name}: {what} of {_fixed(abs(float(values[k])), 3)} {u} at t = "
                        f"{t[k]:.3f} s, beyond the {limit} limit {_shown_limit(bound)} {u}"
                    )
    return messages


class PathLimitViolation(LimitViolation):
    """A spec breaks the design limits; `violations` lists every message (without a source)."""

    def __init__(self, violations: list[str], limits: PathLimits, source: str | None = None):
        self.violations = list(violations)
        self.limits = limits
        prefix = f"{source}: " if source else ""
        tt, arm = limits.turntable, limits.arm
        hint = (
            f"limits: turntable {_shown_limit(tt.velocity)} rad/s, "
            f"{_shown_limit(tt.acceleration)} rad/s², {tt.position_min:.3f}…{tt.position_max:.3f}"
            f" rad; arm {_shown_limit(arm.velocity)} m/s, {_shown_limit(arm.acceleration)} m/s², "
            f"{arm.position_min:.3f}…{arm.position_max:.3f} m (from the profile)"
        )
        super().__init__("\n".join(prefix + v for v in self.violations), hint)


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
            [seg.duration if m is None or m.duration is None else m.duration for m in _moves(seg)]
            for seg in spec.segments
        ]
    )
    stroke_one = np.array(
        [[0.0 if m is None else m.stroke for m in _moves(seg)] for seg in spec.segments]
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
