"""Reports and comparisons of sweeps, as `rtcli report` and `rtcli compare sweeps` show
them: the outcomes, the worst and the best run per axis, the settings that vary, the
table; gates on the worst case; ratios of one sweep's worst case to another's and of the
runs both made.

A gate on a sweep holds when every run that replayed is within it and none diverged or
failed (a sweep certifies its worst case).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from typing import Any

from rtcli.api import arguments
from rtcli.api.display import Shown, figure
from rtcli.api.reports import (
    FIGURES,
    UNITS,
    Check,
    Report,
    Threshold,
    axes_of,
    check_fail_if_worse,
    check_thresholds,
    times,
)
from rtcli.api.sweep_result import Sweep, read_sweep, sweep_of
from rtcli.core.errors import InvalidInputError
from rtcli.core.study.sweep import AXES, COLUMN_NAMES, SETTINGS, Row, SweepTable
from rtcli.io.mcap import read_mcap
from rtcli.io.robot_files import read_provenance
from rtcli.io.run_summary import load_contents, summarize
from rtcli.io.summary_document import number

SweepInput = str | PathLike[str] | Sweep
"""A sweep file or a sweep in memory."""


def _record(row: Row | None) -> dict[str, Any] | None:
    if row is None:
        return None
    return {k: number(v) if isinstance(v, float) else v for k, v in zip(COLUMN_NAMES, row,
            strict=True)}  # fmt: skip


def varied_settings(table: SweepTable) -> dict[str, list[Any]]:
    """The settings that take more than one value in the sweep, with their values."""
    out = {}
    for name in SETTINGS:
        values = list(dict.fromkeys(row[COLUMN_NAMES.index(name)] for row in table.rows))
        if len(values) > 1:
            out[name] = values
    return out


@dataclass(frozen=True, eq=False, repr=False)
class SweepReport(Shown):
    """`rtcli report` of a sweep: where it is (`file`), the sweep, the gates applied."""

    file: str
    sweep: Sweep
    checks: tuple[Check, ...] = ()

    @property
    def passed(self) -> bool:
        """Whether every gate held (True without gates)."""
        return all(c.passed for c in self.checks)

    def headline(self) -> str:
        gates = ""
        if self.checks:
            gates = f", {sum(c.passed for c in self.checks)} of {len(self.checks)} gates held"
        return f"{self.file}: {self.sweep.headline()}{gates}"

    def summary(self) -> str:
        lines = [repr(self), *self.sweep.summary().splitlines()[1:]]
        lines += [f"{'passed' if c.passed else 'FAILED'}: {c.message}" for c in self.checks]
        return "\n".join(lines)

    def worst(self, axis: str) -> Row | None:
        """The run of largest RMS error on `axis` among those that replayed."""
        return self.sweep.table.extreme(axis, worst=True)

    def best(self, axis: str) -> Row | None:
        """The run of smallest RMS error on `axis`."""
        return self.sweep.table.extreme(axis, worst=False)

    def median(self, axis: str) -> float:
        """Median RMS error on `axis` of the runs that replayed (NaN if none did)."""
        return _figures(self.sweep)[axis].median

    @property
    def document(self) -> dict[str, Any]:
        """The JSON document of `rtcli report --json` for a sweep (schema
        rtcli.sweep-report/1): outcomes, the settings that vary, per axis the worst, median
        and best RMS (with the worst and best runs), every row, the gates."""
        table = self.sweep.table
        figures = _figures(self.sweep)
        return {
            "schema": "rtcli.sweep-report/1",
            "file": self.file,
            "kind": "sweep",
            "description": self.sweep.description,
            "runs": len(table.rows),
            "outcomes": self.sweep.counts,
            "varied": varied_settings(table),
            "axes": {
                axis: {
                    "unit": UNITS[axis],
                    "worst": _record(self.worst(axis)),
                    "median_rms": number(figures[axis].median),
                    "best": _record(self.best(axis)),
                }
                for axis in AXES
            },
            "rows": [_record(row) for row in table.rows],
            "checks": [c.document() for c in self.checks],
        }


def _sweep(item: SweepInput, name: str = "item") -> tuple[str, Sweep]:
    checked = arguments.result_or_path(name, item, (Sweep,), "a sweep file")
    if isinstance(checked, Sweep):
        return "<Sweep>", checked
    return str(checked), read_sweep(checked)


def sweep_checks(name: str, sweep: Sweep, thresholds: Sequence[Threshold]) -> list[Check]:
    """Each gate applied to the sweep's worst run (a diverged or failed run fails all)."""
    counts = sweep.counts
    broken = counts["diverged"] + counts["failed"]
    checks = []
    for th in thresholds:
        key, figure = FIGURES[th.option]
        column = sweep.table.column(f"{key}_{th.axis}")
        ok = sweep.table.column("outcome") == "ok"
        value = float(column[ok].max()) if ok.any() else math.nan
        index = int(sweep.table.column("index")[ok][column[ok].argmax()]) if ok.any() else -1
        passed = value <= th.limit and not broken
        unit = UNITS[th.axis]
        verb = "within" if value <= th.limit else "exceeds"
        message = (
            f"{th.axis}: worst {figure} {value:.3e} {unit} (run {index}) {verb} "
            f"{th.option} {th.limit:.3e} {unit}"
        )
        if broken:
            message += f" but fails: {broken} run(s) of {name} diverged or failed"
        checks.append(Check(th, value, passed, message))
    return checks


