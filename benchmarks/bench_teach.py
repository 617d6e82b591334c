"""Wall time of a typical teach session (trajectories/operator-four-points.yaml, ≈19 s)
against the session's own duration: the simulation (hand, sensor, admittance, position
loops, plant) and the smoothing into the nominal path, each the best of three runs.

Run: python benchmarks/bench_teach.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from rtcli.core.paths.path_limits import path_limits
from rtcli.core.paths.teach_path import nominal_path
from rtcli.core.teach.hand_guiding import teach
from rtcli.io.operator_script import load_script
from rtcli.io.profile_yaml import load_profile

SCRIPT = Path(__file__).resolve().parents[1] / "trajectories" / "operator-four-points.yaml"


def main() -> None:
    profile = load_profile().profile
    sensor = profile.force_sensor
    script = load_script(SCRIPT, path_limits(profile), sensor).script
    ts = profile.controller.sample_time
    sim, smooth = [], []
    for seed in range(3):
        t0 = time.perf_counter()
        record = teach(profile, script, sensor, np.random.default_rng(seed))
        t1 = time.perf_counter()
        start = int(np.searchsorted(record.t, record.touch - 1e-9))
        nominal_path(record.t, record.q_measured[:, 1:], start, record.motion_end, ts)
        t2 = time.perf_counter()
        sim.append(t1 - t0)
        smooth.append(t2 - t1)
    duration = float(record.t[-1])
    samples = record.t.shape[0]
    best = min(sim)
    print(f"teach session: {duration:.2f} s simulated, {samples} samples of {ts * 1e3:g} ms")
    print(
        f"  simulation:   {best:.3f} s wall  ({duration / best:.1f}x real time, "
        f"{best / samples * 1e6:.0f} us/sample)"
    )
    print(f"  nominal path: {min(smooth) * 1e3:.1f} ms wall")


if __name__ == "__main__":
    main()
