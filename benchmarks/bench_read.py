"""Reading a long run file, the code of a git revision side by side with this code.

A run file of D simulated seconds (default 1,000 s, 142,858 samples at 7 ms) with every
topic a replay writes (/trajectory as one JointTrajectory, /desired/joint_states,
/desired/control_states, /stored_voltage, /control/parameters, /measured/joint_states,
/tracking_error, /motor/voltage), synthetic but shaped like a real run, is written once by
this code and read back the way `rtcli report` and `rtcli replay` read it (`read_mcap`,
then the path, the stored control and the run's signals), alternately by the `rtcli`
package of revision `--against` (default ``main``, exported with ``git archive`` into a
temporary folder and put first on PYTHONPATH) and by this code, `--repeats` times each.
Each read runs in a fresh interpreter, so that its peak resident memory (VmHWM) is its
own; the figure printed is the peak beyond that of an interpreter that only imported
rtcli's reading modules. Times are wall and CPU (this process's): on a shared machine the
CPU time is the steadier of the two.

    python benchmarks/bench_read.py [--seconds 1000] [--repeats 5] [--against main]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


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

    from rtcli.core.control.seraji import PARAMETER_NAMES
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
    theta = np.linspace(1.0, 2.0, len(PARAMETER_NAMES))
    stored = StoredControl(t, q3, dq3, ddq3, u, theta)
    updates = np.arange(0, n, 20)
    history = theta[None, :] * (1.0 + 1e-6 * updates[:, None])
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
    import rtcli.io.robot_files  # (the imports are part of the baseline)

    base = _peak_mb()
    start, cpu = time.perf_counter(), time.process_time()
    if phase == "write":
        _write(path, seconds)
    elif phase == "read":
        _read(path)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    where = str(Path(rtcli.io.mcap.__file__).resolve().parents[3])
    print(json.dumps({"time": elapsed, "cpu": cpu, "peak": _peak_mb() - base, "code": where}))


def _run(
    phase: str, path: Path, seconds: float, old: Path | None = None
) -> tuple[float, float, float]:
    """(wall s, CPU s, peak MB) of `phase` in a fresh interpreter, on the code in `old` if
    given."""
    command = [sys.executable, __file__, "--phase", phase, "--file", str(path)]
    command += ["--seconds", str(seconds)]
    env = dict(os.environ)
    if old is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(old), env.get("PYTHONPATH", "")])
    done = subprocess.run(command, check=True, capture_output=True, text=True, env=env)
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    expected = old if old is not None else Path(__file__).resolve().parent.parent
    if Path(figures["code"]) != expected.resolve():
        raise SystemExit(f"the {phase} phase ran the code in {figures['code']}, not {expected}")
    return float(figures["time"]), float(figures["cpu"]), float(figures["peak"])


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1000.0, help="simulated run length")
    parser.add_argument("--repeats", type=int, default=5, help="reads per code (median)")
    parser.add_argument("--against", default="main", help="git revision to compare with")
    parser.add_argument("--phase", choices=("write", "read"), help=argparse.SUPPRESS)
    parser.add_argument("--file", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.phase is not None:
        _phase(args.phase, args.file, args.seconds)
        return
    from code_at import describe, package_at

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "long-run.mcap"
        old = package_at(args.against, Path(folder) / "old")
        write_time, _, _ = _run("write", path, args.seconds)
        runs: dict[str, list[tuple[float, float, float]]] = {"before": [], "after": []}
        for _ in range(args.repeats):  # alternately, so that both see the same machine
            runs["before"].append(_run("read", path, args.seconds, old))
            runs["after"].append(_run("read", path, args.seconds))
        size = path.stat().st_size / 1e6
    print(f"run file of {args.seconds:g} s simulated ({size:.1f} MB, written in "
          f"{write_time:.2f} s), read {args.repeats} times by each code, alternately")  # fmt: skip
    print(f"before: {describe(args.against)}")
    print("after:  this work tree")
    print("read: wall and CPU s (median, fastest), peak MB beyond the imports (median)")
    print(f"{'code':<8}{'wall':>7}{'min':>7}{'CPU':>7}{'min':>7}{'peak MB':>9}{'/ file':>8}")
    for code, figures in runs.items():
        wall, cpu, peak = (statistics.median(r[k] for r in figures) for k in range(3))
        fastest, least = min(r[0] for r in figures), min(r[1] for r in figures)
        print(f"{code:<8}{wall:>7.2f}{fastest:>7.2f}{cpu:>7.2f}{least:>7.2f}{peak:>9.0f}"
              f"{peak / size:>7.1f}×")  # fmt: skip


if __name__ == "__main__":
    main()
