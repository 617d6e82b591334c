"""The paper's §4 results, measured: every claim on the paths it speaks of, first run and
settled, against the profile's PD (its fixed-gain baseline, tuned to the criterion
written in the profile; nothing here is tuned on these cases).

Paths: the Fig. 6 path (one skew-sine wave, the simulations of §4.1) and the four-wave
path (§4.3, Fig. 11). "First run" is one adaptive replay from the model's parameters;
"settled" the fixed point of successive replays, each from the voltages and parameters
the last one ended with: replayed until the RMS error of both axes changes by less than
`SETTLE_TOLERANCE` between two replays (at most `SETTLE_CAP` replays). The law's fixed
point does not depend on its speed, so a slower law settles to the same errors, later:
how many replays it took is part of each figure.

The robot is the profile's as built: the boards' one-sample computation delay, the PD
tuned for it. RMS errors are over the whole run, of the turntable (rad) and the arm (m),
and the claims are judged on the true error q_d − q, which a simulation knows: what the
encoders show adds their quantization, a floor no controller passes (the arm's ≈ 2.5e-6 m
RMS on these paths, `statistics.encoder_floor`), printed beside the claims near it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from rtcli.core.control.computed_torque import computed_torque
from rtcli.core.control.model_error import ModelError
from rtcli.core.control.parameters import GAIN_NAMES, PAYLOAD
from rtcli.core.control.replay import ReplaySettings, initial_parameters, replay, sensors_of
from rtcli.core.control.run_result import RunResult
from rtcli.core.control.schedule import Schedule
from rtcli.core.paths.trajectory import Trajectory
from rtcli.core.profile import Profile
from rtcli.core.study.gain_robustness import (
    FACTOR,
    SAFE_MODEL_ERRORS,
    GainCase,
    gain_cases,
    outcome_counts,
    safety_cases,
)
from rtcli.core.study.statistics import encoder_floor, rms, span_rms

FIG6, FOUR_WAVES = "fig6", "four_waves"
PATH_NAMES = {FIG6: "Fig. 6 path", FOUR_WAVES: "four-wave path"}
SETTLE_TOLERANCE = 0.005
SETTLE_CAP = 100
SCALES = (1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 50.0)
"""Adaptation scales tried for the stability margin."""
STABLE_GROWTH = 3.0
"""A run counts as stable when it does not diverge and its RMS errors stay within this
factor of the scale-1 run's."""

Progress = Callable[[str], None]


@dataclass(frozen=True)
class ClaimResult:
    """One claim measured: its number in the paper's §4 order (7: the issue's "learning to
    the sensors' floor", 8: the payload identified, 9: the law's stability margin), a key
    unique in the study, a title, the paper's words, the figures as text and by name
    (rad, m, ratios), and whether it holds."""

    number: int
    key: str
    title: str
    paper: str
    measured: str
    holds: bool
    figures: Mapping[str, float]


@dataclass(frozen=True)
class Settled:
    """Successive replays from one table: the first and the last, their count, and the
    RMS errors [turntable, arm] of each (replays, 2)."""

    first: RunResult
    last: RunResult
    replays: int
    errors: np.ndarray


PAPER = {
    1: "The adaptive controller performs better than the non-adaptive controller (§4.1, "
    "Fig. 9, 0 kg).",
    2: "The position-errors are reduced by a factor 2 for rotation and by a factor 6 for "
    "translation compared with the non-adaptive controller (§4.1, Figs. 8 and 10, 50 kg).",
    3: "If the controlmodel is chosen such that the parameter values are 30% lower than the "
    "real RT-configuration, then the adaptation mechanism updates the controlparameters "
    "such that the controlperformance rather quickly becomes better (§4.3, Fig. 11).",
    4: "In the case that the control parameters are updated only every 20 samples a "
    "difference in the realised errors could hardly be noticed (§4.2). If this speed is "
    "reduced by a factor twenty, there is nearly no difference in the position error (§4.3).",
    5: "The adaptation mechanism is able to stabilize an initial unstable controller (§4.2).",
    6: "The desired trajectory is again performed eventually with varying parameters, in "
    "which the already known motor control signals are updated by the adaptive control "
    "algorithm (§1).",
    7: "(not the paper's) With the model 30 % off and 50 kg, within five successive replays: "
    "turntable ≤ 2e-5 rad RMS and arm ≤ 3e-6 m RMS.",
    8: "(not the paper's) After five replays at 50 kg the identified payload is within 5 % "
    "of 50 kg.",
    9: "(not the paper's) The adaptation stays stable up to at least 5 × its speed, updated "
    "every sample or every 20, at 0 and 50 kg.",
    10: "(not the paper's) The default structure, payload, is chosen by measurement: settled "
    "at 50 kg it is better than the paper's on both axes.",
    11: "(not the paper's) The adaptation never makes a loop diverge that is stable without "
    "it: every gain × 2 and ÷ 2, at 0 and 50 kg, both paths, the model exact and 30 % off.",
}


