"""Tune the PD of a profile to a stated criterion on the sampled closed loop.

Criterion (`rtcli model margins` shows the figures):

* robust: at every operating point — both stroke ends, empty and at the maximum load —
  every one of the six feedback gains has a gain margin of at least 2.5 (the sampled
  loop, 7 ms, the voltage held from the profile's computation delay on:
  `rtcli.core.control.margins`);
* both ways: none of them destabilises the loop when divided by 2.5 either (a loop that
  feeds back the turntable's angle across the gears is only conditionally stable: too
  little motor-angle gain under a large turntable gain lets the 18 Hz mode go);
* not conservative: each gain's smallest margin over those four points is at most 4;
* within that, as much bandwidth as it allows: maximise, for each axis, the frequency of
  its slowest closed-loop pole at its worst operating point.

At rest the rotation and the translation loops decouple, so the four rotation gains and
the two arm gains are searched separately (differential evolution over the logarithms of
the gains, a fixed seed: the same gains on every run). The gains are then rounded to
three significant figures, and the margins of the rounded gains printed.

The literal band — every margin between 2.5 and 4 at all four points — cannot be met by
a fixed PD: a gain acting on the turntable sees its inertia vary 5.6× over stroke and
load (11.2–62.4 kg m²), and a margin with it. The script shows how close the band can be
approached (the smallest achievable largest excess, `--band`).

    python benchmarks/tune_pd.py [--profile P] [--band]
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution

from rtcli.core.control.margins import (
    GAIN_NAMES,
    MAX_FACTOR,
    MIN_FACTOR,
    SampledLoop,
    gain_margin,
    loop_at,
    operating_points,
    poles_of,
    spectral_radius,
)
from rtcli.core.profile import Profile
from rtcli.io.profile_yaml import load_profile

LOWEST_MARGIN = 2.5
HIGHEST_MARGIN = 4.0
SEARCH_BAND = (2.55, 3.95)
"""The search's own bounds, a little inside [2.5, 4], so that rounding the gains to three
significant figures keeps their margins within [2.5, 4]."""
SEARCHED_FACTORS = (50.0, 1.0 / SEARCH_BAND[0])
"""During the search, margins are looked for only as far as the criterion needs."""
AXES = {
    axis: tuple(GAIN_NAMES.index(name) for name in names)
    for axis, names in (
        ("rotation", ("kp_rotation_motor", "kp_turntable", "kd_rotation_motor", "kd_turntable")),
        ("translation", ("kp_arm", "kd_arm")),
    )
}
"""The gains of each axis's loop, as indices into GAIN_NAMES."""
GAIN_AXIS = {i: axis for axis, which in AXES.items() for i in which}
"""The axis each gain (index into GAIN_NAMES) acts in."""
SEARCH_RANGE = {  # gains searched within, V per unit error (log-uniform)
    "kp_rotation_motor": (1.0, 300.0),
    "kp_turntable": (10.0, 1e4),
    "kp_arm": (300.0, 1e5),
    "kd_rotation_motor": (1e-3, 1.0),
    "kd_turntable": (1e-2, 300.0),
    "kd_arm": (0.1, 1000.0),
}
SEED = 1


def margins(
    loops: list[SampledLoop],
    gains: np.ndarray,
    which: tuple[int, ...],
    highest: float = MAX_FACTOR,
    lowest: float = MIN_FACTOR,
) -> tuple[np.ndarray, np.ndarray]:
    """(points, len(which)) upper gain margins (inf where a gain never destabilises the
    loop up to `highest`) and lower ones (0 where reducing it to `lowest` never does), each
    of its own axis's loop (at rest the axes decouple); NaN everywhere when that loop is
    unstable as it stands."""
    upper = np.full((len(loops), len(which)), np.nan)
    lower = upper.copy()
    for p, loop in enumerate(loops):
        for c, i in enumerate(which):
            axis = GAIN_AXIS[i]
            if spectral_radius(loop, gains, axis) >= 1.0:
                return np.full_like(upper, np.nan), np.full_like(lower, np.nan)
            m = gain_margin(loop, gains, i, highest, lowest, axis)
            upper[p, c] = math.inf if m.upper is None else m.upper
            lower[p, c] = 0.0 if m.lower is None else m.lower
    return upper, lower


def slowest_pole(loops: list[SampledLoop], gains: np.ndarray, axis: str) -> float:
    """The frequency (Hz) of the axis's slowest closed-loop pole, at the worst point."""
    return min(min(p.frequency for p in poles_of(loop, gains) if p.axis == axis) for loop in loops)


