"""Replay speed and accuracy against the fastest fair competitors, side by side in one run.

For the paper's four-wave path (23.8 s, 3,401 samples, 50 kg, fixed gains) on the 5-DOF
simulation plant and the 11-DOF extended plant:

1. The engine: `replay()` with the plant and its step tables cached (what a sweep pays
   per run; the C loop, exponential integrator), fixed gains and adaptive; median and
   minimum of `--repeats`, and the real-time factor.
2. The honest integrator baseline: the same closed loop (`closed_loop.run` on the
   `LoopInputs` that `replay()` builds: fixed gains, ideal sensors, the profile's
   computation delay τ) with the plant integrated by scipy, restarted at every sample and
   the voltage held as `sample_hold` holds it for the engine: the sample integrated in
   the parts the delay splits it into, each with its own voltage held (u_k−1 over
   [t_k, t_k + τ), u_k over the rest; with the profile's τ = Ts = 7 ms one part, u_k−1
   over the whole sample; `integrator_ladder.scipy_step`). Its right-hand side is
   tabulated over the arm position x as the engine's own step tables are (every 1 mm,
   the parabola through the nearest three points in between: no Guyan reduction per
   call), checked against the exact one (`plant.state_derivative`); its Jacobian is
   given (checked against central differences). `solve_ivp`'s LSODA, Radau, BDF, RK23
   and DOP853 and `odeint` (LSODA in Fortran) go down a ladder of settings, rtol from 0.1
   to 1e-6, each with atol = rtol, rtol/1e3 and rtol/1e6; a method stops at its first
   setting within 1 % of the tight reference (DOP853, rtol = atol = 1e-10, on the same
   right-hand side and the same hold: rtcli's own solve_ivp reference of the engine,
   `sample_hold.reference_sample` on the exact ż, is checked against it on the first 100
   samples), the tighter ones only costing more; a solve_ivp
   setting is given up ("costlier") once it has cost 1.5× what the cheapest passing
   solve_ivp setting so far cost for all of the samples, and a method once all three
   atol of one rtol were given up (`--full-ladder` runs every setting through). A setting
   that needs more than 5,000 evaluations in one sample counts as stalled. Error measure:
   per axis (rotation motor, turntable, arm), the RMS over the samples of the true
   tracking error's difference from the reference's, relative to the reference's RMS
   tracking error (with ideal sensors the measured error is the true one); a setting's
   figure is its worst axis. Cost: wall time inside the integrator per sample (every part
   of it; the controller's Python left out, in scipy's favour), on the first `--samples`
   of the path. Each method's passing setting within 2× of its family's cheapest is then
   timed again `--baseline-repeats` times, in turn with the engine's replay of the whole
   path (medians), and the ratio is its cost per sample × the path's samples over the
   engine's time.
3. What a user might write instead: the loop frozen (linearised) at one arm position
   (the middle of the path's stroke: the plant's linear part, no Coulomb friction, no
   Coriolis or centrifugal terms, J2 and the spindle fixed, no saturation), the voltage
   held from τ on as the engine holds it, each part of the sample discretised with
   zero-order hold (`scipy.signal.cont2discrete`), and simulated by
   `scipy.signal.dlsim` and, where installed, python-control's `forced_response`:
   their time for the whole path and how far their tracking errors are from the
   engine's nonlinear run (the same RMS measure, the whole path, ideal sensors).
4. `rtcli replay` end to end (a fresh process: start-up, feedforward, simulation,
   writing), median of several runs.

BLAS is pinned to one thread (small matrices: more threads only add noise).

    python benchmarks/bench_replay.py [--repeats R] [--samples N] [--plants simulation]
        [--methods LSODA,Radau,odeint] [--full-ladder] [--baseline-repeats B]
        [--no-end-to-end]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from integrator_ladder import (
    FINALIST_FACTOR,
    LADDER,
    TIGHT,
    TIGHT_RTOL,
    Meter,
    Rung,
    closed_loop,
    deviation,
    finalists,
    ladder,
    try_setting,
)
from linear_loop import FrozenLoop, control_errors, dlsim_errors, frozen_loop, linear_step
from tabulated_plant import (
    TABLE_SPACING,
    TabulatedRhs,
    jacobian_difference,
    rhs_difference,
    tabulate,
)
from threadpoolctl import threadpool_limits

import rtcli
from rtcli.core.control.replay import ReplaySettings, plant_of, replay
from rtcli.core.control.sample_hold import hold_of
from rtcli.core.control.schedule import Schedule
from rtcli.core.mechanics.plant import Plant, SolveIvp, state_derivative
from rtcli.core.profile import Profile
from rtcli.core.study.statistics import rms

Array = np.ndarray
LOAD = 50.0
"""Payload of every run, kg."""
PLANT_NAMES = {"simulation": "5-DOF", "extended": "11-DOF"}
HOLD_CHECK_SAMPLES = 100
"""Samples on which rtcli's own solve_ivp reference checks the tight run's hold."""


# ------------------------------------------------------------------------ the engine


def median_time(run_once: Callable[[], Any], repeats: int) -> tuple[float, float]:
    """Median and minimum wall time (s) of `run_once()` over `repeats`, after a warm-up."""
    run_once()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run_once()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times)


def engine_settings(plant: str, adaptive: bool = False, ideal: bool = False) -> ReplaySettings:
    """The replay's settings at `LOAD`."""
    return ReplaySettings(plant=plant, load=LOAD, adaptive=adaptive, ideal_sensors=ideal)