def schedule_of(
    profile: Profile, path: Trajectory, model_error: float = 0.0, model_load: float = 0.0
) -> Schedule:
    """The stored table of a path: the control model's computed torque and θ0."""
    error = ModelError.uniform(model_error)
    ff = computed_torque(profile, path, model_load, error)
    theta = initial_parameters(profile, ff)
    return Schedule(ff.t, ff.q_d, ff.dq_d, ff.ddq_d, ff.voltage, theta, error)


def errors_of(result: RunResult) -> np.ndarray:
    """RMS true error [turntable (rad), arm (m)] of a run: what the claims are judged on."""
    return np.asarray(rms(result.e_true)[1:], dtype=np.float64)


def measured_errors_of(result: RunResult) -> np.ndarray:
    """RMS error [turntable (rad), arm (m)] of a run as its encoders show it."""
    return np.asarray(rms(result.e)[1:], dtype=np.float64)


def floor_of(profile: Profile, schedule: Schedule) -> np.ndarray:
    """The encoders' floor [turntable (rad), arm (m)] along a schedule's path."""
    return np.asarray(encoder_floor(schedule.q_d, sensors_of(profile).resolution)[1:])


def settle(
    profile: Profile, schedule: Schedule, settings: ReplaySettings, at_least: int = 3
) -> Settled:
    """Replay in succession until settled (see the module's docstring); a diverged
    replay ends the series."""
    results: list[RunResult] = []
    errors: list[np.ndarray] = []
    while len(results) < SETTLE_CAP:
        result = replay(profile, schedule, settings)
        results.append(result)
        errors.append(errors_of(result))
        if result.divergence is not None:
            break
        if len(results) >= at_least and np.all(
            np.abs(errors[-1] / errors[-2] - 1.0) < SETTLE_TOLERANCE
        ):
            break
        schedule = result.next_schedule
    return Settled(results[0], results[-1], len(results), np.array(errors))


def successive(
    profile: Profile, schedule: Schedule, settings: ReplaySettings, count: int
) -> list[RunResult]:
    """`count` successive replays (fewer if one diverges)."""
    out = []
    for _ in range(count):
        result = replay(profile, schedule, settings)
        out.append(result)
        if result.divergence is not None:
            break
        schedule = result.next_schedule
    return out


def _pair(values: np.ndarray) -> str:
    return f"{values[0]:.2e} rad / {values[1]:.2e} m"


@dataclass(frozen=True)
class PaperStudy:
    """Every claim measured, and claim 5's cases one by one (`gain_robustness`)."""

    claims: tuple[ClaimResult, ...]
    gain_cases: tuple[GainCase, ...]


def run_study(
    profile: Profile,
    paths: Mapping[str, Trajectory],
    progress: Progress | None = None,
) -> PaperStudy:
    """Measure every claim; `paths` maps `FIG6` and `FOUR_WAVES` to their trajectories."""

    def say(what: str) -> None:
        if progress is not None:
            progress(what)

    nominal = {key: schedule_of(profile, path) for key, path in paths.items()}
    claims: list[ClaimResult] = []
    for key, name in PATH_NAMES.items():
        say(f"claims 1, 2, 4: {name}")
        claims += claims_1_2_4(profile, key, nominal[key])
    say("claim 3: model −30 %, 20 kg, extended plant")
    claims.append(claim_3(profile, paths[FOUR_WAVES]))
    say("claim 5: each feedback gain beyond its margin")
    cases = gain_cases(profile, nominal, paths)
    claims += claim_5(cases)
    for key, name in PATH_NAMES.items():
        say(f"claims 6, 7, 8: {name}")
        claims += claims_6_7_8(profile, key, paths[key], nominal[key])
    say("claim 9: the stability margin of the law")
    claims.append(claim_9(profile, nominal[FOUR_WAVES]))
    for key, name in PATH_NAMES.items():
        say(f"claim 10: the two structures, {name}")
        claims.append(claim_10(profile, key, nominal[key]))
    say("claim 11: adaptation never destabilises a stable loop")
    claims.append(claim_11(profile, paths))
    return PaperStudy(tuple(claims), cases)


