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

RMS errors are over the whole run, from the encoders, of the turntable (rad) and the arm
(m); the arm's include the encoder's quantization (≈ 2.4e-6 m RMS on these paths), a
floor no controller passes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from rtcli.core.control.computed_torque import computed_torque
from rtcli.core.control.model_error import ModelError
from rtcli.core.control.parameters import FEEDBACK_GAINS, GAIN_NAMES, PARAMETER_NAMES, PAYLOAD
from rtcli.core.control.replay import ReplaySettings, initial_parameters, replay
from rtcli.core.control.run_result import RunResult
from rtcli.core.control.schedule import Schedule
from rtcli.core.paths.trajectory import Trajectory
from rtcli.core.profile import Profile
from rtcli.core.study.statistics import rms, span_rms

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
    5: "The adaptation mechanism is able to stabilize an initial unstable controller. Also "
    "the adaptation mechanism restricts the feedback gains to become negative (§4.2).",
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
}


def schedule_of(
    profile: Profile, path: Trajectory, model_error: float = 0.0, model_load: float = 0.0
) -> Schedule:
    error = ModelError.uniform(model_error)
    """The stored table of a path: the control model's computed torque and θ0."""
    ff = computed_torque(profile, path, model_load, error)
    theta = initial_parameters(profile, ff)
    return Schedule(ff.t, ff.q_d, ff.dq_d, ff.ddq_d, ff.voltage, theta, error)


def errors_of(result: RunResult) -> np.ndarray:
    """RMS error [turntable (rad), arm (m)] of a run."""
    return np.asarray(rms(result.e)[1:], dtype=np.float64)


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


def _factor(fixed: np.ndarray, adaptive: np.ndarray) -> np.ndarray:
    return np.asarray(fixed / adaptive)


