"""Replay speed and accuracy against the fastest fair competitors, side by side in one run.

For the paper's four-wave path (23.8 s, 3,401 samples, 50 kg, fixed gains) on the 5-DOF
simulation plant and the 11-DOF extended plant:

1. The engine: `replay()` with the plant and its step tables cached (what a sweep pays
   per run; the C loop, exponential integrator), fixed gains and adaptive; median and
   minimum of `--repeats`, and the real-time factor.
2. The honest integrator baseline: the same closed loop (`closed_loop.run`, fixed gains,
   ideal sensors) with the plant integrated by scipy, restarted at every sample
   (zero-order hold of the voltage). Its right-hand side is tabulated over the arm
   position x as the engine's own step tables are (every 1 mm, the parabola through the
   nearest three points in between: no Guyan reduction per call), checked against the
   exact one (`plant.state_derivative`); its Jacobian is given (checked against central
   differences). `solve_ivp`'s LSODA, Radau, BDF, RK23 and DOP853 and `odeint` (LSODA in
   Fortran) go down a ladder of settings, rtol from 0.1 to 1e-6, each with atol = rtol,
   rtol/1e3 and rtol/1e6; a method stops at its first setting within 1 % of the tight
   reference (DOP853, rtol = atol = 1e-10, on the same right-hand side), the tighter ones
   only costing more; a solve_ivp setting is given up ("costlier") once it has cost 1.5×
   what the cheapest passing solve_ivp setting so far cost for all of the samples, and a
   method once all three atol of one rtol were given up (`--full-ladder` runs every
   setting through). A setting that needs more than 5,000
   evaluations in one sample counts as stalled. Error measure: per axis (rotation
   motor, turntable, arm), the RMS over the samples of the tracking error's difference
   from the reference's, relative to the reference's RMS tracking error; a setting's
   figure is its worst axis. Cost: wall time inside the integrator per sample (the
   controller's Python left out, in scipy's favour), on the first `--samples` of the
   path. Each method's passing setting within 2× of its family's cheapest is then timed
   again `--baseline-repeats` times, in turn with the engine's replay of the whole path
   (medians), and the ratio is its cost per sample × the path's samples over the
   engine's time.
3. What a user might write instead: the loop frozen (linearised) at one arm position
   (the middle of the path's stroke: the plant's linear part, no Coulomb friction, no
   Coriolis or centrifugal terms, J2 and the spindle fixed, no saturation), discretised
   with zero-order hold (`scipy.signal.cont2discrete`) and simulated by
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
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.signal
from threadpoolctl import threadpool_limits

import rtcli
from rtcli.core.control.closed_loop import Bounds, RunResult, Schedule, run
from rtcli.core.control.replay import (
    MAX_ERROR,
    STROKE_OVERRUN,
    ReplaySettings,
    plant_of,
    replay,
    sensors_of,
)
from rtcli.core.control.seraji import feedback_effort
from rtcli.core.mechanics.plant import Plant, linear_part, state_derivative
from rtcli.core.mechanics.robot_model import rigid_positions
from rtcli.core.profile import Profile
from rtcli.core.study.statistics import rms

Array = np.ndarray
LOAD = 50.0
"""Payload of every run, kg."""
TABLE_SPACING = 1e-3
"""Spacing of the tabulated right-hand side over x, m."""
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
PLANT_NAMES = {"simulation": "5-DOF", "extended": "11-DOF"}


# --------------------------------------------------------------------- the tabulated plant


class Stalled(Exception):
    """An integrator took more than `MAX_EVALUATIONS` evaluations of ż for one sample."""


class Costlier(Exception):
    """A setting has already cost `GIVE_UP` × what the cheapest passing one of its family
    cost for all of the samples: it cannot be the cheapest."""


@dataclass(frozen=True)
class TabulatedRhs:
    """ż = f(z, u) of a plant, its x-dependent matrices tabulated every `spacing` m from
    `x0` and interpolated by the parabola through the nearest three grid points (the error
    is third order in the spacing); z = [q, q̇, i] (s = 2n + 2).

    A table (2n + s, C) has two stages. Rows 0 … 2n (first s columns): y = [M' q̇, K' q]
    from z. Rows 2n … 2n + s: ż = T w for w = [z (s), u (2), ẋ M' q̇ (n),
    ½ (q̇ᵀ M' q̇ − qᵀ K' q) (1), tanh(d_j · q̇ / v_j) (f)], C = s + 3 + n + f: the linear
    part M⁻¹[−K, −D, G Kt] and the motors' rows, −M⁻¹ on the Coriolis term, M⁻¹ e_x on the
    centrifugal and stiffness-gradient term, −M⁻¹ dᵀ F_c on the Coulomb friction.
    `tables` (G, 3, 2n + s, C) holds at each grid point the table, its derivative in x
    (per m) and half its second derivative (per m²); `scaled_directions` (f, n) is
    d_j / v_j (1/(m/s) or 1/(rad/s))."""

    n: int
    xi: int
    x0: float
    spacing: float
    tables: Array
    scaled_directions: Array
    evaluations: list[int] = field(default_factory=lambda: [0, 0])
    budget: list[float] = field(default_factory=lambda: [math.inf])
    """Evaluations of ż after which `Stalled` is raised (set per sample by the step)."""
    w: Array = field(default_factory=lambda: np.zeros(0))
    """The second stage's input, filled at each evaluation (C,)."""

    @property
    def s(self) -> int:
        """State size 2n + 2."""
        return 2 * self.n + 2

    def _at(self, x: float) -> tuple[Array, Array, float]:
        """The table's (value, derivative, half second derivative) at the grid point
        nearest to x (clamped to the grid's inner points) and x's distance from it, m."""
        j = min(max(round((x - self.x0) / self.spacing), 1), self.tables.shape[0] - 2)
        node = self.tables[j]
        return node, node[1], x - (self.x0 + j * self.spacing)

    def _table(self, x: float) -> Array:
        """The table at x (2n + s, C)."""
        node, d1, dx = self._at(x)
        return np.asarray(node[0] + dx * (d1 + dx * node[2]))

    def _inputs(self, T: Array, z: Array, u: Array) -> tuple[Array, Array]:
        """w (C,) of the second stage (in `self.w`), and y = [M' q̇, K' q] (2n,)."""
        n, s, w = self.n, self.s, self.w
        y = T[: 2 * n, :s] @ z
        q, dq = z[:n], z[n : 2 * n]
        w[:s] = z
        w[s : s + 2] = u
        np.multiply(dq[self.xi], y[:n], out=w[s + 2 : s + 2 + n])
        w[s + 2 + n] = 0.5 * (dq @ y[:n] - q @ y[n:])
        np.tanh(self.scaled_directions @ dq, out=w[s + 3 + n :])
        return w, y

    def __call__(self, z: Array, u: Array) -> Array:
        """ż (s,) at state z (s,) with voltages u (2,) V."""
        self.evaluations[0] += 1
        if self.evaluations[0] > self.budget[0]:
            raise Stalled
        T = self._table(float(z[self.xi]))
        w, _ = self._inputs(T, z, u)
        return np.asarray(T[2 * self.n :] @ w)

    def jacobian(self, z: Array) -> Array:
        """∂ż/∂z (s, s) of the interpolated right-hand side."""
        self.evaluations[1] += 1
        n, s, xi = self.n, self.s, self.xi
        node, d1, dx = self._at(float(z[xi]))
        T, S = node[0] + dx * (d1 + dx * node[2]), d1 + 2.0 * dx * node[2]
        w, y = self._inputs(T, z, np.zeros(2))
        q, dq = z[:n], z[n : 2 * n]
        stage = T[2 * n :]
        acc = stage[n : 2 * n]  # the accelerations' rows
        minv, m_x, friction = -acc[:, s + 2 : s + 2 + n], acc[:, s + 2 + n], -acc[:, s + 3 + n :]
        J = stage[:, :s].copy()
        J[n : 2 * n, :n] -= np.outer(m_x, y[n:])
        sech2 = 1.0 - w[s + 3 + n :] ** 2
        J[n : 2 * n, n : 2 * n] += (
            -dq[xi] * (minv @ T[:n, n : 2 * n])
            + np.outer(m_x, y[:n])
            - friction @ (sech2[:, None] * self.scaled_directions)
        )
        J[n : 2 * n, n + xi] -= minv @ y[:n]
        # the column of x also holds how the table itself changes with x
        ys = S[: 2 * n, :s] @ z
        moved = np.concatenate((dq[xi] * ys[:n], (0.5 * (dq @ ys[:n] - q @ ys[n:]),)))
        J[:, xi] += S[2 * n :] @ w + stage[:, s + 2 : s + 3 + n] @ moved
        return J


