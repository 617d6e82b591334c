"""Sweeps: many replays of the same robot over a grid of settings (and seeded random
samples of some), one table row per run (numbers only, no I/O).

A sweep spec lists, per setting, the values to take (`SweepGrid`); `random` draws `count`
points uniformly from ranges of settings the grid does not list. The runs are the
Cartesian product, in the order of `SETTINGS` (the first varies slowest), crossed with
the random points; run k is the k-th of that order, whatever executes it. A row holds the
run's settings and, of its last replay, per axis the RMS, max |e| and last-wave RMS of
e = q_d − q (rad, m, rad), per motor the RMS and peak of the applied voltage (V) and the
share of samples the amplifier clipped, the payload the run ended with (kg), and whether
it diverged (or failed: no replay could be made, e.g. a feedforward beyond the motors).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtcli.core.limits import (
    MAX_GENERATIONS,
    MAX_SEED,
    MAX_SWEEP_RUNS,
    MAX_SWEEP_VALUES,
    MAX_UPDATE_EVERY,
)
from rtcli.core.profile import ADAPTATION_STRUCTURES
from rtcli.core.study.statistics import rms, span_rms

AXES = ("turntable", "arm", "rotation_motor")
"""Axes in the order reports show them; the control model's columns are [φm, φ, x]."""
MOTORS = ("rotation_motor", "arm_motor")
_AXIS_COLUMN = {"rotation_motor": 0, "turntable": 1, "arm": 2}
MODEL_ERROR_RANGE = (-0.9, 1.0)
"""The control model's relative error F that a feedforward may assume."""


@dataclass(frozen=True)
class RandomSamples:
    """`count` points drawn uniformly (numpy's PCG64 seeded with `seed`) from the
    [low, high] range of each setting given: load, model_error, model_load (kg, 1, kg)
    and adaptation_scale."""

    count: int
    seed: int = 0
    load: tuple[float, float] | None = None
    model_error: tuple[float, float] | None = None
    model_load: tuple[float, float] | None = None
    adaptation_scale: tuple[float, float] | None = None

    def ranges(self) -> dict[str, tuple[float, float]]:
        """The settings drawn and their ranges, in `SETTINGS` order."""
        return {
            name: value for name in RANDOM_SETTINGS if (value := getattr(self, name)) is not None
        }


@dataclass(frozen=True)
class SweepGrid:
    """The values each setting takes (a list each; left out: the default shown).

    path: trajectory specs (a shipped one by its name) or rtcli files with a path, their
    feedforward computed per run; load, model_load: kg; model_error: F (the control
    model's parameters × (1 + F)); plant: simulation or extended; feedforward: the stored
    voltages applied (false: PD alone); adaptive: MRAC on-line; structure,
    adaptation_scale, update_every: the adaptation's (default: the profile's); seed: the
    tachogenerators' noise; generations: successive replays, each from the last one's
    voltages and parameters (the row is the last one's).
    """

    path: tuple[str, ...] = ("four-waves.yaml",)
    model_error: tuple[float, ...] = (0.0,)
    model_load: tuple[float, ...] = (0.0,)
    plant: tuple[str, ...] = ("simulation",)
    load: tuple[float, ...] = (0.0,)
    feedforward: tuple[bool, ...] = (True,)
    adaptive: tuple[bool, ...] = (False,)
    structure: tuple[str, ...] | None = None
    adaptation_scale: tuple[float, ...] | None = None
    update_every: tuple[int, ...] | None = None
    seed: tuple[int, ...] = (0,)
    generations: tuple[int, ...] = (1,)


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: what it is for (`description`), the grid, optional random samples."""

    description: str = ""
    grid: SweepGrid = SweepGrid()
    random: RandomSamples | None = None


SETTINGS = tuple(f.name for f in fields(SweepGrid))
"""The settings of a run, in the order the grid expands them (the first varies slowest:
runs of one path and control model are neighbours, and share their feedforward; then
those of one plant and load, which share its step tables)."""
RANDOM_SETTINGS = ("load", "model_error", "model_load", "adaptation_scale")


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its number (from 0) and settings (the profile's defaults
    filled in)."""

    index: int
    path: str
    model_error: float
    model_load: float
    plant: str
    load: float
    feedforward: bool
    adaptive: bool
    structure: str
    adaptation_scale: float
    update_every: int
    seed: int
    generations: int

    @property
    def control_model(self) -> tuple[str, float, float]:
        """What its stored voltages depend on: the path and the control model."""
        return (self.path, self.model_error, self.model_load)


@dataclass(frozen=True)
class Defaults:
    """The profile's adaptation settings and limits a sweep needs."""

    max_load: float
    structure: str
    adaptation_scale: float
    update_every: int


