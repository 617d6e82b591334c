"""The closed loop integrated by scipy, restarted at every sample, down a ladder of
settings: `Setting`, `scipy_step`, `try_setting` (one setting's `Rung`), `ladder`.

The loop is the engine's own: `closed_loop.run` on the `LoopInputs` that `replay()`
builds (`replay.loop_inputs`: fixed gains, ideal sensors, the same initial state, bounds
and the profile's computation delay τ), only its `SampleStep` is scipy's. That step holds
the voltage as `sample_hold` does: the plant is integrated across the sample in the parts
the delay splits it into, each restarted with its own voltage held: over [t_k, t_k+1)
with u_k when τ = 0, with u_k−1 when τ = Ts (the profile's 7 ms), u_k−1 over [t_k,
t_k + τ) and then u_k over the rest in between (`sample_hold.hold_of`), as
`sample_hold.exponential_sample` steps the engine and `reference_sample` its own
solve_ivp reference.

A setting passes when every axis's RMS of the true tracking error's difference from the
tight reference's is within `WITHIN` of the reference's RMS error; its cost is the wall
time spent inside the integrator per sample (every part of it).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.integrate
from tabulated_plant import Stalled, TabulatedRhs

from rtcli.core.control.closed_loop import run
from rtcli.core.control.loop_inputs import LoopInputs
from rtcli.core.control.replay import ReplaySettings, loop_inputs
from rtcli.core.control.run_result import RunResult
from rtcli.core.control.sample_hold import Hold, SampleStep, hold_of
from rtcli.core.control.schedule import Schedule
from rtcli.core.mechanics.plant import Plant
from rtcli.core.profile import Profile
from rtcli.core.study.statistics import rms

Array = np.ndarray
TIGHT_RTOL = 1e-10
"""rtol = atol of the accuracy reference (DOP853)."""
WITHIN = 0.01
"""A setting passes when every axis's RMS error difference is within 1 % of the
reference's RMS error."""
TOLERANCES = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
"""rtol of every ladder, loosest first."""
ATOL_FACTORS = (1.0, 1e-3, 1e-6)
"""atol = factor × rtol, for each rtol: scipy's Radau, for one, stalls on a state at rest
with some atol and not with others."""
LADDER: dict[str, tuple[tuple[float, float], ...]] = {
    method: tuple((r, f * r) for r in TOLERANCES for f in ATOL_FACTORS)
    for method in ("LSODA", "Radau", "BDF", "RK23", "DOP853", "odeint")
}
"""(rtol, atol) tried per method, loosest first; `odeint` is scipy's LSODA in Fortran
(the others are `solve_ivp`'s)."""
IMPLICIT = frozenset({"LSODA", "Radau", "BDF"})
"""solve_ivp methods that take the Jacobian."""
MAX_EVALUATIONS = 5_000
"""Evaluations of ż in one sample after which a setting counts as stalled (scipy's Radau,
for one, can shrink its step without end on a state exactly at rest)."""
GIVE_UP = 1.5
"""A setting is given up once it has cost this × what the cheapest passing one of its
family cost for all of the samples (a margin for the machine's noise)."""
FINALIST_FACTOR = 2.0
"""Methods whose passing setting cost within this factor of the cheapest on the ladder
are timed again side by side."""


class Costlier(Exception):
    """A setting has already cost `GIVE_UP` × what the cheapest passing one of its family
    cost for all of the samples: it cannot be the cheapest."""


@dataclass
class Meter:
    """Wall time spent integrating (s) and the samples, recorded states z (s,) and
    voltages u (2,) at the start of each part of a sample (the first `keep`)."""

    seconds: float = 0.0
    samples: int = 0
    keep: int = 0
    states: list[Array] = field(default_factory=list)
    inputs: list[Array] = field(default_factory=list)

    def add(self, seconds: float, parts: Sequence[tuple[Array, Array]]) -> None:
        """Record one sample: its seconds, each part's (z, u) at its start."""
        self.seconds += seconds
        self.samples += 1
        for z, u in parts:
            if len(self.states) < self.keep:
                self.states.append(z.copy())
                self.inputs.append(u.copy())


