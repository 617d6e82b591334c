"""Teach once, replay many times: the paper's four-wave path, empty and with 50 kg at the
arm's tip, replayed five times in succession with on-line adaptation, each replay starting
from the voltages and parameters the last one ended with.

Run it as a script (``python examples/adaptive_generations.py [FIGURE.png]``) or cell by
cell in a notebook; it prints the RMS error of every generation and saves a figure of the
first and the last replay at 50 kg.
"""

from __future__ import annotations

import sys
from pathlib import Path

import rtcli


def main(figure: Path) -> None:
    path = rtcli.skew_sine("four-waves.yaml")  # the paper's §4.3 path, 7 ms samples
    series = {load: rtcli.replays(path, generations=5, load=load, adaptive=True)
              for load in (0.0, 50.0)}  # fmt: skip

    print(f"{'load':>6} {'gen':>4} {'turntable (rad)':>16} {'arm (m)':>10} {'payload (kg)':>13}")
    for load, runs in series.items():
        for run in runs:
            rms = run.rms
            print(
                f"{load:6.0f} {run.generation:4d} {rms['turntable']:16.3e} "
                f"{rms['arm']:10.3e} {run.payload:13.1f}"
            )

    first, last = series[50.0][0], series[50.0][-1]
    ratio = first.rms["turntable"] / last.rms["turntable"]
    print(f"at 50 kg the fifth replay tracks the turntable {ratio:.1f}x better than the first")

    rtcli.save_figure(rtcli.plot(first, last), figure, force=True)
    print(f"{figure}: the tracking errors of the first and the fifth replay at 50 kg")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("generations.png"))