def report_any(
    file: str | PathLike[str], thresholds: Sequence[Threshold] = (), error: str = "measured",
    goal: str | PathLike[str] | None = None,
) -> Report | SweepReport:  # fmt: skip
    """`rtcli report` of any rtcli file: a sweep's report for a sweep file, a run's (or a
    path's) otherwise, its gates on the `error` ("measured" or "true"); of a rosbag2
    recording read with its `goal` (`rtcli.api.recordings`). The file is read once."""
    from rtcli.io.recorded_files import is_recording

    path = arguments.path("file", file)
    if is_recording(path):
        from rtcli.api.reports import report_with

        return report_with(path, thresholds, error, goal)
    contents = read_mcap(path)
    if read_provenance(contents).kind == "sweep":
        sweep = sweep_of(contents)
        return SweepReport(str(file), sweep, tuple(sweep_checks(str(file), sweep, thresholds)))
    summary = summarize(load_contents(contents))
    judged = summary.judged_on(error) if thresholds else summary
    return Report(summary, tuple(check_thresholds(judged, list(thresholds))), error)


def report_sweep(
    item: SweepInput,
    *,
    max_rms: Mapping[str, float] | None = None,
    max_abs: Mapping[str, float] | None = None,
) -> SweepReport:
    """A sweep's outcomes, worst, median and best runs per axis, with the gates `max_rms`,
    `max_abs` ({axis: limit}, rad or m) on its worst run.

    Example: ``rtcli.report_sweep("sweep.mcap", max_rms={"arm": 1e-4}).passed``
    """
    from rtcli.api.reports import thresholds_of

    thresholds = thresholds_of("--max-rms", max_rms) + thresholds_of("--max-abs", max_abs)
    name, sweep = _sweep(item)
    return SweepReport(name, sweep, tuple(sweep_checks(name, sweep, thresholds)))


# --- comparisons ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepFigures:
    """One sweep's figures on one axis: worst, median and best RMS of the runs that
    replayed, and how many diverged or failed."""

    worst: float
    median: float
    best: float
    broken: int


@dataclass(frozen=True, eq=False, repr=False)
class SweepComparison(Shown):
    """`rtcli compare sweeps`: per sweep (the base first) and axis its figures, their
    ratios to the base's (below 1: better), per other sweep and axis the runs both made
    (same settings) and how many of those are better and worse, a sentence each, and the
    `--fail-if-worse` checks as (failed, message)."""

    names: tuple[str, ...]
    figures: tuple[dict[str, SweepFigures], ...]
    matched: tuple[dict[str, tuple[int, int, int]], ...]
    sentences: tuple[str, ...]
    checks: tuple[tuple[bool, str], ...] = ()

    @property
    def passed(self) -> bool:
        """Whether no sweep's worst case is more than the allowed % worse than the base's."""
        return not any(failed for failed, _ in self.checks)

    def headline(self) -> str:
        gate = "" if not self.checks else (", passed" if self.passed else ", FAILED")
        worst = self.figures[0]
        return (
            f"{len(self.names) - 1} against {self.names[0]} (worst turntable "
            f"{figure(worst['turntable'].worst, 'rad')}, arm {figure(worst['arm'].worst, 'm')})"
            f"{gate}"
        )

    def summary(self) -> str:
        return "\n".join([repr(self), *self.sentences, *(m for _, m in self.checks)])

    @property
    def document(self) -> dict[str, Any]:
        """The JSON document of `rtcli compare sweeps --json` (schema rtcli.compare-sweeps/1)."""
        base = self.figures[0]
        sweeps = []
        for name, figures, matched in zip(self.names, self.figures, self.matched, strict=True):
            sweeps.append({
                "file": name,
                "axes": {
                    axis: {
                        "worst_rms": number(f.worst), "median_rms": number(f.median),
                        "best_rms": number(f.best), "diverged_or_failed": f.broken,
                        "worst_ratio_to_base": number(_ratio(f.worst, base[axis].worst)),
                        "matched_runs": matched[axis][0],
                        "matched_better": matched[axis][1],
                        "matched_worse": matched[axis][2],
                    }
                    for axis, f in figures.items()
                },
            })  # fmt: skip
        return {
            "schema": "rtcli.compare-sweeps/1",
            "base": self.names[0],
            "sweeps": sweeps,
            "sentences": list(self.sentences),
            "checks": [{"passed": not failed, "message": m} for failed, m in self.checks],
        }


