"""Peak memory of `rtcli replay` and `rtcli report` on a long path, beyond a short one's.

The goals: a replay's peak resident memory grows by at most 3× the size of the file it
writes (issue 12), and `rtcli report`'s by at most 2× the size of the file it reads (issue
22). Measured as the peak (VmHWM, from `os.wait4`) of the command on a path of about
1,000 s (the four-wave path's wave repeated 168 times) minus the peak of the same command
on the four-wave path itself (23.8 s: the fixed base, imports and models), divided by the
long run file's size; fixed gains and adaptive, medians of `--repeats` fresh processes.
`rtcli report` is measured on the same files by the `rtcli` package of git revision
`--against` (default ``main``: the code before the reader read by the chunk, exported
with ``git archive``) and by this code, alternately. It is also timed on the short, a
half-long and the long run file: linear in samples, its time beyond the short file's
doubles from half to whole (a quadratic cost would quadruple it).

    python benchmarks/bench_memory.py [--waves 168] [--repeats 3] [--against main]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FOUR_WAVES = ROOT / "trajectories" / "four-waves.yaml"


def _rtcli() -> list[str]:
    found = shutil.which("rtcli", path=str(Path(sys.executable).parent))
    return [found] if found else [sys.executable, "-m", "rtcli"]


MAIN = "from rtcli.cli.app import main; main()"
"""The command line, run with `python -c` (so that PYTHONPATH may choose the code)."""


def _measure(command: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """(seconds, peak resident MB) of one command in a fresh process (in a folder of its
    own, so that `python -c` finds no package in the current one)."""
    start = time.perf_counter()
    process = subprocess.Popen(
        command,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
        cwd=tempfile.gettempdir(),
    )
    _, status, usage = os.wait4(process.pid, 0)
    elapsed = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    stderr = process.stderr.read().decode() if process.stderr else ""
    if process.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({process.returncode}): {stderr}")
    return elapsed, usage.ru_maxrss / 1024.0


def _median(command: list[str], repeats: int) -> tuple[float, float]:
    runs = [_measure(command) for _ in range(repeats)]
    return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)


def _report_peaks(files: dict[str, Path], old: Path, repeats: int) -> dict[tuple[str, str], float]:
    """Median peak MB of `rtcli report FILE` for each (code, file name): code "before"
    (the package in `old`) and "after" (this code), run alternately."""
    before = dict(os.environ)
    before["PYTHONPATH"] = os.pathsep.join([str(old), before.get("PYTHONPATH", "")])
    after = dict(os.environ)
    after["PYTHONPATH"] = os.pathsep.join([str(ROOT), after.get("PYTHONPATH", "")])
    runs: dict[tuple[str, str], list[float]] = {}
    for _ in range(repeats):
        for name, file in files.items():
            for code, env in (("before", before), ("after", after)):
                command = [sys.executable, "-c", MAIN, "report", str(file)]
                runs.setdefault((code, name), []).append(_measure(command, env)[1])
    return {key: statistics.median(peaks) for key, peaks in runs.items()}


def _voltages(folder: Path, name: str, spec: Path) -> Path:
    rtcli = _rtcli()
    path, voltages = folder / f"{name}-path.mcap", folder / f"{name}-voltages.mcap"
    subprocess.run([*rtcli, "trajectory", "skew-sine", str(spec), "-o", str(path)], check=True,
                   capture_output=True)  # fmt: skip
    subprocess.run([*rtcli, "feedforward", str(path), "-o", str(voltages)], check=True,
                   capture_output=True)  # fmt: skip
    return voltages


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--waves", type=int, default=168, help="waves of the long path")
    parser.add_argument("--repeats", type=int, default=3, help="runs per command (median)")
    parser.add_argument("--against", default="main", help="git revision to compare with")
    args = parser.parse_args()
    rtcli = _rtcli()
    from code_at import describe, package_at

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        long_spec = folder / "long.yaml"
        text = FOUR_WAVES.read_text()
        assert "\nwaves: 4 " in text or "\nwaves: 4\n" in text
        long_spec.write_text(text.replace("\nwaves: 4", f"\nwaves: {args.waves}", 1))
        short, long = _voltages(folder, "short", FOUR_WAVES), _voltages(folder, "long", long_spec)
        print(f"rtcli replay, peak resident memory, median of {args.repeats} fresh processes")
        print(f"{'':<10}{'short MB':>10}{'long MB':>10}{'beyond':>9}{'file MB':>10}{'ratio':>8}")
        for mode, flags in (("fixed", []), ("adaptive", ["--adaptive"])):
            outputs = {}
            peaks = {}
            for name, voltages in (("short", short), ("long", long)):
                out = folder / f"{name}-{mode}.mcap"
                command = [*rtcli, "replay", str(voltages), "-o", str(out), "-f", *flags]
                peaks[name] = _median(command, args.repeats)[1]
                outputs[name] = out
            beyond = peaks["long"] - peaks["short"]
            size = outputs["long"].stat().st_size / 1e6
            print(f"{mode:<10}{peaks['short']:>10.0f}{peaks['long']:>10.0f}{beyond:>9.0f}"
                  f"{size:>10.1f}{beyond / size:>7.2f}×")  # fmt: skip
        runs = {f"{name}-{mode}": folder / f"{name}-{mode}.mcap"
                for mode in ("fixed", "adaptive") for name in ("short", "long")}  # fmt: skip
        report = _report_peaks(runs, package_at(args.against, folder / "old"), args.repeats)
        print(f"\nrtcli report, peak resident memory, median of {args.repeats} fresh processes")
        print(f"before: {describe(args.against)}\nafter:  this work tree")
        print(f"{'':<18}{'short MB':>10}{'long MB':>10}{'beyond':>9}{'file MB':>10}{'ratio':>8}")
        for mode in ("fixed", "adaptive"):
            size = runs[f"long-{mode}"].stat().st_size / 1e6
            for code in ("before", "after"):
                short, long_ = report[(code, f"short-{mode}")], report[(code, f"long-{mode}")]
                print(f"{mode + ', ' + code:<18}{short:>10.0f}{long_:>10.0f}{long_ - short:>9.0f}"
                      f"{size:>10.1f}{(long_ - short) / size:>7.2f}×")  # fmt: skip
        half_spec = folder / "half.yaml"
        half_spec.write_text(text.replace("\nwaves: 4", f"\nwaves: {args.waves // 2}", 1))
        half = folder / "half-fixed.mcap"
        subprocess.run([*rtcli, "replay", str(_voltages(folder, "half", half_spec)), "-o",
                        str(half)], check=True, capture_output=True)  # fmt: skip
        print(f"\nrtcli report of the fixed runs, median of {args.repeats}")
        times = {}
        for name in ("short", "half", "long"):
            file = folder / f"{name}-fixed.mcap"
            times[name], peak = _median([*rtcli, "report", str(file)], args.repeats)
            size = file.stat().st_size / 1e6
            print(f"{name:<10}{times[name]:>8.2f} s{peak:>8.0f} MB{size:>8.1f} MB file")
        growth = (times["long"] - times["short"]) / (times["half"] - times["short"])
        print(f"time beyond the short file's, long / half: {growth:.2f} (linear: about 2)")


if __name__ == "__main__":
    main()