@dataclass(frozen=True)
class Setting:
    """An integrator setting: `method` (a `solve_ivp` method, or "odeint"), rtol and atol
    (one for every state component)."""

    method: str
    rtol: float
    atol: float

    def __str__(self) -> str:
        return f"{self.method} rtol {self.rtol:g} atol {self.atol:g}"


TIGHT = Setting("DOP853", TIGHT_RTOL, TIGHT_RTOL)
"""The accuracy reference."""


def scipy_step(
    rhs: TabulatedRhs,
    setting: Setting,
    ts: float,
    delay: float,
    meter: Meter,
    give_up: float = math.inf,
) -> SampleStep:
    """One sample ts (s) of the plant by `solve_ivp` or `odeint`, the voltage held as
    `sample_hold` holds it for the computation delay (s): restarted from z in each part of
    the sample with that part's voltage held (u_k−1, then u_k); the Jacobian given to the
    methods that take one. Raises `Stalled` beyond `MAX_EVALUATIONS` evaluations of ż in
    the sample, `Costlier` once the meter's seconds pass `give_up`."""
    method, rtol, atol = setting.method, setting.rtol, setting.atol
    options: dict[str, Any] = {}
    if method in IMPLICIT:
        options["jac"] = lambda _t, y: rhs.jacobian(y)
    hold = hold_of(delay, ts)

    def part(z: Array, u: Array, h: float) -> Array:
        if method == "odeint":
            y, info = scipy.integrate.odeint(
                lambda y, _t: rhs(y, u),
                z,
                (0.0, h),
                Dfun=lambda y, _t: rhs.jacobian(y),
                rtol=rtol,
                atol=atol,
                mxstep=MAX_EVALUATIONS,
                full_output=True,
            )
            if info["message"] != "Integration successful.":
                raise Stalled
            return np.asarray(y[-1], dtype=np.float64)
        sol = scipy.integrate.solve_ivp(
            lambda _t, y: rhs(y, u),
            (0.0, h),
            z,
            method=method,
            rtol=rtol,
            atol=atol,
            **options,
        )
        return np.asarray(sol.y[:, -1], dtype=np.float64)

    def step(z: Array, previous: Array, u: Array) -> Array:
        start = time.perf_counter()
        rhs.budget[0] = rhs.evaluations[0] + MAX_EVALUATIONS
        if hold == Hold.NOW:
            parts = [(z, u)]
            z = part(z, u, ts)
        elif hold == Hold.PREVIOUS:
            parts = [(z, previous)]
            z = part(z, previous, ts)
        else:
            middle = part(z, previous, delay)
            parts = [(z, previous), (middle, u)]
            z = part(middle, u, ts - delay)
        meter.add(time.perf_counter() - start, parts)
        if meter.seconds > give_up:
            raise Costlier
        return z

    return step


def loop_of(profile: Profile, schedule: Schedule, plant: Plant) -> LoopInputs:
    """The fixed-gain loop with ideal sensors on `plant`, as `replay()` builds it: from
    rest on the path's first point, the same bounds, the profile's computation delay
    (the settings' plant and load are not read: the plant is given)."""
    return loop_inputs(profile, schedule, ReplaySettings(ideal_sensors=True), plant)


def closed_loop(profile: Profile, schedule: Schedule, plant: Plant, step: SampleStep) -> RunResult:
    """The engine's fixed-gain loop with ideal sensors on `plant` (`loop_of`), the plant
    advanced across each sample by `step`."""
    return run(loop_of(profile, schedule, plant), step)


def deviation(e: Array, reference: Array) -> Array:
    """Per axis (3,): RMS(e − e_ref) / RMS(e_ref), tracking errors (K, 3)."""
    return np.asarray(rms(e - reference) / rms(reference))


@dataclass(frozen=True)
class Rung:
    """One setting's outcome on the ladder's samples: integrator seconds per sample, ż
    evaluations and Jacobians per sample, the worst axis's deviation from the reference,
    and what stopped it ("diverged", "stalled"; "" if it ran through)."""

    setting: Setting
    cost: float
    evaluations: float
    jacobians: float
    deviation: float | None
    stopped: str = ""

    @property
    def passed(self) -> bool:
        """Ran through within 1 % of the reference on every axis."""
        return not self.stopped and self.deviation is not None and self.deviation <= WITHIN