def print_engine(profile: Profile, schedule: Schedule, plants: Sequence[str], repeats: int) -> None:
    """The engine's table: median and minimum per replay, fixed and adaptive."""
    duration = float(schedule.t[-1])
    print(
        f"the engine, tables cached ({schedule.t.shape[0]} samples, {duration:.2f} s, "
        f"{LOAD:g} kg), median of {repeats}"
    )
    print(f"  {'plant':<19}{'mode':<10}{'median ms':>10}{'min ms':>8}{'× real time':>13}")
    for kind in plants:
        for mode, adaptive in (("fixed", False), ("adaptive", True)):
            settings = engine_settings(kind, adaptive)
            median, fastest = median_time(lambda s=settings: replay(profile, schedule, s), repeats)
            print(
                f"  {PLANT_NAMES[kind] + ' ' + kind:<19}{mode:<10}{median * 1e3:>10.2f}"
                f"{fastest * 1e3:>8.2f}{duration / median:>13,.0f}"
            )


# ----------------------------------------------------------------------------- sections


def evaluation_time(f: Callable[[], Any], count: int = 400) -> float:
    """Median over 5 blocks of the seconds one call of f takes."""
    blocks = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(count):
            f()
        blocks.append((time.perf_counter() - start) / count)
    return statistics.median(blocks)


def stroke(schedule: Schedule) -> tuple[float, float]:
    """The arm's range that `replay()` tabulates for this path, m."""
    x = schedule.q_d[:, 2]
    return float(x.min()) - 0.02, float(x.max()) + 0.02


def reference_run(
    profile: Profile, head: Schedule, plant: Plant, rhs: TabulatedRhs
) -> tuple[Array, Meter, float]:
    """The tight run's true tracking error (K, 3), its meter (every state) and the engine's
    worst-axis deviation from it on the same samples."""
    _, result, meter = try_setting(profile, head, plant, rhs, TIGHT, keep=head.t.shape[0])
    assert result is not None and result.divergence is None, "the reference did not run through"
    settings = engine_settings(plant_name(plant), ideal=True)
    engine = replay(profile, head, settings)
    return result.e_true, meter, float(deviation(engine.e_true, result.e_true).max())


def hold_check(profile: Profile, head: Schedule, plant: Plant, reference: Array) -> float:
    """The worst-axis deviation from the tight run (its true tracking error (K, 3)) of
    rtcli's own solve_ivp reference on the first `HOLD_CHECK_SAMPLES` (`replay()` with its
    `reference_integrator`: `sample_hold.reference_sample`, the exact ż, the engine's
    hold): near zero when scipy's step holds the voltage as the engine does."""
    k = min(HOLD_CHECK_SAMPLES, head.samples)
    settings = replace(
        engine_settings(plant_name(plant), ideal=True), reference_integrator=SolveIvp()
    )
    exact = replay(profile, head.head(k), settings)
    return float(deviation(exact.e_true, reference[:k]).max())