def claims_1_2_4(profile: Profile, key: str, schedule: Schedule) -> list[ClaimResult]:
    """Claims 1 (0 kg) and 2 (50 kg), first run and settled, and claim 4 at 50 kg."""
    name = PATH_NAMES[key]
    adaptive = ReplaySettings(adaptive=True)
    floor = floor_of(profile, schedule)
    claims = []
    base = None
    for number, load in ((1, 0.0), (2, 50.0)):
        fixed_run = replay(profile, schedule, ReplaySettings(load=load))
        fixed = errors_of(fixed_run)
        series = settle(profile, schedule, dataclasses.replace(adaptive, load=load))
        for stage, run, replays in (
            ("first run", series.first, 1),
            ("settled", series.last, series.replays),
        ):
            claims.append(_claim_1_or_2(number, key, name, load, stage, fixed, run, replays,
                                        floor))  # fmt: skip
        base = series
    assert base is not None
    for label, change in (
        ("updated every 20 samples", {"update_every": 20}),
        ("adaptation 20× slower", {"adaptation_scale": 0.05}),
    ):
        other = settle(profile, schedule, dataclasses.replace(adaptive, load=50.0, **change))
        claims.append(_claim_4(key, name, label, "update_every" in change, other, base))
    return claims


def _claim_1_or_2(
    number: int,
    key: str,
    name: str,
    load: float,
    stage: str,
    fixed: np.ndarray,
    run: RunResult,
    replays: int,
    floor: np.ndarray,
) -> ClaimResult:
    got = errors_of(run)
    factor = fixed / got
    need = np.array([1.0, 1.0]) if number == 1 else np.array([2.0, 6.0])
    shown = measured_errors_of(run)
    return ClaimResult(
        number,
        f"{number}.{key}.{stage.split(maxsplit=1)[0]}",
        f"{load:g} kg, {name}, {stage}" + (f" ({replays} replays)" if replays > 1 else ""),
        PAPER[number],
        f"fixed {_pair(fixed)} → adaptive {_pair(got)}: {factor[0]:.1f}× / {factor[1]:.1f}× "
        f"better (the encoders show {_pair(shown)}; their floor {_pair(floor)})",
        bool(np.all(factor > need) if number == 1 else np.all(factor >= need)),
        {
            "fixed_turntable": float(fixed[0]),
            "fixed_arm": float(fixed[1]),
            "adaptive_turntable": float(got[0]),
            "adaptive_arm": float(got[1]),
            "factor_turntable": float(factor[0]),
            "factor_arm": float(factor[1]),
            "measured_arm": float(shown[1]),
            "floor_arm": float(floor[1]),
            "replays": float(replays),
        },
    )


def _claim_4(
    key: str, name: str, label: str, every_20: bool, other: Settled, base: Settled
) -> ClaimResult:
    first = errors_of(other.first) / errors_of(base.first) - 1.0
    settled = errors_of(other.last) / errors_of(base.last) - 1.0
    return ClaimResult(
        4,
        f"4.{key}.{'n20' if every_20 else 'slow'}",
        f"50 kg, {name}, {label}",
        PAPER[4],
        f"settled change {settled[0]:+.0%} / {settled[1]:+.0%} (after {other.replays} "
        f"replays, the default after {base.replays}); first run {first[0]:+.0%} / "
        f"{first[1]:+.0%}",
        bool(np.all(np.abs(settled) <= 0.20)),
        {
            "settled_change_turntable": float(settled[0]),
            "settled_change_arm": float(settled[1]),
            "first_change_turntable": float(first[0]),
            "first_change_arm": float(first[1]),
            "replays": float(other.replays),
        },
    )