def try_setting(
    profile: Profile,
    head: Schedule,
    plant: Plant,
    rhs: TabulatedRhs,
    setting: Setting,
    reference: Array | None = None,
    keep: int = 0,
    give_up: float = math.inf,
) -> tuple[Rung, RunResult | None, Meter]:
    """Run the loop on `head` with one integrator setting: its rung (against `reference`,
    the tight run's true tracking error (K, 3), if given), the run (None if it stopped early)
    and its meter (the first `keep` states); given up once it has cost `give_up` s."""
    meter = Meter(keep=keep)
    rhs.evaluations[:] = [0, 0]
    inputs = loop_of(profile, head, plant)
    result: RunResult | None = None
    stopped, off = "", None
    step = scipy_step(rhs, setting, inputs.sample_time, inputs.delay, meter, give_up)
    try:
        with np.errstate(all="ignore"):  # a setting that blows up is reported as diverged
            result = run(inputs, step)
    except Stalled:
        stopped = "stalled"
    except Costlier:
        stopped = "costlier"
    finally:
        rhs.budget[0] = math.inf
    if result is not None and result.divergence is not None:
        stopped = "diverged"
    if result is not None and not stopped and reference is not None:
        off = float(deviation(result.e_true, reference).max())
    samples = max(meter.samples, 1)
    rung = Rung(
        setting,
        meter.seconds / samples,
        rhs.evaluations[0] / samples,
        rhs.evaluations[1] / samples,
        off,
        stopped,
    )
    return rung, result, meter


def ladder(
    profile: Profile,
    head: Schedule,
    plant: Plant,
    rhs: TabulatedRhs,
    reference: Array,
    methods: Sequence[str],
    full: bool,
) -> list[Rung]:
    """Every method down its ladder of settings, each rung printed as it is measured.
    Unless `full`: a method stops at its first passing setting (the tighter ones only
    cost more); a setting is given up once it has cost `GIVE_UP` × what the cheapest
    passing one of its family (solve_ivp's methods, odeint) cost for all of the samples,
    and a method once every atol of one rtol was given up so."""
    rungs: list[Rung] = []
    for method in methods:
        costlier: dict[float, int] = {}
        for rtol, atol in LADDER[method]:
            best = None if full else cheapest(rungs, method == "odeint")
            give_up = math.inf if best is None else GIVE_UP * best.cost * head.t.shape[0]
            setting = Setting(method, rtol, atol)
            rung = try_setting(profile, head, plant, rhs, setting, reference, give_up=give_up)[0]
            rungs.append(rung)
            print(rung_line(rung), flush=True)
            costlier[rtol] = costlier.get(rtol, 0) + (rung.stopped == "costlier")
            if not full and (rung.passed or costlier[rtol] == len(ATOL_FACTORS)):
                break
    return rungs


def rung_line(rung: Rung) -> str:
    """One row of the ladder's table."""
    off = rung.stopped or f"{rung.deviation:.3%}"
    mark = "  within 1 %" if rung.passed else ""
    s = rung.setting
    return (
        f"  {s.method:<7}{s.rtol:>8.0e}{s.atol:>8.0e}{rung.cost * 1e3:>10.3f}"
        f"{rung.evaluations:>9.1f}{rung.jacobians:>9.2f}{off:>10}{mark}"
    )


def cheapest(rungs: Sequence[Rung], odeint: bool) -> Rung | None:
    """The cheapest passing rung of odeint's, or of solve_ivp's methods."""
    passing = [r for r in rungs if r.passed and (r.setting.method == "odeint") == odeint]
    return min(passing, key=lambda r: r.cost, default=None)


def finalists(rungs: Sequence[Rung]) -> list[Rung]:
    """The cheapest passing rung of each method, those within `FINALIST_FACTOR` × the
    cheapest of their family (solve_ivp's methods, odeint)."""
    best: dict[str, Rung] = {}
    for r in rungs:
        if r.passed and (r.setting.method not in best or r.cost < best[r.setting.method].cost):
            best[r.setting.method] = r
    out = []
    for r in best.values():
        leader = cheapest(rungs, r.setting.method == "odeint")
        if leader is not None and r.cost <= FINALIST_FACTOR * leader.cost:
            out.append(r)
    return out