def plant_name(plant: Plant) -> str:
    """The plant's model name: simulation or extended."""
    return plant.model.name


def print_checks(plant: Plant, rhs: TabulatedRhs, meter: Meter) -> None:
    """The tabulated right-hand side against the exact one, its Jacobian against central
    differences, and their costs."""
    states, inputs = np.array(meter.states), np.array(meter.inputs)
    pick = np.linspace(0, len(states) - 1, min(len(states), 200)).astype(int)
    some = pick[:: max(1, len(pick) // 10)]
    z, u = states[len(states) // 2], inputs[len(states) // 2]
    exact = evaluation_time(lambda: state_derivative(plant, z, u), 100)
    tabulated = evaluation_time(lambda: rhs(z, u))
    jacobian = evaluation_time(lambda: rhs.jacobian(z))
    off = rhs_difference(plant, rhs, states[pick], inputs[pick])
    print(
        f"  ż tabulated every {TABLE_SPACING * 1e3:g} mm: {tabulated * 1e6:.1f} µs an "
        f"evaluation (exact, a Guyan reduction each call: {exact * 1e6:.0f} µs);\n"
        f"    off the exact ż by {off:.1e} at most ({len(pick)} states of the reference "
        "run, each component relative to its largest |ż|)"
    )
    print(
        f"  Jacobian given: {jacobian * 1e6:.1f} µs an evaluation; off central differences "
        f"by {jacobian_difference(rhs, states[some], inputs[some]):.1e} at most"
    )


def side_by_side(
    profile: Profile,
    schedule: Schedule,
    head: Schedule,
    plant: Plant,
    rhs: TabulatedRhs,
    rungs: Sequence[Rung],
    repeats: int,
) -> tuple[list[float], float]:
    """Medians over `repeats`, each repeat running every rung's setting on `head` and then
    the engine on the whole `schedule`: the rungs' integrator seconds per sample, the
    engine's seconds."""
    costs: list[list[float]] = [[] for _ in rungs]
    engine = []
    settings = engine_settings(plant_name(plant), ideal=True)
    replay(profile, schedule, settings)
    for _ in range(repeats):
        for rung, times in zip(rungs, costs, strict=True):
            times.append(try_setting(profile, head, plant, rhs, rung.setting)[0].cost)
        start = time.perf_counter()
        replay(profile, schedule, settings)
        engine.append(time.perf_counter() - start)
    return [statistics.median(t) for t in costs], statistics.median(engine)


def print_final(
    profile: Profile,
    schedule: Schedule,
    head: Schedule,
    plant: Plant,
    rhs: TabulatedRhs,
    rungs: Sequence[Rung],
    repeats: int,
) -> None:
    """The finalists timed again beside the engine, and the ratios."""
    final = finalists(rungs)
    if not final:
        print("  no setting tried was within 1 %")
        return
    costs, engine = side_by_side(profile, schedule, head, plant, rhs, final, repeats)
    n = schedule.t.shape[0]
    print(
        f"  timed again, in turn with the engine's replay of the whole path (medians of "
        f"{repeats}):\n  each method's passing setting within {FINALIST_FACTOR:g}× of its "
        f"family's cheapest; the engine {engine * 1e3:.2f} ms for the path"
    )
    print(f"    {'method':<7}{'rtol':>8}{'atol':>8}{'off':>9}{'ms/sample':>11}{'× the engine':>14}")
    for rung, cost in zip(final, costs, strict=True):
        s = rung.setting
        print(
            f"    {s.method:<7}{s.rtol:>8.0e}{s.atol:>8.0e}{rung.deviation:>9.3%}"
            f"{cost * 1e3:>11.2f}{cost * n / engine:>14,.0f}"
        )
    for family, odeint in (("solve_ivp", False), ("odeint", True)):
        timed = [(c, r) for c, r in zip(costs, final, strict=True)
                 if (r.setting.method == "odeint") == odeint]  # fmt: skip
        if timed:
            cost, rung = min(timed, key=lambda cr: cr[0])
            print(
                f"  cheapest {family}: {rung.setting}, {cost * 1e3:.2f} ms a sample, "
                f"{cost * n:.1f} s for the path: {cost * n / engine:,.0f}× the engine"
            )


def print_ladder(profile: Profile, schedule: Schedule, kind: str, args: argparse.Namespace) -> None:
    """The integrator ladder of one plant, and its cheapest passing settings beside the
    engine."""
    plant = plant_of(profile, kind, LOAD)
    head = schedule.head(min(args.samples, schedule.t.shape[0]))
    k = head.t.shape[0]
    rhs = tabulate(plant, *stroke(schedule))
    start = time.perf_counter()
    reference, meter, engine_off = reference_run(profile, head, plant, rhs)
    tight = (time.perf_counter() - start) / k
    print(
        f"\n{PLANT_NAMES[kind]} plant ({kind}): first {k} samples "
        f"({float(head.t[-1]):.2f} s), ideal sensors, fixed gains, {LOAD:g} kg"
    )
    print_checks(plant, rhs, meter)
    held = hold_check(profile, head, plant, reference)
    print(
        f"  reference: DOP853 rtol = atol = {TIGHT_RTOL:g}, {tight * 1e3:.1f} ms a sample; "
        f"the engine is {engine_off:.3%} off it;\n  rtcli's own solve_ivp reference (the "
        f"exact ż, `sample_hold.reference_sample`) {held:.1e} off it on the first "
        f"{min(HOLD_CHECK_SAMPLES, k)} samples\n"
        "  off: the worst axis (φm, φ, x) of RMS(e − e_ref) / RMS(e_ref)"
    )
    print(
        f"  {'method':<7}{'rtol':>8}{'atol':>8}{'ms/sample':>10}{'ż/sample':>9}{'J/sample':>9}"
        f"{'off':>10}"
    )
    rungs = ladder(profile, head, plant, rhs, reference, args.methods, args.full_ladder)
    print_final(profile, schedule, head, plant, rhs, rungs, args.baseline_repeats)


def print_frozen(profile: Profile, schedule: Schedule, kind: str, repeats: int) -> None:
    """The loop frozen at the path's middle x, simulated by dlsim and python-control,
    against the engine's nonlinear run (whole path, ideal sensors)."""
    plant = plant_of(profile, kind, LOAD)
    lo, hi = (float(f(schedule.q_d[:, 2])) for f in (np.min, np.max))
    x = 0.5 * (lo + hi)
    loop = frozen_loop(profile, schedule, plant, x)
    settings = engine_settings(kind, ideal=True)
    engine = replay(profile, schedule, settings).e_true
    engine_time, _ = median_time(lambda: replay(profile, schedule, settings), repeats)
    same = closed_loop(profile, schedule, plant, linear_step(loop)).e_true
    print(
        f"\n{PLANT_NAMES[kind]} plant, the loop frozen at x = {x:+.3f} m (its linear part: no "
        "friction, Coriolis, centrifugal\n  or saturation, J2 and the spindle as at x; the "
        "voltage held as the engine holds it), the whole path,\n  ideal sensors, against the "
        "engine's nonlinear run"
    )
    print(
        f"  {'':<16}{'time ms':>9}{'× engine':>9}   {'RMS e: φm rad':>13}{'φ rad':>9}{'x m':>9}"
        f"   {'off the engine: φm':>18}{'φ':>7}{'x':>7}"
    )
    print(f"  {'engine':<16}{engine_time * 1e3:>9.2f}{1.0:>9.2f}   {_triple(rms(engine))}")
    runners: list[tuple[str, Callable[[FrozenLoop, Schedule], Array]]] = [("dlsim", dlsim_errors)]
    try:
        import control  # type: ignore[import-untyped]  # noqa: F401

        runners.append(("python-control", control_errors))
    except ImportError:
        print("  python-control is not installed (pip install control): skipped")
    for name, simulate in runners:
        e = simulate(loop, schedule)
        seconds, _ = median_time(lambda s=simulate: s(loop, schedule), repeats)
        off = "".join(f"{v:>7.0%}" for v in deviation(e, engine))
        print(
            f"  {name:<16}{seconds * 1e3:>9.2f}{seconds / engine_time:>9.2f}   "
            f"{_triple(rms(e))}   {'':>11}{off}"
        )
    gap = np.abs(same - dlsim_errors(loop, schedule)).max(axis=0) / np.abs(same).max(axis=0)
    print(
        "  check: the frozen plant in rtcli's own loop (`closed_loop.run`) gives dlsim's "
        f"errors within {float(gap.max()):.1e} of their largest"
    )


def _triple(values: Array) -> str:
    """Three RMS figures in the table's columns."""
    return f"{values[0]:>13.2e}{values[1]:>9.2e}{values[2]:>9.2e}"


def print_end_to_end(repeats: int) -> None:
    """`rtcli replay` in fresh processes, as after `pip install` (bytecode compiled, the C
    loop built)."""
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "run.mcap"
        command = [sys.executable, "-m", "rtcli", "replay", "-o", str(out), "--force", "-q"]
        package = Path(rtcli.__file__).parent
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(package)], check=True)
        subprocess.run(command, check=True, capture_output=True)
        walls = []
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True)
            walls.append(time.perf_counter() - start)
    print(
        f"\nrtcli replay end to end (four-wave path, 5-DOF plant): median "
        f"{statistics.median(walls):.2f} s, min {min(walls):.2f} s over {len(walls)} runs"
    )