def _ratio(value: float, base: float) -> float:
    from rtcli.core.study.statistics import ratio

    return ratio(value, base)


def _figures(sweep: Sweep) -> dict[str, SweepFigures]:
    table = sweep.table
    ok = table.column("outcome") == "ok"
    broken = int((~ok).sum())
    out = {}
    for axis in AXES:
        values = table.column(f"rms_{axis}")[ok]
        if values.size:
            out[axis] = SweepFigures(float(values.max()), float(statistics.median(values.tolist())),
                                     float(values.min()), broken)  # fmt: skip
        else:
            out[axis] = SweepFigures(math.nan, math.nan, math.nan, broken)
    return out


def _matched(base: Sweep, other: Sweep) -> dict[str, tuple[int, int, int]]:
    """Per axis: runs of the same settings in both (that replayed in both), and how many
    of those `other` does better and worse."""
    settings = [COLUMN_NAMES.index(n) for n in SETTINGS]

    def key(row: Row) -> tuple[Any, ...]:
        return tuple(row[i] for i in settings)

    ok = COLUMN_NAMES.index("outcome")
    theirs = {key(r): r for r in other.table.rows if r[ok] == "ok"}
    out = {}
    for axis in AXES:
        column = COLUMN_NAMES.index(f"rms_{axis}")
        pairs = [(r[column], theirs[key(r)][column]) for r in base.table.rows
                 if r[ok] == "ok" and key(r) in theirs]  # fmt: skip
        better = sum(mine < ref for ref, mine in pairs)
        worse = sum(mine > ref for ref, mine in pairs)
        out[axis] = (len(pairs), better, worse)
    return out


def compare_sweeps(
    base: SweepInput,
    *others: SweepInput,
    fail_if_worse: float | None = None,
    axes: str | Sequence[str] | None = None,
    axis: str | Sequence[str] | None = None,
) -> SweepComparison:
    """Compare sweeps with a base sweep: the worst, median and best RMS per axis as
    ratios to the base's, and the runs both made; `fail_if_worse` PCT checks each sweep's
    worst RMS on `axes` (or `axis`, as `--axis` names it; default all three) against the
    base's (a diverged or failed run fails).

    Example: ``rtcli.compare_sweeps("base.mcap", "new.mcap", fail_if_worse=5).passed``
    """
    chosen = axes_of(axes, axis)
    fail_if_worse = check_fail_if_worse(fail_if_worse)
    items = [("base", base)] + [("others", item) for item in others]
    for name, item in items:
        arguments.result_or_path(name, item, (Sweep,), "a sweep file")
    if not others:
        raise InvalidInputError("compare sweeps needs a base and at least one other sweep")
    loaded = [_sweep(item, name) for name, item in items]
    names = tuple(name for name, _ in loaded)
    figures = tuple(_figures(s) for _, s in loaded)
    matched = tuple(_matched(loaded[0][1], s) for _, s in loaded)
    sentences = []
    for name, f, m in zip(names[1:], figures[1:], matched[1:], strict=True):
        for ax in AXES:
            sentences.append(_sentence(name, names[0], ax, f[ax], figures[0][ax], m[ax]))
    checks = []
    if fail_if_worse is not None:
        for name, f in zip(names[1:], figures[1:], strict=True):
            for ax in chosen:
                value, ref = f[ax].worst, figures[0][ax].worst
                worse = (value / ref - 1.0) * 100.0 if ref > 0 else math.inf
                failed = not worse <= fail_if_worse or f[ax].broken > 0
                unit = UNITS[ax]
                verdict = "exceeds" if failed else "within"
                broken = f"; {f[ax].broken} run(s) diverged or failed" if f[ax].broken else ""
                checks.append((failed, f"{name}: worst {ax} RMS {value:.3g} {unit} vs base "
                               f"{ref:.3g} {unit} ({worse:+.1f} %){broken} {verdict} "
                               f"--fail-if-worse {fail_if_worse:g} %"))  # fmt: skip
    return SweepComparison(names, figures, matched, tuple(sentences), tuple(checks))


def _sentence(name: str, base: str, axis: str, f: SweepFigures, b: SweepFigures,
              matched: tuple[int, int, int]) -> str:  # fmt: skip
    unit = UNITS[axis]
    r = _ratio(f.worst, b.worst)
    words = axis.replace("_", " ")
    if math.isnan(r):
        head = f"{name}'s worst {words} RMS cannot be compared with {base}'s"
    elif abs(r - 1.0) <= 0.01:
        head = f"{name}'s worst {words} RMS is about {base}'s"
    elif r < 1.0:
        head = f"{name}'s worst {words} RMS is {times(1.0 / r, 2)}× better than {base}'s"
    else:
        head = f"{name}'s worst {words} RMS is {times(r, 2)}× worse than {base}'s"
    count, better, worse = matched
    runs = f"; of {count} runs both made, {better} are better, {worse} worse" if count else ""
    return f"{head} ({f.worst:.2e} {unit} vs {b.worst:.2e} {unit}){runs}"
