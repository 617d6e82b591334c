"""What the adaptation does with a feedback gain that is wrong: claim 5 and the safety rule.

Claim 5 (§4.2, "the adaptation mechanism is able to stabilize an initial unstable
controller"): each of the six gains pushed past its upper margin — 1.3 × the largest
margin over the arm positions the path visits at that load (so the fixed loop is
unstable wherever the path goes, held only by the amplifiers' saturation) and × 5 —
replayed with fixed gains and adaptive, at 0 and 50 kg, on both of the paper's paths.
Each case's outcome compares the adaptive run's last wave with the fixed run's and with
the profile's own PD run:

* stabilised — back within `BACK_TO_NORMAL` × the profile's PD's error;
* calmer — below the fixed run's by `CALMER` or more, but not back to normal;
* unchanged — within that factor either way;
* worse — above the fixed run's by that factor;
* diverged — the adaptive run stopped (a state, a voltage or a table beyond its bounds).

Why most cannot be stabilised: Seraji's gain laws are gradient laws, K̇p ∝ R eᵀ and
K̇d ∝ R ėᵀ; R is mostly the position error (P2 e, the profile's Lyapunov weights), so a
proportional gain's integrand R e is ≥ 0 whenever an error persists, and the law only ever
raises it — an instability from a gain that is too high is what it cannot cure (the
leakage pulls back only to the stored gain, the wrong one). A derivative gain's integrand
R ė changes sign in an oscillation, and can fall.

The safety rule: a loop that is stable without the adaptation (the gain × 2 or ÷ 2, inside
its margins at every point, the profile's criterion being 2.5) never diverges with it, at
0 and 50 kg, on both paths, with the model exact and 30 % off either way.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from rtcli.core.control.margins import analyse
from rtcli.core.control.parameters import FEEDBACK_GAINS, GAIN_NAMES
from rtcli.core.control.replay import ReplaySettings, replay
from rtcli.core.control.run_result import RunResult
from rtcli.core.control.schedule import Schedule
from rtcli.core.paths.trajectory import Trajectory
from rtcli.core.profile import Profile
from rtcli.core.study.statistics import span_rms

PAST_MARGIN = 1.3
"""A gain × this × its largest upper margin at the load: unstable at every point."""
POSITIONS = 5
"""Arm positions, evenly over the path's range, at which the margins are found."""
FACTOR = 5.0
"""The second case: the gain × 5 (the paper says nothing of how far)."""
BACK_TO_NORMAL = 3.0
"""Within this factor of the profile's own PD's last-wave error: stabilised."""
CALMER = 2.0
"""By this factor below (above) the fixed run's last wave: calmer (worse)."""
SAFE_FACTORS = (2.0, 0.5)
"""The safety rule's gains: × 2 and ÷ 2, inside the profile's 2.5 margins everywhere."""
SAFE_MODEL_ERRORS = (0.0, -0.3, 0.3)
LOADS = (0.0, 50.0)
OUTCOMES = ("stabilised", "calmer", "unchanged", "worse", "diverged")


@dataclass(frozen=True)
class GainCase:
    """One case of claim 5: the gain, its factor (and how it was chosen, "1.3 × margin" or
    "× 5"), the load (kg) and the path; the last wave's RMS error of the gain's axis
    (turntable, rad, or arm, m) under the profile's PD, fixed gains and adaptive (NaN when
    the run diverged); how long the fixed run's amplifiers saturated (s); the outcome
    (`OUTCOMES`) and, for a diverged one, why."""

    gain: str
    factor: float
    chosen: str
    load: float
    path: str
    nominal: float
    fixed: float
    adaptive: float
    saturated: float
    outcome: str
    reason: str = ""


def gain_axis(gain: str) -> int:
    """The control DOF whose error a gain's case is judged on: the arm's (2) for the arm's
    gains, the turntable's (1) for the rotation's."""
    return 2 if gain.endswith("_arm") else 1


def with_gain(schedule: Schedule, gain: str, factor: float) -> Schedule:
    """The schedule with one feedback gain × factor."""
    theta = schedule.parameters.copy()
    theta[FEEDBACK_GAINS][GAIN_NAMES.index(gain)] *= factor
    return dataclasses.replace(schedule, parameters=theta)


def largest_margins(profile: Profile, load: float, path: Trajectory) -> np.ndarray:
    """(6,) each gain's largest upper margin over `POSITIONS` arm positions of the path's
    range at `load` (kg), at the profile's computation delay (inf: none)."""
    x = path.q[:, 1]
    found = [analyse(profile, float(xi), load).margins
             for xi in np.linspace(x.min(), x.max(), POSITIONS)]  # fmt: skip
    return np.array([max(m[i].upper or np.inf for m in found) for i in range(len(GAIN_NAMES))])