def tabulate(
    plant: Plant, x_lo: float, x_hi: float, spacing: float = TABLE_SPACING
) -> TabulatedRhs:
    """The plant's right-hand side tabulated over [x_lo, x_hi] (m), every `spacing` m:
    one stacked evaluation of the (Guyan-reduced) model's matrices, then no reduction."""
    model, motors = plant.model, plant.motors
    n, s = plant.n, plant.state_size
    if not np.all(model.friction_velocities > 0.0):
        raise ValueError("the tabulated right-hand side needs smoothed Coulomb friction")
    directions, levels = np.asarray(model.friction_directions), np.asarray(model.friction_levels)
    grid = x_lo - spacing + spacing * np.arange(math.ceil((x_hi - x_lo) / spacing) + 3)
    m = model.matrices(grid)
    minv = np.linalg.inv(m.mass)
    torque = np.broadcast_to(model.input_matrix * motors.torque_constant, (grid.size, n, 2))
    values = np.zeros((grid.size, 2 * n + s, s + 3 + n + directions.shape[0]))
    values[:, :n, n : 2 * n] = m.mass_dx
    values[:, n : 2 * n, :n] = m.stiffness_dx
    stage = values[:, 2 * n :]
    stage[:, :n, n : 2 * n] = np.eye(n)
    acc = stage[:, n : 2 * n]
    acc[:, :, :s] = minv @ np.concatenate([-m.stiffness, -m.damping, torque], axis=2)
    acc[:, :, s + 2 : s + 2 + n] = -minv
    acc[:, :, s + 2 + n] = minv[:, :, model.x_index]
    acc[:, :, s + 3 + n :] = -minv @ (directions.T * levels)
    A, _ = linear_part(plant, model.matrices(0.0))  # the motor rows do not depend on x
    stage[:, 2 * n :, :s] = A[2 * n :]
    stage[:, 2 * n :, s : s + 2] = np.diag(1.0 / motors.inductance)
    tables = np.zeros((grid.size, 3, *values.shape[1:]))
    tables[:, 0] = values
    tables[1:-1, 1] = (values[2:] - values[:-2]) / (2.0 * spacing)
    tables[1:-1, 2] = (values[2:] - 2.0 * values[1:-1] + values[:-2]) / (2.0 * spacing**2)
    return TabulatedRhs(
        n=n,
        xi=model.x_index,
        x0=float(grid[0]),
        spacing=spacing,
        tables=tables,
        scaled_directions=directions / np.asarray(model.friction_velocities)[:, None],
        w=np.zeros(values.shape[2]),
    )


