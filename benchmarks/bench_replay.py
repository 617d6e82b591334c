"""Replay speed and accuracy, measured side by side in one run.

For the paper's four-wave path (23.8 s, 3401 samples) on each plant:

* the engine: `replay()` with the plant and its step tables cached (what a sweep pays
  per run), fixed gains and adaptive, median and minimum of several runs, and the
  real-time factor;
* the honest baseline: the plant integrated by solve_ivp restarted at every sample. The
  tight reference (DOP853, rtol = atol = 1e-10) fixes the accuracy; every cheaper setting
  is tried on the first `--reference-samples` samples, and the cheapest whose tracking
  error is within 1 % of the tight one's (true states, ideal sensors) is the baseline:
  its cost per sample × the path's samples against the engine's time. The exponential
  integrator's own deviation from the tight reference is printed too;
* `rtcli replay` end to end (a fresh process: start-up, feedforward, simulation,
  writing), median of several runs.

    python benchmarks/bench_replay.py [--repeats R] [--reference-samples N]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import rtcli
from rtcli.core.control.replay import ReplaySettings, replay
from rtcli.core.control.run_result import RunResult
from rtcli.core.control.schedule import Schedule
from rtcli.core.mechanics.plant import SolveIvp
from rtcli.core.study.statistics import rms

CANDIDATES = (
    SolveIvp("RK23", 1e-2),
    SolveIvp("RK23", 1e-3),
    SolveIvp("RK45", 1e-2),
    SolveIvp("RK45", 1e-3),
    SolveIvp("RK45", 1e-4),
    SolveIvp("DOP853", 1e-3),
    SolveIvp("DOP853", 1e-5),
)
"""solve_ivp settings tried as the baseline, cheapest first within each method."""


def timed(run: Callable[[], RunResult], repeats: int) -> tuple[float, float, RunResult]:
    """Median and minimum wall time of `run()` over `repeats` (after one warm-up), and its
    last result."""
    result = run()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times), result


def baseline(profile, schedule: Schedule, plant: str, samples: int):  # type: ignore[no-untyped-def]
    """(setting, seconds per sample, its deviation from the tight reference, the
    exponential integrator's deviation) on the first `samples` samples."""
    head = schedule.head(samples)
    ideal = ReplaySettings(plant=plant, ideal_sensors=True)

    def error(result: RunResult) -> np.ndarray:
        return np.asarray(head.q_d - result.q_true)

    tight = error(
        replay(profile, head, dataclasses.replace(ideal, reference_integrator=SolveIvp()))
    )
    scale = rms(tight)[1:]
    engine = float(np.max(rms(error(replay(profile, head, ideal)) - tight)[1:] / scale))
    best = None
    for setting in CANDIDATES:
        settings = dataclasses.replace(ideal, reference_integrator=setting)
        start = time.perf_counter()
        result = replay(profile, head, settings)
        cost = (time.perf_counter() - start) / samples
        if result.divergence is not None:
            continue
        deviation = float(np.max(rms(error(result) - tight)[1:] / scale))
        if deviation <= 0.01 and (best is None or cost < best[1]):
            best = (setting, cost, deviation)
    return best, engine


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="runs of the engine per figure")
    parser.add_argument(
        "--reference-samples", type=int, default=600, help="samples the solve_ivp runs take"
    )
    args = parser.parse_args()

    voltages = rtcli.feedforward(rtcli.skew_sine("four-waves.yaml"))
    profile, schedule = voltages.profile.profile, voltages.schedule()
    n, duration = schedule.t.shape[0], float(schedule.t[-1])
    print(f"four-wave path: {n} samples, {duration:.2f} s simulated; engine with tables cached")
    print(f"{'plant':<11} {'mode':<9} {'median (ms)':>11} {'min (ms)':>9} {'× real time':>12}")
    engine_times = {}
    for plant in ("simulation", "extended"):
        for mode, adaptive in (("fixed", False), ("adaptive", True)):
            settings = ReplaySettings(plant=plant, load=50.0, adaptive=adaptive)
            median, fastest, _ = timed(
                lambda s=settings: replay(profile, schedule, s), args.repeats
            )
            engine_times[(plant, mode)] = median
            print(
                f"{plant:<11} {mode:<9} {median * 1e3:>11.2f} {fastest * 1e3:>9.2f} "
                f"{duration / median:>12.0f}"
            )
    print()
    print(
        f"solve_ivp restarted every sample, first {args.reference_samples} samples, ideal "
        "sensors: the cheapest setting within 1 % of DOP853 at 1e-10"
    )
    for plant in ("simulation", "extended"):
        best, engine = baseline(profile, schedule, plant, args.reference_samples)
        if best is None:
            print(f"{plant:<11} no candidate within 1 %; exponential integrator {engine:.2%}")
            continue
        setting, cost, deviation = best
        ratio = cost * n / engine_times[(plant, "fixed")]
        print(
            f"{plant:<11} {setting.method} rtol {setting.rtol:g}: {cost * 1e3:.2f} ms a sample "
            f"({deviation:.2%} off), {cost * n:.1f} s for the path, {ratio:.0f}× the engine "
            f"(fixed gains); the exponential integrator is {engine:.2%} off"
        )
    print()
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "run.mcap"
        command = [sys.executable, "-m", "rtcli", "replay", "-o", str(out), "--force", "-q"]
        # as after `pip install`: the bytecode compiled (PYTHONDONTWRITEBYTECODE would
        # otherwise leave every import compiling its source), the C loop built
        package = Path(rtcli.__file__).parent
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(package)], check=True)
        subprocess.run(command, check=True, capture_output=True)
        walls = []
        for _ in range(max(3, args.repeats // 3)):
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True)
            walls.append(time.perf_counter() - start)
        print(
            f"rtcli replay end to end (four-wave path, simulation plant): median "
            f"{statistics.median(walls):.2f} s, min {min(walls):.2f} s over {len(walls)} runs"
        )


if __name__ == "__main__":
    main()