def last_wave(result: RunResult, path: Trajectory, axis: int) -> float:
    """The RMS error of the run's last wave on `axis` (NaN for a diverged run)."""
    if result.divergence is not None:
        return float("nan")
    return float(span_rms(result.t, result.e, path.waves)[-1, axis])


def outcome_of(nominal: float, fixed: float, adaptive: RunResult, adaptive_wave: float) -> str:
    """The outcome of one case (module docstring)."""
    if adaptive.divergence is not None:
        return "diverged"
    if adaptive_wave <= BACK_TO_NORMAL * nominal:
        return "stabilised"
    if adaptive_wave * CALMER <= fixed:
        return "calmer"
    if adaptive_wave >= CALMER * fixed:
        return "worse"
    return "unchanged"


def gain_case(
    profile: Profile,
    schedule: Schedule,
    path: tuple[str, Trajectory],
    gain: str,
    chosen: tuple[str, float],
    load: float,
    nominal: float,
) -> GainCase:
    """One case: `schedule` with `gain` × the factor, fixed and adaptive, at `load`."""
    name, trajectory = path
    label, factor = chosen
    wrong = with_gain(schedule, gain, factor)
    axis = gain_axis(gain)
    fixed_run = replay(profile, wrong, ReplaySettings(load=load))
    adaptive_run = replay(profile, wrong, ReplaySettings(load=load, adaptive=True))
    fixed = last_wave(fixed_run, trajectory, axis)
    adaptive = last_wave(adaptive_run, trajectory, axis)
    ts = profile.controller.sample_time
    return GainCase(
        gain=gain,
        factor=factor,
        chosen=label,
        load=load,
        path=name,
        nominal=nominal,
        fixed=fixed,
        adaptive=adaptive,
        saturated=float(fixed_run.saturated.any(axis=1).sum()) * ts,
        outcome=outcome_of(nominal, fixed, adaptive_run, adaptive),
        reason="" if adaptive_run.divergence is None else adaptive_run.divergence.reason,
    )


def gain_cases(
    profile: Profile, schedules: Mapping[str, Schedule], paths: Mapping[str, Trajectory]
) -> tuple[GainCase, ...]:
    """Claim 5's table: every gain, both ways past its margin, both loads, both paths."""
    cases = []
    for load in LOADS:
        for key, schedule in schedules.items():
            margins = largest_margins(profile, load, paths[key])
            reference = replay(profile, schedule, ReplaySettings(load=load))
            for i, gain in enumerate(GAIN_NAMES):
                nominal = last_wave(reference, paths[key], gain_axis(gain))
                for chosen in ((f"{PAST_MARGIN:g} × margin", PAST_MARGIN * margins[i]),
                               (f"× {FACTOR:g}", FACTOR)):  # fmt: skip
                    cases.append(
                        gain_case(profile, schedule, (key, paths[key]), gain, chosen, load, nominal)
                    )
    return tuple(cases)


@dataclass(frozen=True)
class SafetyCase:
    """One case of the safety rule: the gain and its factor, the load (kg), the model
    error, the path; whether the adaptive run diverged and why."""

    gain: str
    factor: float
    load: float
    model_error: float
    path: str
    diverged: bool
    reason: str = ""


def safety_cases(
    profile: Profile, schedules: Mapping[tuple[str, float], Schedule]
) -> tuple[SafetyCase, ...]:
    """The safety rule's cases: `schedules` by (path, model error); every gain × each of
    `SAFE_FACTORS`, at each of `LOADS`, adaptive."""
    cases = []
    for (key, error), schedule in schedules.items():
        for gain in GAIN_NAMES:
            for factor in SAFE_FACTORS:
                for load in LOADS:
                    run = replay(profile, with_gain(schedule, gain, factor),
                                 ReplaySettings(load=load, adaptive=True))  # fmt: skip
                    reason = "" if run.divergence is None else run.divergence.reason
                    cases.append(SafetyCase(gain, factor, load, error, key,
                                            run.divergence is not None, reason))  # fmt: skip
    return tuple(cases)


def outcome_counts(cases: Sequence[GainCase]) -> dict[str, int]:
    """How many cases had each outcome."""
    return {outcome: sum(c.outcome == outcome for c in cases) for outcome in OUTCOMES}
