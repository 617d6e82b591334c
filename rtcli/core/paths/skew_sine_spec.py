"""What a skew-sine spec says (`SkewSineSpec`: a start, the segments of one wave, the waves,
dwells and rests) and its own consistency checks (`spec_problems`); `rtcli.core.paths.skew_sine`
builds the path from it."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from rtcli.core.limits import (
    MAX_PATH_SEGMENTS,
    MAX_SAMPLE_TIME,
    MIN_SAMPLE_TIME,
)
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
