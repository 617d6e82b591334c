"""The design limits a path must keep (`PathLimits`, from the profile: velocities,
accelerations, the angle range and the stroke), checked on a spec before it is built
(`limit_violations`) and on a sampled path read from a file (`sampled_limit_violations`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rtcli.core.errors import LimitViolation
from rtcli.core.paths.skew_sine_spec import (
    AXIS_UNITS,
    LIMIT_TOLERANCE,
    TWO_PI,
    ArmMove,
    Segment,
    SkewSineSpec,
    TurntableMove,
)
from rtcli.core.paths.trajectory import JOINT_NAMES
from rtcli.core.profile import Profile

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


def segment_moves(seg: Segment) -> tuple[TurntableMove | None, ArmMove | None]:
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
        [[0.0 if m is None else m.stroke for m in segment_moves(seg)] for seg in spec.segments]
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
        for axis, move in enumerate(segment_moves(seg)):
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
        if len(self.violations) == 1:
            super().__init__(prefix + self.violations[0], hint)
        else:
            count = f"{prefix}{len(self.violations)} design limits broken"
            super().__init__(count, hint, details=self.violations)
