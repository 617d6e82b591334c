"""Reading and writing a long run file: time and peak memory.

A run file of D simulated seconds (default 1,000 s, 142,858 samples at 7 ms) with every
topic a replay writes (/trajectory as one JointTrajectory, /desired/joint_states,
/desired/control_states, /stored_voltage, /control/parameters, /measured/joint_states,
/tracking_error, /motor/voltage), synthetic but shaped like a real run, is written and
read back the way `rtcli report` and `rtcli replay` read it (`read_mcap`, then the path,
the stored control and the run's signals). Each phase runs in a fresh interpreter, so
that its peak resident memory (VmHWM) is its own; the figure printed is the peak beyond
that of an interpreter that only imported rtcli.

    python benchmarks/bench_read.py [--seconds 1000] [--repeats 3]

Measured on the code before the reader rewrite (commit b07e083, 2 cores, 1,000 s,
a 47.3 MB file, median of 3), quoted here because the old code is gone:

    phase   time (s)   peak beyond imports (MB)
    write      3.09      526
    read       3.43      566      (12.0 × the file's size)
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BEFORE = {"write": (3.09, 526.0), "read": (3.43, 566.0)}
"""(s, MB) of each phase at 1,000 s on the code before the rewrite (see the docstring)."""


def _peak_mb() -> float:
    """Peak resident memory of this process image (VmHWM: ru_maxrss would carry over the
    parent's size at fork); ru_maxrss where /proc is missing."""
    try:
        with open("/proc/self/status") as status:
            line = next(line for line in status if line.startswith("VmHWM:"))
        return float(line.split()[1]) / 1024.0
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _write(path: Path, seconds: float) -> None:
    import numpy as np

    from rtcli.core.paths.trajectory import Trajectory
    from rtcli.io.mcap import McapOutput
    from rtcli.io.robot_files import (
        RunRecord,
        StoredControl,
        write_run,
        write_stored_control,
        write_trajectory,
    )

    ts = 0.007
    n = round(seconds / ts) + 1
    t = np.arange(n) * ts
    w = 2 * np.pi / 6.0
    q = np.column_stack([0.5 * np.sin(w * t), 0.2 * np.sin(w * t + 1.0)])
    dq = np.column_stack([0.5 * w * np.cos(w * t), 0.2 * w * np.cos(w * t + 1.0)])
    ddq = -(w**2) * q
    q3 = np.column_stack([100.0 * q[:, 0], q])
    dq3 = np.column_stack([100.0 * dq[:, 0], dq])
    ddq3 = np.column_stack([100.0 * ddq[:, 0], ddq])
    rng = np.random.default_rng(0)
    u = np.column_stack([20.0 * np.cos(w * t), 8.0 * np.sin(w * t)])
    e = 1e-4 * rng.standard_normal((n, 3))
    trajectory = Trajectory(t, q, dq, ddq, np.array([[0.0, t[-1]]]), np.zeros((0, 2)))
    stored = StoredControl(t, q3, dq3, ddq3, u, np.linspace(1.0, 2.0, 17))
    updates = np.arange(0, n, 20)
    history = np.linspace(1.0, 2.0, 17)[None, :] * (1.0 + 1e-6 * updates[:, None])
    with McapOutput(path, force=True) as out:
        write_trajectory(out, trajectory)
        write_stored_control(out, stored, np.array([30.0, 30.0]), t[updates], history)
        write_run(
            out,
            RunRecord(t, q3, q3 - e, dq3, e, 10 * e, u, 5 * e[:, 1:], u, np.clip(u, -18, 18)),
        )


def _read(path: Path) -> None:
    from rtcli.io.mcap import read_mcap
    from rtcli.io.robot_files import read_run, read_stored_control, read_trajectory

    contents = read_mcap(path)
    read_trajectory(contents)
    read_stored_control(contents)
    read_run(contents)


def _phase(phase: str, path: Path, seconds: float) -> None:
    """Run one phase in this interpreter and print {"time": s, "peak": MB} as JSON."""
    import rtcli.io.mcap
    import rtcli.io.robot_files  # noqa: F401  (the imports are part of the baseline)

    base = _peak_mb()
    start = time.perf_counter()
    if phase == "write":
        _write(path, seconds)
    elif phase == "read":
        _read(path)
    elapsed = time.perf_counter() - start
    print(json.dumps({"time": elapsed, "peak": _peak_mb() - base}))


def _run(phase: str, path: Path, seconds: float) -> tuple[float, float]:
    command = [sys.executable, __file__, "--phase", phase, "--file", str(path)]
    command += ["--seconds", str(seconds)]
    done = subprocess.run(command, check=True, capture_output=True, text=True)
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    return float(figures["time"]), float(figures["peak"])


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1000.0, help="simulated run length")
    parser.add_argument("--repeats", type=int, default=3, help="runs per phase (median)")
    parser.add_argument("--phase", choices=("write", "read"), help=argparse.SUPPRESS)
    parser.add_argument("--file", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.phase is not None:
        _phase(args.phase, args.file, args.seconds)
        return
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "long-run.mcap"
        figures = {}
        for phase in ("write", "read"):
            runs = [_run(phase, path, args.seconds) for _ in range(args.repeats)]
            figures[phase] = (
                statistics.median(r[0] for r in runs),
                statistics.median(r[1] for r in runs),
            )
        size = path.stat().st_size / 1e6
    print(f"run file of {args.seconds:g} s simulated ({size:.1f} MB), median of {args.repeats}")
    print(f"{'phase':<7}{'time (s)':>10}{'before':>9}{'peak MB':>10}{'before':>9}")
    for phase, (seconds, peak) in figures.items():
        old_time, old_peak = BEFORE[phase] if args.seconds == 1000.0 else (float("nan"),) * 2
        print(f"{phase:<7}{seconds:>10.2f}{old_time:>9.2f}{peak:>10.0f}{old_peak:>9.0f}")
    print(f"peak of reading / file size: {figures['read'][1] / size:.1f}")


if __name__ == "__main__":
    main()
