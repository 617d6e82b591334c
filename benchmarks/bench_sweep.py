"""Sweep throughput, measured side by side in one run: runs per second of the four-wave
path (3,401 samples), fixed gains and adaptive, 11 loads × `--seeds` seeds, without
per-run files unless said.

* the local executor with 1 and 2 workers (the scaling), and with `--keep-runs` (on a
  tenth of the seeds: each run's file is about 1 MB);
* a Dask LocalCluster of 2 worker processes, already started and warmed (its workers
  have imported rtcli and run a small sweep), as a sweep on an existing cluster sees it;
* `rtcli sweep` end to end (a fresh process: start-up, imports, the sweep, writing).

Each figure is the median of `--repeats` runs, each in a fresh Python process (the
sweep's own wall time: spec, paths, every run, the table; imports excluded, except for
the end-to-end one).

    python benchmarks/bench_sweep.py [--seeds N] [--repeats R]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPEC = """\
description: throughput (bench_sweep.py)
grid:
  path: [four-waves.yaml]
  load: [0, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50]
  adaptive: [false, true]
  seed: [{seeds}]
"""

LOCAL = """
import sys, time
from rtcli.api.sweeps import sweep
keep = sys.argv[3] if len(sys.argv) > 3 else None
start = time.perf_counter()
result = sweep(sys.argv[1], workers=int(sys.argv[2]), keep_runs=keep, force=True)
print(time.perf_counter() - start, len(result.table.rows))
"""

DASK = """
import logging, sys, time
from distributed import Client, LocalCluster
from rtcli.api.sweeps import sweep
if __name__ == "__main__":
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster:
        sweep(sys.argv[2], scheduler=cluster.scheduler_address)  # warm the workers
        start = time.perf_counter()
        result = sweep(sys.argv[1], scheduler=cluster.scheduler_address)
        print(time.perf_counter() - start, len(result.table.rows))
"""


def measure(jobs: dict[str, tuple[str, ...]], repeats: int) -> dict[str, tuple[float, int]]:
    """Per job (a script and its arguments): the median wall time (s) of its sweep in
    fresh processes, and its runs. The jobs take turns, repeat after repeat, so that a
    busy spell of the machine falls on all of them alike."""
    times: dict[str, list[float]] = {name: [] for name in jobs}
    runs: dict[str, int] = {}
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(repeats):
            for name, (script, *args) in jobs.items():
                path = Path(folder) / f"bench_{name}.py"  # not dask.py: it would shadow dask
                path.write_text(script)
                out = subprocess.run(
                    [sys.executable, str(path), *args], capture_output=True, text=True, check=False
                )
                if out.returncode != 0:
                    continue  # Dask not installed: reported below
                seconds, count = out.stdout.split()
                times[name].append(float(seconds))
                runs[name] = int(count)
    return {n: (statistics.median(t), runs[n]) for n, t in times.items() if t}


def end_to_end(spec: Path, repeats: int) -> float:
    """Median wall time of `rtcli sweep` as a user runs it (2 workers)."""
    times = []
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "rtcli", "sweep", str(spec), "-o",
                 str(Path(folder) / "s.mcap"), "-f", "-q"],
                check=True, capture_output=True,
            )  # fmt: skip
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100, help="seeds per load and mode")
    parser.add_argument("--repeats", type=int, default=3, help="fresh processes per figure")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        spec = Path(folder) / "throughput.yaml"
        spec.write_text(SPEC.format(seeds=", ".join(str(k) for k in range(args.seeds))))
        small = Path(folder) / "small.yaml"
        tenth = max(1, args.seeds // 10)
        small.write_text(SPEC.format(seeds=", ".join(str(k) for k in range(tenth))))
        warm = Path(folder) / "warm.yaml"
        warm.write_text("grid:\n  path: [four-waves.yaml]\n  adaptive: [false, true]\n")
        keep = Path(folder) / "runs"
        keep.mkdir()
        figures = measure(
            {
                "one": (LOCAL, str(spec), "1"),
                "two": (LOCAL, str(spec), "2"),
                "dask": (DASK, str(spec), str(warm)),
                "kept": (LOCAL, str(small), "2", str(keep)),
            },
            args.repeats,
        )
        whole = end_to_end(spec, args.repeats)
    (one, runs), (two, _), (kept, kept_runs) = figures["one"], figures["two"], figures["kept"]
    dask = figures["dask"][0] if "dask" in figures else None
    print(f"four-wave path, fixed and adaptive, 11 loads x {args.seeds} seeds: {runs} runs")
    print(f"{'executor':<38} {'median s':>9} {'runs/s':>8}")
    rows = [("local, 1 worker", one, runs), ("local, 2 workers", two, runs)]
    if dask is not None:
        rows.append(("Dask LocalCluster, 2 workers (warm)", dask, runs))
    rows.append((f"local, 2 workers, --keep-runs ({kept_runs})", kept, kept_runs))
    for label, seconds, count in rows:
        print(f"{label:<38} {seconds:>9.2f} {count / seconds:>8.0f}")
    print(f"{'rtcli sweep end to end, 2 workers':<38} {whole:>9.2f} {runs / whole:>8.0f}")
    print(f"scaling 1 -> 2 workers: {one / two:.2f}x")
    if dask is not None:
        print(f"Dask LocalCluster / local executor (runs/s): {two / dask:.2f}")
    else:
        print("Dask not installed: pip install '.[cluster]'")


if __name__ == "__main__":
    main()