def rhs_difference(plant: Plant, rhs: TabulatedRhs, states: Array, inputs: Array) -> float:
    """Largest difference of the tabulated ż from the exact one over the states (K, s)
    and voltages (K, 2), per component relative to that component's largest |ż|."""
    exact = np.array([state_derivative(plant, z, u) for z, u in zip(states, inputs, strict=True)])
    tabulated = np.array([rhs(z, u) for z, u in zip(states, inputs, strict=True)])
    scale = np.abs(exact).max(axis=0)
    scale[scale == 0.0] = 1.0
    return float((np.abs(tabulated - exact) / scale).max())


def jacobian_difference(rhs: TabulatedRhs, states: Array, inputs: Array) -> float:
    """Largest difference of the analytic Jacobian from central differences over the
    states, relative to the largest entry of its row."""
    worst = 0.0
    for z, u in zip(states, inputs, strict=True):
        J = rhs.jacobian(z)
        steps = 1e-5 * np.maximum(np.abs(z), 1e-3)
        numeric = np.empty_like(J)
        for i, h in enumerate(steps):
            dz = np.zeros_like(z)
            dz[i] = h
            numeric[:, i] = (rhs(z + dz, u) - rhs(z - dz, u)) / (2 * h)
        scale = np.maximum(np.abs(numeric).max(axis=1, keepdims=True), 1e-12)
        worst = max(worst, float((np.abs(J - numeric) / scale).max()))
    return worst


# ------------------------------------------------------------------ integrator steps


@dataclass
class Meter:
    """Wall time spent integrating (s) and the samples, recorded states z (s,) and
    voltages u (2,) of each step (the first `keep`)."""

    seconds: float = 0.0
    samples: int = 0
    keep: int = 0
    states: list[Array] = field(default_factory=list)
    inputs: list[Array] = field(default_factory=list)

    def add(self, seconds: float, z: Array, u: Array) -> None:
        """Record one step."""
        self.seconds += seconds
        self.samples += 1
        if len(self.states) < self.keep:
            self.states.append(z.copy())
            self.inputs.append(u.copy())