def sweep_problems(spec: SweepSpec, defaults: Defaults) -> list[tuple[str, str]]:
    """Every problem of a spec as (key path, message): values out of range, settings both
    in the grid and drawn at random, too many runs. Empty when it can run."""
    from rtcli.core.control.replay import PLANTS

    problems: list[tuple[str, str]] = []
    grid = spec.grid

    def check(name: str, ok: Any, expected: str, values: Sequence[Any] | None) -> None:
        if values is None:
            return
        if not values:
            problems.append((f"grid.{name}", "empty: expected at least one value"))
        if len(values) > MAX_SWEEP_VALUES:
            problems.append(
                (f"grid.{name}", f"{len(values):,} values: more than MAX_SWEEP_VALUES = "
                 f"{MAX_SWEEP_VALUES:,} (rtcli/core/limits.py)")
            )  # fmt: skip
            return
        for i, v in enumerate(values):
            if not ok(v):
                problems.append((f"grid.{name}[{i}]", f"{v!r}: expected {expected}"))

    load_text = f"0 to {defaults.max_load:g} kg (the arm's maximum load)"
    check("path", lambda v: bool(v.strip()), "a spec or a file", grid.path)
    check("load", lambda v: 0.0 <= v <= defaults.max_load, load_text, grid.load)
    lo, hi = MODEL_ERROR_RANGE
    check("model_error", lambda v: lo <= v <= hi, f"{lo:g} to {hi:g}", grid.model_error)
    check("model_load", lambda v: 0.0 <= v <= defaults.max_load, load_text, grid.model_load)
    check("plant", lambda v: v in PLANTS, f"one of {', '.join(PLANTS)}", grid.plant)
    check("feedforward", lambda v: True, "", grid.feedforward)
    check("adaptive", lambda v: True, "", grid.adaptive)
    structures = ", ".join(ADAPTATION_STRUCTURES)
    check("structure", lambda v: v in ADAPTATION_STRUCTURES, f"one of {structures}",
          grid.structure)  # fmt: skip
    check("adaptation_scale", lambda v: v > 0.0, "a number > 0", grid.adaptation_scale)
    check("update_every", lambda v: 1 <= v <= MAX_UPDATE_EVERY,
          f"an integer from 1 to {MAX_UPDATE_EVERY:,}", grid.update_every)  # fmt: skip
    check("seed", lambda v: 0 <= v <= MAX_SEED, f"an integer from 0 to {MAX_SEED:,}", grid.seed)
    check("generations", lambda v: 1 <= v <= MAX_GENERATIONS,
          f"an integer from 1 to {MAX_GENERATIONS:,}", grid.generations)  # fmt: skip
    if spec.random is not None:
        problems += _random_problems(spec.random, grid, defaults)
    if not problems and run_count(spec, defaults) > MAX_SWEEP_RUNS:
        problems.append(
            ("grid", f"{run_count(spec, defaults):,} runs: more than MAX_SWEEP_RUNS = "
             f"{MAX_SWEEP_RUNS:,} (rtcli/core/limits.py); split the sweep")
        )  # fmt: skip
    return problems


def _random_problems(
    random: RandomSamples, grid: SweepGrid, defaults: Defaults
) -> list[tuple[str, str]]:
    problems = []
    if not 1 <= random.count <= MAX_SWEEP_VALUES:
        problems.append(("random.count", f"{random.count}: expected 1 to {MAX_SWEEP_VALUES:,}"))
    if random.seed < 0:
        problems.append(("random.seed", f"{random.seed}: expected an integer >= 0"))
    ranges = random.ranges()
    if not ranges:
        problems.append(("random", f"draws nothing: give a range of {', '.join(RANDOM_SETTINGS)}"))
    bounds = {
        "load": (0.0, defaults.max_load),
        "model_error": MODEL_ERROR_RANGE,
        "model_load": (0.0, defaults.max_load),
        "adaptation_scale": (0.0, math.inf),
    }
    listed = _listed(grid)
    for name, (low, high) in ranges.items():
        floor, ceiling = bounds[name]
        positive = name == "adaptation_scale"
        if not floor <= low <= high <= ceiling or (positive and low <= 0.0):
            within = f"[{floor:g}, {ceiling:g}]" + (", low > 0" if positive else "")
            problems.append((f"random.{name}", f"[{low:g}, {high:g}]: expected low <= high "
                             f"within {within}"))  # fmt: skip
        if name in listed:
            problems.append((f"random.{name}", f"also listed in grid.{name}: a setting is "
                             "either on the grid or drawn at random"))  # fmt: skip
    return problems


def _listed(grid: SweepGrid) -> set[str]:
    """The settings the grid lists (their default is a one-value list)."""
    default = SweepGrid()
    return {name for name in SETTINGS if getattr(grid, name) != getattr(default, name)}


