"""Peak memory of `rtcli replay` and `rtcli report` on a long path, beyond a short one's.

The goal (issue 12): a replay's peak resident memory grows by at most 3× the size of the
file it writes. Measured here as the peak (VmHWM, from `os.wait4`) of `rtcli replay` on
a path of about 1,000 s (the four-wave path's wave repeated 168 times) minus the peak of
the same command on the four-wave path itself (23.8 s: the fixed base, imports and
models), divided by the long run file's size; fixed gains and adaptive, medians of
`--repeats` fresh processes. `rtcli report` is timed on the short, a half-long and the
long run file: linear in samples, its time beyond the short file's doubles from half to
whole (a quadratic cost would quadruple it).

    python benchmarks/bench_memory.py [--waves 168] [--repeats 3]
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


def _measure(command: list[str]) -> tuple[float, float]:
    """(seconds, peak resident MB) of one command in a fresh process."""
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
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
    args = parser.parse_args()
    rtcli = _rtcli()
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