Step = Callable[[Array, Array], Array]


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
    rhs: TabulatedRhs, setting: Setting, h: float, meter: Meter, give_up: float = math.inf
) -> Step:
    """One sample h (s) of the plant by `solve_ivp` or `odeint`, restarted from z with u
    held; the Jacobian given to the methods that take one. Raises `Stalled` beyond
    `MAX_EVALUATIONS` evaluations of ż in the sample, `Costlier` once the meter's
    seconds pass `give_up`."""
    method, rtol, atol = setting.method, setting.rtol, setting.atol
    options: dict[str, Any] = {}
    if method in IMPLICIT:
        options["jac"] = lambda _t, y: rhs.jacobian(y)

    def step(z: Array, u: Array) -> Array:
        start = time.perf_counter()
        rhs.budget[0] = rhs.evaluations[0] + MAX_EVALUATIONS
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
            y = y[-1]
        else:
            sol = scipy.integrate.solve_ivp(
                lambda _t, y: rhs(y, u),
                (0.0, h),
                z,
                method=method,
                rtol=rtol,
                atol=atol,
                **options,
            )
            y = sol.y[:, -1]
        meter.add(time.perf_counter() - start, z, u)
        if meter.seconds > give_up:
            raise Costlier
        return np.asarray(y, dtype=np.float64)

    return step


def closed_loop(profile: Profile, schedule: Schedule, plant: Plant, step: Step) -> RunResult:
    """The fixed-gain loop with ideal sensors on `plant`, integrated by `step`, from rest
    on the path's first point (as `replay()` starts it)."""
    z0 = np.zeros(plant.state_size)
    z0[: plant.n] = rigid_positions(
        profile, plant.model.coordinates, float(schedule.q_d[0, 1]), float(schedule.q_d[0, 2])
    )
    arm = profile.arm
    bounds = Bounds(arm.stroke_min - STROKE_OVERRUN, arm.stroke_max + STROKE_OVERRUN, MAX_ERROR)
    sensors = sensors_of(profile, ideal=True)
    return run(plant, step, schedule, None, z0, sensors, bounds, None, np.random.default_rng(0))


def deviation(e: Array, reference: Array) -> Array:
    """Per axis (3,): RMS(e − e_ref) / RMS(e_ref), tracking errors (K, 3)."""
    return np.asarray(rms(e - reference) / rms(reference))


# ----------------------------------------------------------------------------- the ladder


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
    the tight run's tracking error (K, 3), if given), the run (None if it stopped early)
    and its meter (the first `keep` states); given up once it has cost `give_up` s."""
    meter = Meter(keep=keep)
    rhs.evaluations[:] = [0, 0]
    h = float(head.t[1] - head.t[0])
    result: RunResult | None = None
    stopped, off = "", None
    step = scipy_step(rhs, setting, h, meter, give_up)
    try:
        with np.errstate(all="ignore"):  # a setting that blows up is reported as diverged
            result = closed_loop(profile, head, plant, step)
    except Stalled:
        stopped = "stalled"
    except Costlier:
        stopped = "costlier"
    finally:
        rhs.budget[0] = math.inf
    if result is not None and result.divergence is not None:
        stopped = "diverged"
    if result is not None and not stopped and reference is not None:
        off = float(deviation(result.e, reference).max())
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


# ------------------------------------------------------------------- the frozen loop


@dataclass(frozen=True)
class FrozenLoop:
    """ξ⁺ = A ξ + B w, e = C ξ + D w: the sampled PD loop on the plant linearised at one
    arm position; ξ = [z (s), e_{k−1} (3)], w = [u_stored (2) V, q_d (3) of φm, φ, x,
    φ̇m_d (1) rad/s], e (3) the tracking error; ξ0 the state at rest on the path's start."""

    A: Array
    B: Array
    C: Array
    D: Array
    x0: Array
    phi: Array
    gamma: Array

    def inputs(self, schedule: Schedule) -> Array:
        """w (N, 6) along the schedule."""
        return np.column_stack([schedule.u_stored, schedule.q_d, schedule.dq_d[:, 0]])