def _axes(grid: SweepGrid, defaults: Defaults) -> dict[str, tuple[Any, ...]]:
    """Each setting's values, the profile's defaults filled in."""
    fill = {
        "structure": (defaults.structure,),
        "adaptation_scale": (defaults.adaptation_scale,),
        "update_every": (defaults.update_every,),
    }
    return {name: getattr(grid, name) or fill[name] for name in SETTINGS}


def run_count(spec: SweepSpec, defaults: Defaults) -> int:
    """Runs of a (valid) sweep."""
    points = spec.random.count if spec.random is not None else 1
    return points * math.prod(len(v) for v in _axes(spec.grid, defaults).values())


def expand(spec: SweepSpec, defaults: Defaults) -> tuple[SweepRun, ...]:
    """The runs of a valid sweep (see `sweep_problems`), numbered in order."""
    axes = _axes(spec.grid, defaults)
    drawn = _random_points(spec.random)
    runs: list[SweepRun] = []
    for values in itertools.product(*axes.values()):
        settings = dict(zip(SETTINGS, values, strict=True))
        for point in drawn:
            runs.append(SweepRun(len(runs), **(settings | point)))
    return tuple(runs)


def _random_points(random: RandomSamples | None) -> list[dict[str, float]]:
    if random is None:
        return [{}]
    rng = np.random.default_rng(random.seed)
    ranges = random.ranges()
    draws = {name: rng.uniform(low, high, random.count) for name, (low, high) in ranges.items()}
    return [{name: float(d[k]) for name, d in draws.items()} for k in range(random.count)]


# --- the table --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Column:
    """A column of the sweep table: its name, kind (uint32, uint64, float64, bool or
    string), unit and what it is."""

    name: str
    kind: str
    unit: str
    doc: str


def _per(prefix: str, names: Sequence[str], kind: str, unit: Mapping[str, str], doc: str
         ) -> list[Column]:  # fmt: skip
    return [Column(f"{prefix}_{n}", kind, unit[n], doc.format(n.replace("_", " "))) for n in names]


_ERROR_UNITS = {"turntable": "rad", "arm": "m", "rotation_motor": "rad"}
_VOLTS = {"rotation_motor": "V", "arm_motor": "V"}
_SHARE = {"rotation_motor": "1", "arm_motor": "1"}

COLUMNS: tuple[Column, ...] = (
    Column("index", "uint32", "", "the run's number, from 0, in the sweep's order"),
    Column("path", "string", "", "the path: a trajectory spec's name or a file"),
    Column("model_error", "float64", "1", "the control model's parameters x (1 + F)"),
    Column("model_load", "float64", "kg", "the payload the control model assumes"),
    Column("plant", "string", "", "simulation (5 DOF) or extended (11 DOF)"),
    Column("load", "float64", "kg", "the real payload at the arm's tip"),
    Column("feedforward", "bool", "", "the stored voltages applied (false: PD alone)"),
    Column("adaptive", "bool", "", "the control parameters adapted on-line (MRAC)"),
    Column("structure", "string", "", "the adaptation structure: payload or paper"),
    Column("adaptation_scale", "float64", "1", "every adaptation gain x this"),
    Column("update_every", "uint32", "samples", "samples between parameter updates"),
    Column("seed", "uint64", "", "the seed of the tachogenerators' noise"),
    Column("generations", "uint32", "", "successive replays asked for"),
    Column("generation", "uint32", "", "the replay the figures are of (the last one run)"),
    Column("outcome", "string", "", "ok, diverged or failed (no replay could be made)"),
    Column("reason", "string", "", "why it diverged or failed; empty when ok"),
    Column("diverged_time", "float64", "s", "when it diverged; NaN when it did not"),
    Column("samples", "uint32", "", "samples the last replay ran"),
    *_per("rms", AXES, "float64", _ERROR_UNITS, "RMS of the {} error"),
    *_per("max_abs", AXES, "float64", _ERROR_UNITS, "largest |e| of the {}"),
    *_per("last_wave_rms", AXES, "float64", _ERROR_UNITS, "RMS of the {} error in the last wave"),
    *_per("effort", MOTORS, "float64", _VOLTS, "RMS of the {}'s applied voltage"),
    *_per("peak", MOTORS, "float64", _VOLTS, "largest |applied voltage| of the {}"),
    *_per("saturation", MOTORS, "float64", _SHARE, "share of samples the {}'s amplifier clipped"),
    Column(
        "payload", "float64", "kg", "the payload the run ended with (identified, or the model's)"
    ),
)
"""The sweep table's columns, in order (the MCAP message's fields, the CSV's header)."""
COLUMN_NAMES = tuple(c.name for c in COLUMNS)
OUTCOMES = ("ok", "diverged", "failed", "drifted")
"""A row's states: replayed to the end; stopped as diverged (its figures of the samples
before); no replay could be made (NaN figures); replayed to the end, but its error drifted
up over its generations beyond `rtcli.api.replaying.DRIFT` × its best (its figures those
of the last replay, the reason says by how much). A new state is one more name here and a
case of `outcome_state`: the file's reader, the counts and the reports take it from this
tuple."""