def run_study(
    profile: Profile,
    paths: Mapping[str, Trajectory],
    progress: Progress | None = None,
) -> tuple[ClaimResult, ...]:
    """Measure every claim; `paths` maps `FIG6` and `FOUR_WAVES` to their trajectories."""

    def say(what: str) -> None:
        if progress is not None:
            progress(what)

    claims: list[ClaimResult] = []
    nominal = {key: schedule_of(profile, path) for key, path in paths.items()}
    adaptive = ReplaySettings(adaptive=True)

    for key, name in PATH_NAMES.items():
        say(f"claims 1, 2, 4: {name}")
        schedule = nominal[key]
        for number, load in ((1, 0.0), (2, 50.0)):
            fixed = errors_of(replay(profile, schedule, ReplaySettings(load=load)))
            series = settle(profile, schedule, dataclasses.replace(adaptive, load=load))
            for stage, run, replays in (
                ("first run", series.first, 1),
                ("settled", series.last, series.replays),
            ):
                got = errors_of(run)
                factor = _factor(fixed, got)
                need = np.array([1.0, 1.0]) if number == 1 else np.array([2.0, 6.0])
                claims.append(
                    ClaimResult(
                        number,
                        f"{number}.{key}.{stage.split()[0]}",
                        f"{load:g} kg, {name}, {stage}"
                        + (f" ({replays} replays)" if replays > 1 else ""),
                        PAPER[number],
                        f"fixed {_pair(fixed)} → adaptive {_pair(got)}: "
                        f"{factor[0]:.1f}× / {factor[1]:.1f}× better",
                        bool(np.all(factor > need) if number == 1 else np.all(factor >= need)),
                        {
                            "fixed_turntable": float(fixed[0]),
                            "fixed_arm": float(fixed[1]),
                            "adaptive_turntable": float(got[0]),
                            "adaptive_arm": float(got[1]),
                            "factor_turntable": float(factor[0]),
                            "factor_arm": float(factor[1]),
                            "replays": float(replays),
                        },
                    )
                )
            if number == 2:
                base = series
        for label, change in (
            ("updated every 20 samples", {"update_every": 20}),
            ("adaptation 20× slower", {"adaptation_scale": 0.05}),
        ):
            other = settle(profile, schedule, dataclasses.replace(adaptive, load=50.0, **change))
            first = errors_of(other.first) / errors_of(base.first) - 1.0
            settled = errors_of(other.last) / errors_of(base.last) - 1.0
            claims.append(
                ClaimResult(
                    4,
                    f"4.{key}.{'n20' if 'update_every' in change else 'slow'}",
                    f"50 kg, {name}, {label}",
                    PAPER[4],
                    f"settled change {settled[0]:+.0%} / {settled[1]:+.0%} (after "
                    f"{other.replays} replays, the default after {base.replays}); first "
                    f"run {first[0]:+.0%} / {first[1]:+.0%}",
                    bool(np.all(np.abs(settled) <= 0.20)),
                    {
                        "settled_change_turntable": float(settled[0]),
                        "settled_change_arm": float(settled[1]),
                        "first_change_turntable": float(first[0]),
                        "first_change_arm": float(first[1]),
                        "replays": float(other.replays),
                    },
                )
            )

    say("claim 3: model −30 %, 20 kg, extended plant")
    four = paths[FOUR_WAVES]
    low = schedule_of(profile, four, model_error=-0.3)
    plant = ReplaySettings(load=20.0, plant="extended")
    fixed_waves = _waves(replay(profile, low, plant), four)
    adaptive_waves = _waves(replay(profile, low, dataclasses.replace(plant, adaptive=True)), four)
    drop = adaptive_waves[0] / adaptive_waves[-1]
    claims.append(
        ClaimResult(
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
    )

    say("claim 5: a feedback gain beyond its margin")
    claims.append(_claim_5(profile, nominal[FOUR_WAVES], four))

    for key, name in PATH_NAMES.items():
        say(f"claims 6, 7, 8: {name}")
        low = schedule_of(profile, paths[key], model_error=-0.3)
        runs = successive(profile, low, ReplaySettings(load=50.0, adaptive=True), 5)
        errors = np.array([errors_of(r) for r in runs])
        better = bool(np.all(np.diff(errors[:3], axis=0) < 0.0))
        claims.append(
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
            )
        )
        last = errors[-1]
        claims.append(
            ClaimResult(
                7,
                f"7.{key}",
                f"model 30 % low, 50 kg, {name}: after five replays",
                PAPER[7],
                f"{_pair(last)} (quantization alone: ≈ 2.4e-6 m on the arm)",
                bool(last[0] <= 2e-5 and last[1] <= 3e-6 and len(runs) == 5),
                {"turntable": float(last[0]), "arm": float(last[1])},
            )
        )
        loaded = successive(profile, nominal[key], ReplaySettings(load=50.0, adaptive=True), 5)
        payload = float(loaded[-1].final_parameters[PAYLOAD])
        claims.append(
            ClaimResult(
                8,
                f"8.{key}",
                f"50 kg, {name}: the payload after five replays",
                PAPER[8],
                f"{payload:.1f} kg ({payload / 50.0 - 1.0:+.1%})",
                abs(payload - 50.0) <= 2.5,
                {"payload": payload},
            )
        )

    say("claim 9: the stability margin of the law")
    claims.append(_claim_9(profile, nominal[FOUR_WAVES]))
    for key, name in PATH_NAMES.items():
        say(f"claim 10: the two structures, {name}")
        settled = {
            structure: errors_of(
                settle(profile, nominal[key], ReplaySettings(load=50.0, adaptive=True,
                                                             structure=structure)).last
            )
            for structure in ("payload", "paper")
        }  # fmt: skip
        ratio = settled["paper"] / settled["payload"]
        claims.append(
            ClaimResult(
                10,
                f"10.{key}",
                f"50 kg, {name}, settled: the structures payload and paper",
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
        )
    return tuple(claims)


def _waves(result: RunResult, path: Trajectory) -> np.ndarray:
    """(W, 2) RMS [turntable, arm] of each wave."""
    return np.asarray(span_rms(result.t, result.e, path.waves)[:, 1:], dtype=np.float64)


def _claim_5(profile: Profile, schedule: Schedule, path: Trajectory) -> ClaimResult:
    """kd_rotation_motor at 5 × the PD's, past its margin: the fixed loop oscillates in
    every wave; does the adaptive one calm down, and does the clamp hold a gain at 0?"""
    gain, factor = "kd_rotation_motor", 5.0
    theta = schedule.parameters.copy()
    theta[PARAMETER_NAMES.index(gain)] *= factor
    unstable = dataclasses.replace(schedule, parameters=theta)
    fixed = _waves(replay(profile, unstable, ReplaySettings()), path)[:, 0]
    run = replay(profile, unstable, ReplaySettings(adaptive=True))
    adaptive = _waves(run, path)[:, 0]
    gains = run.parameter_history[:, FEEDBACK_GAINS]
    held = [GAIN_NAMES[j] for j in range(gains.shape[1]) if _held_at_zero(run, gains[:, j])]
    calmer = bool(np.all(np.diff(adaptive) < 0.0) and adaptive[-1] < fixed[-1] / 3.0)
    return ClaimResult(
        5,
        "5.four_waves",
        f"{gain} × {factor:g} (beyond its margin), 0 kg, four-wave path: turntable RMS per wave",
        PAPER[5],
        "fixed "
        + ", ".join(f"{v:.1e}" for v in fixed)
        + " rad; adaptive "
        + ", ".join(f"{v:.1e}" for v in adaptive)
        + f" rad; held at 0 by the clamp: {', '.join(held) or 'none'}; lowest gain "
        f"{float(gains.min()):g}",
        calmer and bool(held) and float(gains.min()) >= 0.0 and run.divergence is None,
        {
            "fixed_last_wave": float(fixed[-1]),
            "adaptive_first_wave": float(adaptive[0]),
            "adaptive_last_wave": float(adaptive[-1]),
            "gains_held_at_zero": float(len(held)),
        },
    )


def _held_at_zero(run: RunResult, values: np.ndarray, duration: float = 1.0) -> bool:
    """Whether the clamp held a gain at exactly 0 (its law driving it negative) for at
    least `duration` seconds of the run in all."""
    spans = np.diff(np.append(run.update_times, run.t[-1]))
    return bool(np.sum(spans[values == 0.0]) >= duration)


def _claim_9(profile: Profile, schedule: Schedule) -> ClaimResult:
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


def all_hold(claims: tuple[ClaimResult, ...]) -> bool:
    """Whether every claim holds."""
    return all(c.holds for c in claims)


def finite(value: float) -> float | None:
    """A figure for JSON: NaN and ±inf become None."""
    return value if math.isfinite(value) else None