def arguments() -> argparse.Namespace:
    """The command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs of the engine per figure")
    parser.add_argument(
        "--baseline-repeats",
        type=int,
        default=3,
        help="runs of each cheapest scipy setting beside the engine",
    )
    parser.add_argument(
        "--samples",
        type=int,
        default=400,
        help="samples of the path the integrator ladder runs (default 400: the rest "
        "before and the first wave's way out, 2.8 s)",
    )
    parser.add_argument(
        "--plants", default="simulation,extended", help="comma-separated: simulation, extended"
    )
    parser.add_argument(
        "--methods", default=",".join(LADDER), help=f"comma-separated, of {', '.join(LADDER)}"
    )
    parser.add_argument(
        "--full-ladder",
        action="store_true",
        help="try every tolerance, not only down to the first that passes",
    )
    parser.add_argument("--no-end-to-end", action="store_true", help="skip `rtcli replay`")
    args = parser.parse_args()
    args.plants = [p for p in args.plants.split(",") if p]
    args.methods = [m for m in args.methods.split(",") if m]
    unknown = [m for m in args.methods if m not in LADDER] + [
        p for p in args.plants if p not in PLANT_NAMES
    ]
    if unknown:
        parser.error(f"unknown: {', '.join(unknown)}")
    return args


def machine_load() -> str:
    """The 1-minute load average against the cores (others' work shows in the timings)."""
    return f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"


def main() -> None:
    """Print the figures."""
    args = arguments()
    print(f"start: {machine_load()}")
    voltages = rtcli.feedforward(rtcli.skew_sine("four-waves.yaml"))
    profile, schedule = voltages.profile.profile, voltages.schedule()
    delay, ts = profile.controller.computation_delay, profile.controller.sample_time
    print(
        f"computation delay {delay * 1e3:g} ms of the {ts * 1e3:g} ms sample (voltage held: "
        f"{hold_of(delay, ts).name.lower()}), for the engine and every baseline alike"
    )
    with threadpool_limits(limits=1, user_api="blas"):
        print_engine(profile, schedule, args.plants, args.repeats)
        for kind in args.plants:
            print_ladder(profile, schedule, kind, args)
        for kind in args.plants:
            print_frozen(profile, schedule, kind, args.repeats)
    if not args.no_end_to_end:
        print_end_to_end(max(3, args.repeats))
    print(f"\nend: {machine_load()}")


if __name__ == "__main__":
    main()
