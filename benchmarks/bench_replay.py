"""Replay speed and accuracy: the exponential integrator against the solve_ivp reference.

For the paper's four-wave path (23.8 s, 3400 samples) on each plant, in one run:
the wall time of the replay engine (controller included), the same replay with the plant
integrated by solve_ivp DOP853 (rtol = atol = 1e-10) restarted at every sample, their
ratio, the real-time factor, and how far the two runs' tracking errors differ (true
states, ideal sensors, so that an encoder count flipping does not count as an error).
Then `rtcli replay` end to end (start-up, simulation, writing), median of several runs.

    python benchmarks/bench_replay.py [--samples N] [--repeats R]

--samples shortens the path for a quick look (the reference takes ~25 ms a sample).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rtcli.cli.pipeline import feedforward_control, schedule_of
from rtcli.core.replay import ReplaySettings, replay
from rtcli.core.skew_sine import sample
from rtcli.core.statistics import rms
from rtcli.io.profile_yaml import load_profile, shipped_file
from rtcli.io.trajectory_spec import load_skew_sine


def timed(run: object, repeats: int) -> tuple[float, object]:
    """Median wall time of `run()` over `repeats`, and its last result."""
    times = []
    result = None
    for _ in range(repeats):
        start = time.perf_counter()
        result = run()  # type: ignore[operator]
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=0, help="shorten the path (0: whole)")
    parser.add_argument("--repeats", type=int, default=5, help="runs of the engine per figure")
    args = parser.parse_args()

    loaded = load_profile()
    profile = loaded.profile
    path = sample(load_skew_sine(shipped_file("trajectories", "four-waves.yaml"), profile).path)
    schedule = schedule_of(feedforward_control(path, loaded, 0.0, 0.0))
    if args.samples:
        schedule = schedule.head(args.samples)
    duration = float(schedule.t[-1])
    print(f"four-wave path: {schedule.t.shape[0]} samples, {duration:.2f} s simulated")
    print(
        f"{'plant':<11} {'engine (s)':>10} {'× real time':>12} {'reference (s)':>14} "
        f"{'ratio':>7} {'|Δe| / e, turntable':>20} {'arm':>9}"
    )
    for plant in ("simulation", "extended"):
        settings = ReplaySettings(plant=plant, ideal_sensors=True)
        engine_time, fast = timed(lambda s=settings: replay(profile, schedule, s), args.repeats)
        reference_settings = dataclasses.replace(settings, reference_integrator=True)
        reference_time, slow = timed(lambda s=reference_settings: replay(profile, schedule, s), 1)
        e_fast = schedule.q_d - fast.q_true  # type: ignore[attr-defined]
        e_slow = schedule.q_d - slow.q_true  # type: ignore[attr-defined]
        relative = rms(e_fast - e_slow) / rms(e_slow)
        print(
            f"{plant:<11} {engine_time:>10.3f} {duration / engine_time:>12.0f} "
            f"{reference_time:>14.1f} {reference_time / engine_time:>7.0f} "
            f"{relative[1]:>20.2%} {relative[2]:>9.2%}"
        )

    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "run.mcap"
        command = [sys.executable, "-m", "rtcli", "replay", "-o", str(out), "--force", "-q"]
        walls = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True)
            walls.append(time.perf_counter() - start)
        print(
            f"rtcli replay end to end (four-wave path, simulation plant): median "
            f"{statistics.median(walls):.2f} s, min {min(walls):.2f} s over {args.repeats} runs"
        )


if __name__ == "__main__":
    main()