Row = tuple[Any, ...]
"""One run's values in `COLUMNS` order (int, float, bool, str)."""


@dataclass(frozen=True)
class Outcome:
    """What a run's last replay measured: t (K,), e (K, 3) of [φm, φ, x], the applied and
    commanded voltages (K, 2), the path's waves (W, 2) s, the final payload (kg), and
    where it diverged (time s, reason) if it did."""

    generation: int
    t: NDArray[np.float64]
    e: NDArray[np.float64]
    u_applied: NDArray[np.float64]
    u_command: NDArray[np.float64]
    waves: NDArray[np.float64]
    payload: float
    diverged: tuple[float, str] | None = None
    drifted: str | None = None


def row_of(run: SweepRun, outcome: Outcome) -> Row:
    """The table row of a run that replayed: its figures computed as `rtcli report`
    computes them (to the last bit), without the ones a row does not hold."""
    t, e, u = outcome.t, outcome.e, outcome.u_applied
    columns = [_AXIS_COLUMN[a] for a in AXES]
    nan3: tuple[float, ...] = (math.nan,) * 3
    nan2: tuple[float, ...] = (math.nan,) * 2
    rms_, max_abs, effort, peak, saturation = nan3, nan3, nan2, nan2, nan2
    if t.shape[0]:
        rms_ = tuple(float(rms(e[:, c : c + 1])[0]) for c in columns)
        max_abs = tuple(float(np.max(np.abs(e[:, c]))) for c in columns)
        effort = tuple(float(rms(u[:, m : m + 1])[0]) for m in range(2))
        peak = tuple(float(np.max(np.abs(u[:, m]))) for m in range(2))
        saturation = tuple(float(v) for v in np.mean(u != outcome.u_command, axis=0))
    last = nan3
    if outcome.waves.shape[0]:
        wave = span_rms(t, e, outcome.waves[-1:])[0]
        last = tuple(float(wave[c]) for c in columns)
    status, reason, when = outcome_state(outcome)
    return (
        *_settings(run), outcome.generation, status, reason, float(when), int(t.shape[0]),
        *rms_, *max_abs, *last, *effort, *peak, *saturation, float(outcome.payload),
    )  # fmt: skip


def outcome_state(outcome: Outcome) -> tuple[str, str, float]:
    """A replayed run's state (one of `OUTCOMES`), why (empty when ok), and when it
    diverged (s; NaN when it did not)."""
    if outcome.diverged is not None:
        when, reason = outcome.diverged
        return "diverged", reason, float(when)
    if outcome.drifted is not None:
        return "drifted", outcome.drifted, math.nan
    return "ok", "", math.nan


def failed_row(run: SweepRun, reason: str) -> Row:
    """The row of a run that could not be made: its settings and NaN figures."""
    figures = len(COLUMNS) - COLUMN_NAMES.index("rms_turntable")
    return (*_settings(run), 0, "failed", reason, math.nan, 0, *([math.nan] * figures))


def _settings(run: SweepRun) -> tuple[Any, ...]:
    return (run.index, *(getattr(run, name) for name in SETTINGS))


@dataclass(frozen=True)
class SweepTable:
    """The rows of a sweep, by run index."""

    rows: tuple[Row, ...]

    def column(self, name: str) -> NDArray[Any]:
        """One column (N,): float64, uint32 as int64, uint64, bool, or str objects."""
        i = COLUMN_NAMES.index(name)
        kind = COLUMNS[i].kind
        values = [row[i] for row in self.rows]
        dtypes = {"float64": np.float64, "uint32": np.int64, "uint64": np.uint64, "bool": bool}
        dtype: Any = dtypes.get(kind, object)
        return np.array(values, dtype=dtype)

    def records(self) -> Iterator[dict[str, Any]]:
        """Each row as {column: value}."""
        for row in self.rows:
            yield dict(zip(COLUMN_NAMES, row, strict=True))

    def counts(self) -> dict[str, int]:
        """Runs per outcome."""
        outcomes = self.column("outcome")
        return {o: int(np.sum(outcomes == o)) for o in OUTCOMES}

    def extreme(self, axis: str, worst: bool) -> Row | None:
        """The run of largest (`worst`) or smallest RMS error on `axis` among those that
        replayed to the end (a diverged or failed run is worse than any, and listed
        apart); None if none did."""
        rms = self.column(f"rms_{axis}")
        ok = (self.column("outcome") == "ok") & np.isfinite(rms)
        if not ok.any():
            return None
        candidates = np.flatnonzero(ok)
        pick = np.argmax(rms[ok]) if worst else np.argmin(rms[ok])
        return self.rows[int(candidates[pick])]