def frozen_loop(profile: Profile, schedule: Schedule, plant: Plant, x: float) -> FrozenLoop:
    """The fixed-gain loop of `closed_loop.run` (ideal sensors: e = q_d − y; the rotation
    motor's rate from its tacho, the others by backward differences of e) on the plant's
    linear part at arm position x (m), zero-order hold by `scipy.signal.cont2discrete`."""
    n, s, h = plant.n, plant.state_size, float(schedule.t[1] - schedule.t[0])
    A, B = linear_part(plant, plant.model.matrices(x))
    phi, gamma, *_ = scipy.signal.cont2discrete((A, B, np.eye(s), np.zeros((s, 2))), h, "zoh")
    cm = np.zeros((3, s))
    cm[range(3), list(plant.measured)] = 1.0
    speed = np.zeros((1, s))
    speed[0, n : 2 * n] = plant.model.input_matrix[:, 0]
    gains = profile.controller.pd.as_array()
    kp = np.column_stack([feedback_effort(gains, e, np.zeros(3)) for e in np.eye(3)])
    kd = np.column_stack([feedback_effort(gains, np.zeros(3), e) for e in np.eye(3)])
    first, rest = np.eye(3)[:, :1], np.diag([0.0, 1.0, 1.0])  # ė = first·(rate) + rest·Δe/h
    uz = -kp @ cm - kd @ (first @ speed + rest @ cm / h)
    ue = -kd @ rest / h
    uw = np.hstack([np.eye(2), kp + kd @ rest / h, kd @ first])
    pick = np.hstack([np.zeros((3, 2)), np.eye(3), np.zeros((3, 1))])
    z0 = np.zeros(s)
    z0[:n] = rigid_positions(
        profile, plant.model.coordinates, float(schedule.q_d[0, 1]), float(schedule.q_d[0, 2])
    )
    return FrozenLoop(
        A=np.block([[phi + gamma @ uz, gamma @ ue], [-cm, np.zeros((3, 3))]]),
        B=np.vstack([gamma @ uw, pick]),
        C=np.hstack([-cm, np.zeros((3, 3))]),
        D=pick,
        x0=np.concatenate([z0, np.zeros(3)]),
        phi=phi,
        gamma=gamma,
    )


def dlsim_errors(loop: FrozenLoop, schedule: Schedule) -> Array:
    """e (N, 3) of the frozen loop by `scipy.signal.dlsim`."""
    h = float(schedule.t[1] - schedule.t[0])
    _, y, _ = scipy.signal.dlsim(
        (loop.A, loop.B, loop.C, loop.D, h), loop.inputs(schedule), x0=loop.x0
    )
    return np.asarray(y)


def control_errors(loop: FrozenLoop, schedule: Schedule) -> Array:
    """e (N, 3) of the frozen loop by python-control's `forced_response`."""
    import control  # type: ignore[import-untyped]

    h = float(schedule.t[1] - schedule.t[0])
    system = control.ss(loop.A, loop.B, loop.C, loop.D, h)
    response = control.forced_response(system, T=schedule.t, U=loop.inputs(schedule).T, X0=loop.x0)
    return np.asarray(response.outputs).T


def linear_step(loop: FrozenLoop) -> Step:
    """The frozen plant as `closed_loop.run`'s step (z⁺ = Φ z + Γ u): the same loop in the
    engine's own controller, to check the frozen loop's matrices."""
    return lambda z, u: np.asarray(loop.phi @ z + loop.gamma @ u)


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
    """The tight run's tracking error (K, 3), its meter (every state) and the engine's
    worst-axis deviation from it on the same samples."""
    _, result, meter = try_setting(profile, head, plant, rhs, TIGHT, keep=head.t.shape[0])
    assert result is not None and result.divergence is None, "the reference did not run through"
    settings = engine_settings(plant_name(plant), ideal=True)
    engine = replay(profile, head, settings)
    return result.e, meter, float(deviation(engine.e, result.e).max())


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
    print(
        f"  reference: DOP853 rtol = atol = {TIGHT_RTOL:g}, {tight * 1e3:.1f} ms a sample; "
        f"the engine is {engine_off:.3%} off it\n"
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
    engine = replay(profile, schedule, settings).e
    engine_time, _ = median_time(lambda: replay(profile, schedule, settings), repeats)
    same = closed_loop(profile, schedule, plant, linear_step(loop)).e
    print(
        f"\n{PLANT_NAMES[kind]} plant, the loop frozen at x = {x:+.3f} m (its linear part: no "
        "friction, Coriolis, centrifugal\n  or saturation, J2 and the spindle as at x), the "
        "whole path, ideal sensors, against the engine's nonlinear run"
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