def criterion(
    loops: list[SampledLoop], start: np.ndarray, axis: str
) -> Callable[[np.ndarray], float]:
    """The function the search minimises over the logarithms of the axis's gains: below 0
    (minus the slowest pole, in units of 100 Hz) where the margins hold; above 1 by the
    total violation (in log-margin) where they do not."""
    which = AXES[axis]
    floor, ceiling = (math.log(v) for v in SEARCH_BAND)

    def cost(log_gains: np.ndarray) -> float:
        gains = start.copy()
        gains[list(which)] = np.exp(log_gains)
        m, reduced = margins(loops, gains, which, *SEARCHED_FACTORS)
        if np.isnan(m).any():
            return 10.0
        log_m = np.log(np.minimum(m, 1e6))
        violation = np.maximum(floor - log_m, 0.0).sum()
        violation += np.maximum(np.log(np.maximum(reduced, 1e-6)) + floor, 0.0).sum()  # ÷ 2.55
        violation += np.maximum(log_m.min(axis=0) - ceiling, 0.0).sum()
        if violation > 0.0:
            return 1.0 + float(violation)
        return -slowest_pole(loops, gains, axis) / 100.0

    return cost


def band_excess(
    loops: list[SampledLoop], start: np.ndarray, axis: str
) -> Callable[[np.ndarray], float]:
    """The largest distance (in log-margin) of any of the axis's margins from [2.5, 4]."""
    which = AXES[axis]
    floor, ceiling = math.log(LOWEST_MARGIN), math.log(HIGHEST_MARGIN)

    def cost(log_gains: np.ndarray) -> float:
        gains = start.copy()
        gains[list(which)] = np.exp(log_gains)
        m, _ = margins(loops, gains, which, *SEARCHED_FACTORS)
        if np.isnan(m).any():
            return 10.0
        log_m = np.log(np.minimum(m, 1e6))
        return float(np.maximum(np.maximum(floor - log_m, log_m - ceiling), 0.0).max())

    return cost


def search(cost: Callable[[np.ndarray], float], axis: str) -> tuple[np.ndarray, float]:
    """Differential evolution over the log-gains of an axis: (the best log-gains, its cost)."""
    bounds = [tuple(math.log(v) for v in SEARCH_RANGE[GAIN_NAMES[i]]) for i in AXES[axis]]
    result = differential_evolution(
        cost, bounds, seed=SEED, maxiter=60, popsize=10, tol=1e-6, polish=False
    )
    return np.asarray(result.x), float(result.fun)


def rounded(value: float, figures: int = 3) -> float:
    """value to `figures` significant figures."""
    return float(f"{value:.{figures - 1}e}")


def print_margins(profile: Profile, loops: list[SampledLoop], gains: np.ndarray) -> None:
    """The gains and their margins at each operating point."""
    points = operating_points(profile)
    m, reduced = margins(loops, gains, tuple(range(len(GAIN_NAMES))))
    print(f"{'gain':<20}{'value':>10}  " + "".join(f"{x:+.3f} m {w:2.0f} kg  " for x, w in points))
    for i, name in enumerate(GAIN_NAMES):
        cells = (
            f"{v:>6.2f}" + (f" (÷{1 / r:.2f})" if r > 0.0 else " " * 8)
            for v, r in zip(m[:, i], reduced[:, i], strict=True)
        )
        print(f"{name:<20}{gains[i]:>10.4g}  " + "".join(f"{c:>14}  " for c in cells))
    print("(÷f: dividing the gain by f destabilises the loop)")
    for axis in AXES:
        print(f"slowest {axis} pole, worst point: {slowest_pole(loops, gains, axis):.2f} Hz")


def main() -> None:
    """Search, round, print."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--profile", type=Path, default=None)
    parser.add_argument(
        "--band", action="store_true", help="Also: how close the literal band can be met."
    )
    args = parser.parse_args()
    start_time = time.perf_counter()
    profile = load_profile(args.profile).profile
    delay = profile.controller.computation_delay
    print(f"computation delay {delay * 1e3:g} ms")
    loops = [loop_at(profile, x, load) for x, load in operating_points(profile)]
    old = profile.controller.pd.as_array()
    print("the profile's PD:")
    print_margins(profile, loops, old)

    gains = old.copy()
    for axis, which in AXES.items():
        best, _ = search(criterion(loops, old, axis), axis)
        gains[list(which)] = [rounded(float(v)) for v in np.exp(best)]
    print("\ntuned (3 significant figures):")
    print_margins(profile, loops, gains)
    print("\ncontroller.pd:")
    for name, value in zip(GAIN_NAMES, gains, strict=True):
        print(f"  {name}: {value:g}")

    if args.band:
        print("\nthe literal band [2.5, 4] at every point, as close as it can be met:")
        for axis, which in AXES.items():
            best, excess = search(band_excess(loops, gains, axis), axis)
            trial = gains.copy()
            trial[list(which)] = np.exp(best)
            names = ", ".join(f"{GAIN_NAMES[i]} {trial[i]:.3g}" for i in which)
            print(f"  {axis}: largest excess ×{math.exp(excess):.2f} beyond the band ({names})")
    print(f"({time.perf_counter() - start_time:.0f} s)")


if __name__ == "__main__":
    main()