def claim_3(profile: Profile, four: Trajectory) -> ClaimResult:
    """The model 30 % low, 20 kg, on the extended plant: better within the path."""
    low = schedule_of(profile, four, model_error=-0.3)
    plant = ReplaySettings(load=20.0, plant="extended")
    fixed_waves = _waves(replay(profile, low, plant), four)
    adaptive_waves = _waves(replay(profile, low, dataclasses.replace(plant, adaptive=True)), four)
    drop = adaptive_waves[0] / adaptive_waves[-1]
    return ClaimResult(
        3,
        "3.four_waves",
        "model 30 % low, 20 kg, extended plant, four-wave path: RMS per wave",
        PAPER[3],
        "fixed "
        + ", ".join(_pair(w) for w in fixed_waves)
        + "; adaptive "
        + ", ".join(_pair(w) for w in adaptive_waves)
        + f" ({drop[0]:.0f}× / {drop[1]:.0f}× from the first wave to the last)",
        bool(np.all(drop >= 5.0) and np.all(adaptive_waves[-1] < fixed_waves[-1] / 5.0)),
        {
            "first_wave_turntable": float(adaptive_waves[0, 0]),
            "first_wave_arm": float(adaptive_waves[0, 1]),
            "last_wave_turntable": float(adaptive_waves[-1, 0]),
            "last_wave_arm": float(adaptive_waves[-1, 1]),
            "fixed_last_wave_turntable": float(fixed_waves[-1, 0]),
            "fixed_last_wave_arm": float(fixed_waves[-1, 1]),
        },
    )


def claim_5(cases: tuple[GainCase, ...]) -> list[ClaimResult]:
    """One claim per feedback gain of claim 5's cases (`gain_robustness.gain_cases`): it
    holds where the adaptation leaves every 1.3 × margin case stabilised or calmer, none
    worse or diverged."""
    claims = []
    for gain in GAIN_NAMES:
        mine = [c for c in cases if c.gain == gain]
        past = [c for c in mine if c.chosen != f"× {FACTOR:g}"]
        counts = outcome_counts(mine)
        cells = "; ".join(
            f"{c.load:g} kg, {PATH_NAMES[c.path]}, {c.chosen} (×{c.factor:.2g}): fixed "
            f"{c.fixed:.1e} ({c.saturated:.1f} s saturated) → {c.outcome}"
            + ("" if math.isnan(c.adaptive) else f" {c.adaptive:.1e}")
            for c in mine
        )
        claims.append(
            ClaimResult(
                5,
                f"5.{gain}",
                f"{gain} beyond its margin: last wave's RMS, fixed → adaptive",
                PAPER[5],
                cells,
                all(c.outcome in ("stabilised", "calmer") for c in past),
                {
                    f"{c.load:g}kg.{c.path}.{c.chosen}.{field}": float(getattr(c, field))
                    for c in mine
                    for field in ("fixed", "adaptive", "saturated", "factor")
                }
                | {outcome: float(n) for outcome, n in counts.items()},
            )
        )
    return claims


def claims_6_7_8(
    profile: Profile, key: str, path: Trajectory, nominal: Schedule
) -> list[ClaimResult]:
    """Successive replays with the model 30 % low at 50 kg (6, 7), the payload after
    five replays from the exact model (8)."""
    name = PATH_NAMES[key]
    low = schedule_of(profile, path, model_error=-0.3)
    runs = successive(profile, low, ReplaySettings(load=50.0, adaptive=True), 5)
    errors = np.array([errors_of(r) for r in runs])
    better = bool(np.all(np.diff(errors[:3], axis=0) < 0.0))
    last, floor = errors[-1], floor_of(profile, low)
    shown = measured_errors_of(runs[-1])
    loaded = successive(profile, nominal, ReplaySettings(load=50.0, adaptive=True), 5)
    payload = float(loaded[-1].final_parameters[PAYLOAD])
    return [
        ClaimResult(
            6,
            f"6.{key}",
            f"model 30 % low, 50 kg, {name}: five successive replays",
            PAPER[6],
            ", ".join(_pair(e) for e in errors),
            better and runs[-1].divergence is None,
            {
                f"replay_{i + 1}_{axis}": float(errors[i, j])
                for i in range(errors.shape[0])
                for j, axis in enumerate(("turntable", "arm"))
            },
        ),
        ClaimResult(
            7,
            f"7.{key}",
            f"model 30 % low, 50 kg, {name}: after five replays",
            PAPER[7],
            f"{_pair(last)} (the encoders show {_pair(shown)}; their floor {_pair(floor)})",
            bool(last[0] <= 2e-5 and last[1] <= 3e-6 and len(runs) == 5),
            {
                "turntable": float(last[0]),
                "arm": float(last[1]),
                "measured_arm": float(shown[1]),
                "floor_arm": float(floor[1]),
            },
        ),
        ClaimResult(
            8,
            f"8.{key}",
            f"50 kg, {name}: the payload after five replays",
            PAPER[8],
            f"{payload:.1f} kg ({payload / 50.0 - 1.0:+.1%})",
            abs(payload - 50.0) <= 2.5,
            {"payload": payload},
        ),
    ]


