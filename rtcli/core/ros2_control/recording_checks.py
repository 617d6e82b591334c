"""What makes a recording of a real robot unusable, as pure checks on its arrays: each
returns the problem in words (naming the sample and its time) or None.

Times are shown in seconds from the first sample. The checks, in the order a reader
applies them: stamps that do not rise (`order_problem`: out of order, or a clock that
jumps back), a rate far from the controller's (`rate_problem`, on the median period, so
that a few late messages do not count), gaps of more than `MAX_GAP_PERIODS` periods
(`gap_problem`), values that are not finite (`finite_problem`) and positions outside
their bounds (`bounds_problem`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rtcli.core.arrays import Array, Nanoseconds

MIN_SAMPLES = 2
"""Samples a recording needs (a rate needs two)."""
RATE_TOLERANCE = 0.2
"""How far the median period may be from the expected one (a fraction of it)."""
MAX_GAP_PERIODS = 5.0
"""The longest step between two samples, in expected periods, before it is a gap."""
CLOCK_JUMP_NS = 1_000_000_000
"""A step back of a second or more is a clock that jumped, not a message out of order."""


def _at(stamps: Nanoseconds, k: int) -> str:
    """Sample k and its time from the first sample."""
    return f"sample {k} ({(int(stamps[k]) - int(stamps[0])) / 1e9:.3f} s)"


def order_problem(stamps: Nanoseconds) -> str | None:
    """The first sample whose stamp is not after its predecessor's."""
    steps = np.diff(np.asarray(stamps, dtype=np.int64))
    bad = np.flatnonzero(steps <= 0)
    if not bad.size:
        return None
    k = int(bad[0]) + 1
    back = -int(steps[k - 1])
    if back >= CLOCK_JUMP_NS:
        return (
            f"the clock jumps back by {back / 1e9:.3f} s at {_at(stamps, k)}: stamped "
            f"{int(stamps[k])} ns after {int(stamps[k - 1])} ns"
        )
    return (
        f"stamps out of order: {_at(stamps, k)} is stamped {int(stamps[k])} ns, not after "
        f"sample {k - 1} at {int(stamps[k - 1])} ns"
    )


def rate_problem(stamps: Nanoseconds, period: float) -> str | None:
    """A median period (s) further than `RATE_TOLERANCE` from `period` (s)."""
    steps = np.diff(np.asarray(stamps, dtype=np.int64))
    median = float(np.median(steps)) / 1e9
    if abs(median / period - 1.0) <= RATE_TOLERANCE:
        return None
    return (
        f"sampled at {1.0 / median:.1f} Hz (median period {median * 1e3:.3f} ms), expected "
        f"{1.0 / period:.1f} Hz ({period * 1e3:.3f} ms)"
    )


def gap_problem(stamps: Nanoseconds, period: float) -> str | None:
    """The first step longer than `MAX_GAP_PERIODS` periods (s)."""
    steps = np.diff(np.asarray(stamps, dtype=np.int64))
    bad = np.flatnonzero(steps > int(MAX_GAP_PERIODS * period * 1e9))
    if not bad.size:
        return None
    k = int(bad[0])
    gap = int(steps[k]) / 1e9
    return (
        f"a gap of {gap:.3f} s after {_at(stamps, k)}: about {round(gap / period) - 1} "
        f"samples missing (more than {MAX_GAP_PERIODS:g} periods of {period * 1e3:g} ms)"
    )


def finite_problem(
    stamps: Nanoseconds, values: Array, names: Sequence[str], what: str
) -> str | None:
    """The first value of `values` (N, J) that is NaN or ±inf: joint names (J,), `what`
    they are (position, velocity)."""
    bad = ~np.isfinite(np.asarray(values, dtype=np.float64))
    if not bad.any():
        return None
    k, j = (int(i) for i in np.argwhere(bad)[0])
    return f"{names[j]} {what} is {float(values[k, j])!r} at {_at(stamps, k)}"


def bounds_problem(
    stamps: Nanoseconds, positions: Array, names: Sequence[str], bounds: Array
) -> str | None:
    """The first position of `positions` (N, J) outside its joint's [low, high] of
    `bounds` (J, 2)."""
    low, high = bounds[:, 0], bounds[:, 1]
    bad = (positions < low) | (positions > high)
    if not bad.any():
        return None
    k, j = (int(i) for i in np.argwhere(bad)[0])
    return (
        f"{names[j]} at {float(positions[k, j]):.6g} at {_at(stamps, k)}, beyond its bounds "
        f"[{low[j]:.6g}, {high[j]:.6g}]"
    )
