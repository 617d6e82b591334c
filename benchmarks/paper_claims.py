"""The paper's §4 results, each side by side with what rtcli measures.

The four-wave path of the robot experiments (trajectories/four-waves.yaml) on the default
profile; RMS tracking errors of the turntable (rad) and the arm (m) over the whole run.

    python benchmarks/paper_claims.py
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from rtcli.cli.pipeline import feedforward_control, schedule_of
from rtcli.core.closed_loop import RunResult, Schedule
from rtcli.core.replay import ReplaySettings, replay
from rtcli.core.seraji import FEEDBACK_GAINS, PARAMETER_NAMES
from rtcli.core.skew_sine import sample
from rtcli.core.statistics import rms
from rtcli.io.profile_yaml import load_profile, shipped_file
from rtcli.io.trajectory_spec import load_skew_sine

LOADED = load_profile()
PROFILE = LOADED.profile
PATH = sample(load_skew_sine(shipped_file("trajectories", "four-waves.yaml"), PROFILE).path)


def schedule(model_error: float = 0.0) -> Schedule:
    """Stored voltages of the four-wave path for a model `model_error` off."""
    return schedule_of(feedforward_control(PATH, LOADED, model_error, 0.0))


def run(s: Schedule, **settings: object) -> RunResult:
    """One replay."""
    return replay(PROFILE, s, ReplaySettings(**settings))  # type: ignore[arg-type]


def tt_arm(result: RunResult) -> tuple[float, float]:
    """RMS error of the turntable (rad) and the arm (m)."""
    e = rms(result.e)
    return float(e[1]), float(e[2])


def waves(result: RunResult) -> list[tuple[float, float]]:
    """RMS (turntable, arm) of each wave."""
    out = []
    for start, end in PATH.waves:
        inside = (result.t >= start) & (result.t <= end)
        e = rms(result.e[inside])
        out.append((float(e[1]), float(e[2])))
    return out


def row(claim: str, paper: str, measured: str, holds: bool | None) -> None:
    """One line of the table."""
    mark = "" if holds is None else ("yes" if holds else "NO")
    print(f"{claim:<44} | {paper:<30} | {measured:<58} | {mark}")


def main() -> None:
    """Print the table."""
    start = time.perf_counter()
    nominal = schedule()
    low = schedule(-0.3)
    print(f"{'claim':<44} | {'paper':<30} | {'measured (turntable rad, arm m)':<58} | holds")
    print("-" * 145)

    fixed0, adapt0 = tt_arm(run(nominal)), tt_arm(run(nominal, adaptive=True))
    r0 = (fixed0[0] / adapt0[0], fixed0[1] / adapt0[1])
    row(
        "1. 0 kg: adaptive beats non-adaptive (Fig. 9)",
        "adaptive performs better",
        f"{fixed0[0]:.2e}/{fixed0[1]:.2e} → {adapt0[0]:.2e}/{adapt0[1]:.2e} "
        f"({r0[0]:.1f}×, {r0[1]:.1f}×)",
        r0[0] > 1.0 and r0[1] > 1.0,
    )

    fixed50, adapt50 = (
        tt_arm(run(nominal, load=50.0)),
        tt_arm(run(nominal, load=50.0, adaptive=True)),
    )
    r50 = (fixed50[0] / adapt50[0], fixed50[1] / adapt50[1])
    row(
        "2. 50 kg: adaptive / non-adaptive (Figs 8, 10)",
        "2× turntable, 6× arm",
        f"{fixed50[0]:.2e}/{fixed50[1]:.2e} → {adapt50[0]:.2e}/{adapt50[1]:.2e} "
        f"({r50[0]:.1f}×, {r50[1]:.1f}×)",
        r50[0] >= 2.0 and r50[1] >= 6.0,
    )

    fixed_rt = run(low, load=20.0, plant="extended")
    adapt_rt = run(low, load=20.0, plant="extended", adaptive=True)
    per_wave = waves(adapt_rt)
    fixed_waves = waves(fixed_rt)
    row(
        "3. model -30 %, 20 kg, extended (Fig. 11)",
        "error falls quickly",
        "non-adaptive per wave "
        + " ".join(f"{w[0]:.1e}/{w[1]:.1e}" for w in fixed_waves[:2])
        + " …",
        None,
    )
    row(
        "",
        "",
        "adaptive per wave " + " ".join(f"{w[0]:.1e}/{w[1]:.1e}" for w in per_wave),
        per_wave[-1][0] < per_wave[0][0] and per_wave[-1][1] < per_wave[0][1],
    )

    for label, settings, paper in (
        ("4a. parameters updated every 20 samples", {"update_every": 20}, "hardly noticed"),
        ("4b. adaptation 20× slower", {"adaptation_scale": 0.05}, "nearly no difference"),
    ):
        for case, s, load, plant in (
            ("50 kg", nominal, 50.0, "simulation"),
            ("Fig. 11 case", low, 20.0, "extended"),
        ):
            base = tt_arm(run(s, load=load, plant=plant, adaptive=True))
            other = tt_arm(run(s, load=load, plant=plant, adaptive=True, **settings))
            change = (other[0] / base[0] - 1.0, other[1] / base[1] - 1.0)
            row(
                f"{label} ({case})",
                f"{paper} (criterion: < 20 % change)",
                f"{base[0]:.2e}/{base[1]:.2e} → {other[0]:.2e}/{other[1]:.2e} "
                f"({change[0]:+.0%}, {change[1]:+.0%})",
                abs(change[0]) < 0.2 and abs(change[1]) < 0.2,
            )

    theta = nominal.parameters.copy()
    theta[PARAMETER_NAMES.index("kp_turntable")] = 4000.0  # 2.1-2.4× its critical gain
    unstable = dataclasses.replace(nominal, parameters=theta)
    fixed_u, adapt_u = run(unstable), run(unstable, adaptive=True)
    quarter = fixed_u.samples // 4
    last_fixed = float(rms(fixed_u.e[-quarter:])[1])
    last_adapt = float(rms(adapt_u.e[-quarter:])[1])
    lowest_gain = float(adapt_u.parameter_history[:, FEEDBACK_GAINS].min())
    kp_index = PARAMETER_NAMES.index("kp_rotation_motor")
    kp_motor, kp_start = adapt_u.final_parameters[kp_index], nominal.parameters[kp_index]
    row(
        "5. unstable gains stabilised (kp_turntable",
        "adaptation stabilises;",
        f"last wave, turntable {last_fixed:.2e} → {last_adapt:.2e}; "
        f"kp_rotation_motor {kp_start:g} → {kp_motor:.0f}",
        last_adapt < last_fixed / 10.0,
    )
    row(
        "   = 4000 V/rad: 18 Hz mode unstable) (§4.2)",
        "gains never negative",
        f"lowest feedback gain during the run {lowest_gain:g}",
        lowest_gain >= 0.0,
    )

    s = low
    errors = []
    for _ in range(5):
        result = run(s, load=50.0, adaptive=True)
        errors.append(tt_arm(result))
        s = dataclasses.replace(
            s, u_stored=result.stored_voltage, parameters=result.final_parameters
        )
    e = np.array(errors)
    row(
        "6. successive replays, 50 kg, model -30 %",
        "each better, near the encoders",
        " ".join(f"{a:.1e}/{b:.1e}" for a, b in errors),
        bool(e[1, 0] < e[0, 0] and np.all(np.diff(e[:, 1]) < 0.0)),
    )
    row(
        "   aim: turntable ≤ 1e-4 rad, arm ≤ 2e-5 m",
        "",
        f"after five replays {e[-1, 0]:.1e} rad, {e[-1, 1]:.1e} m",
        bool(e[-1, 0] <= 1e-4 and e[-1, 1] <= 2e-5),
    )
    print(f"({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