def claim_10(profile: Profile, key: str, schedule: Schedule) -> ClaimResult:
    """The structures payload and paper, settled at 50 kg."""
    settled = {
        structure: errors_of(
            settle(profile, schedule, ReplaySettings(load=50.0, adaptive=True,
                                                     structure=structure)).last
        )
        for structure in ("payload", "paper")
    }  # fmt: skip
    ratio = settled["paper"] / settled["payload"]
    return ClaimResult(
        10,
        f"10.{key}",
        f"50 kg, {PATH_NAMES[key]}, settled: the structures payload and paper",
        PAPER[10],
        f"payload {_pair(settled['payload'])}, paper {_pair(settled['paper'])} "
        f"({ratio[0]:.1f}× / {ratio[1]:.1f}×)",
        bool(np.all(ratio > 1.0)),
        {
            "payload_turntable": float(settled["payload"][0]),
            "payload_arm": float(settled["payload"][1]),
            "paper_turntable": float(settled["paper"][0]),
            "paper_arm": float(settled["paper"][1]),
        },
    )


def claim_11(profile: Profile, paths: Mapping[str, Trajectory]) -> ClaimResult:
    """The safety rule (`gain_robustness.safety_cases`)."""
    schedules = {
        (key, error): schedule_of(profile, path, model_error=error)
        for key, path in paths.items()
        for error in SAFE_MODEL_ERRORS
    }
    cases = safety_cases(profile, schedules)
    diverged = [c for c in cases if c.diverged]
    named = "; ".join(
        f"{c.gain} ×{c.factor:g}, {c.load:g} kg, model {c.model_error:+.0%}, "
        f"{PATH_NAMES[c.path]}: {c.reason}"
        for c in diverged[:6]
    )
    return ClaimResult(
        11,
        "11.safety",
        "every gain × 2 and ÷ 2, 0 and 50 kg, both paths, the model exact and ±30 %",
        PAPER[11],
        f"{len(cases) - len(diverged)} of {len(cases)} adaptive runs stay bounded"
        + (f"; diverged: {named}" if diverged else ""),
        not diverged,
        {"cases": float(len(cases)), "diverged": float(len(diverged))},
    )


def _waves(result: RunResult, path: Trajectory) -> np.ndarray:
    """(W, 2) RMS true error [turntable, arm] of each wave."""
    return np.asarray(span_rms(result.t, result.e_true, path.waves)[:, 1:], dtype=np.float64)


def claim_9(profile: Profile, schedule: Schedule) -> ClaimResult:
    """The largest adaptation scale of `SCALES` up to which every case stays stable."""
    margins: dict[str, float] = {}
    for load in (0.0, 50.0):
        for every in (1, 20):
            settings = ReplaySettings(load=load, adaptive=True, update_every=every)
            base = errors_of(replay(profile, schedule, settings))
            largest = 1.0
            for scale in SCALES[1:]:
                run = replay(
                    profile, schedule, dataclasses.replace(settings, adaptation_scale=scale)
                )
                if run.divergence is not None or np.any(errors_of(run) > STABLE_GROWTH * base):
                    break
                largest = scale
            margins[f"{load:g} kg, N = {every}"] = largest
    worst = min(margins.values())
    return ClaimResult(
        9,
        "9.four_waves",
        "four-wave path: the largest adaptation scale that stays stable",
        PAPER[9],
        ", ".join(f"{case}: ×{value:g}" for case, value in margins.items()),
        worst >= 5.0,
        {case: value for case, value in margins.items()} | {"worst": worst},
    )


def finite(value: float) -> float | None:
    """A figure for JSON: NaN and ±inf become None."""
    return value if math.isfinite(value) else None
