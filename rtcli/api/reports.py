"""Reports and comparisons: the error statistics that `rtcli report` and `rtcli compare
runs` show and gate CI on, of run files or of runs in memory.

Ratios are other / base (below 1: the other run is better). A diverged run fails every
gate and is no base to gate on.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from os import PathLike
from pathlib import Path
from typing import Any, Protocol

from rtcli.api import arguments
from rtcli.api.display import Shown, figure, figures
from rtcli.core.errors import ArgumentError, InvalidInputError, Option
from rtcli.core.study.statistics import percent_worse, ratio
from rtcli.io.mcap import parse_mcap
from rtcli.io.run_summary import (
    AXES,
    AXIS_UNITS,
    FileData,
    FileSummary,
    Setting,
    label_of,
    load_contents,
    load_file,
    same_path,
    settings_of,
    summarize,
)
from rtcli.io.summary_document import number, summary_document

UNITS = AXIS_UNITS
FIGURES = {"--max-rms": ("rms", "RMS"), "--max-abs": ("max_abs", "max |e|")}
"""The gates: option → (figure of the statistics, how a sentence names it)."""
METRICS = ("rms", "max_abs", "p95", "last")
"""Figures compared: RMS, max |e|, 95th percentile of |e|, RMS of the last wave."""
SAME = 0.01
"""Ratios within 1 ± SAME read 'about the same'."""
IGNORED_SETTINGS = ("profile_digest",)
"""Settings not listed as differing (the profile's name says it; a digest gets a warning)."""


class InMemory(Protocol):
    """A result in memory (`rtcli.Run`, `Voltages`, …): the bytes of the file it writes."""

    def to_bytes(self) -> bytes:
        """The MCAP file's bytes."""
        ...


Input = str | PathLike[str] | InMemory
"""A run file (or any rtcli file, for `report`) or a result in memory."""
OPTIONS = {"--max-rms": "max_rms", "--max-abs": "max_abs"}
"""The gates' options → their API keywords."""
ERRORS = ("measured", "true")
"""What a gate or a comparison judges: what the encoders show (the default: what a real
robot can check) or the simulation's true error q_d − q."""


@dataclass(frozen=True)
class Threshold:
    """A gate: `option` (--max-rms or --max-abs) on `axis`, `limit` in the axis's unit."""

    option: str
    axis: str
    limit: float


@dataclass(frozen=True)
class Check:
    """A gate applied: the figure measured, whether it held, and the sentence saying so."""

    threshold: Threshold
    value: float
    passed: bool
    message: str

    def document(self) -> dict[str, Any]:
        """The entry of ``checks`` in the JSON document."""
        return {
            "option": self.threshold.option,
            "axis": self.threshold.axis,
            "figure": FIGURES[self.threshold.option][0],
            "limit": float(self.threshold.limit),
            "value": number(self.value),
            "passed": self.passed,
            "message": self.message,
        }


def _pair(value: float, limit: float) -> tuple[str, str]:
    """Both figures with the fewest digits (3 or more) that tell them apart."""
    for digits in range(2, 9):
        a, b = f"{value:.{digits}e}", f"{limit:.{digits}e}"
        if a != b or value == limit:
            return a, b
    return a, b


def check_thresholds(summary: FileSummary, thresholds: list[Threshold]) -> list[Check]:
    """Apply each gate to a run's statistics (a NaN figure fails)."""
    if not thresholds:
        return []
    if summary.errors is None:
        raise InvalidInputError(
            (f"{summary.file}: a {summary.kind} file holds no tracking error; ",
             Option("max_rms"), " and ", Option("max_abs"), " need a run file"),
            hint="make one with `rtcli replay VOLTAGES.mcap -o RUN.mcap`",
        )  # fmt: skip
    checks = []
    for th in thresholds:
        key, name = FIGURES[th.option]
        value = float(getattr(summary.errors[th.axis], key))
        passed = value <= th.limit and not summary.diverged
        shown, limit = _pair(value, th.limit)
        unit = UNITS[th.axis]
        verb = "within" if value <= th.limit else "exceeds"
        which = "true " if summary.error == "true" else ""
        message = f"{th.axis}: {which}{name} {shown} {unit} {verb} {th.option} {limit} {unit}"
        if summary.diverged:
            message += " but fails: the run diverged"
        checks.append(Check(th, value, passed, message))
    return checks


def _figure(s: FileSummary, axis: str, metric: str) -> float:
    if s.errors is None:
        return math.nan
    st = s.errors[axis]
    return st.last_span_rms if metric == "last" else float(getattr(st, metric))


def ratios_to_base(summaries: Sequence[FileSummary]) -> list[dict[str, dict[str, float]]]:
    """Per run, per axis, per metric: figure / the base's figure."""
    base = summaries[0]
    return [
        {
            axis: {m: ratio(_figure(s, axis, m), _figure(base, axis, m)) for m in METRICS}
            for axis in AXES
        }
        for s in summaries
    ]


def differing_settings(summaries: Sequence[FileSummary]) -> dict[str, list[Setting]]:
    """The settings whose values are not the same in every run, in first-seen order."""
    keys: list[str] = []
    for s in summaries:
        keys += [k for k in s.settings if k not in keys and k not in IGNORED_SETTINGS]
    out: dict[str, list[Setting]] = {}
    for key in keys:
        values = [s.settings.get(key) for s in summaries]
        if any(v != values[0] for v in values[1:]):
            out[key] = values
    return out


def times(ratio: float, digits: int = 3) -> str:
    """A ratio as people read one: ``0.386``, ``6.3``, ``150`` (never ``1.5e+02``)."""
    if not math.isfinite(ratio):
        return "-" if math.isnan(ratio) else "∞"
    if abs(ratio) >= 10 ** (digits - 1):
        return f"{ratio:.0f}"
    return f"{ratio:.{digits}g}"


def _axis_words(axis: str) -> str:
    return "the " + axis.replace("_", " ")


def sentence(s: FileSummary, base: FileSummary, axis: str, r: float) -> str:
    """'run.mcap (adaptive, 50 kg, simulation) is 6.3× better on the arm than base.mcap
    (RMS 6.57e-06 m vs 4.12e-05 m)'."""
    who = named(s, labelled=True)
    figures = (
        f"(RMS {_figure(s, axis, 'rms'):.2e} {UNITS[axis]} vs "
        f"{_figure(base, axis, 'rms'):.2e} {UNITS[axis]})"
    )
    where = f"on {_axis_words(axis)} than {named(base)}"
    if math.isnan(r):
        return f"{who} cannot be compared {where}: no figure"
    if math.isinf(r):
        return f"{who} is worse {where}, whose error is zero {figures}"
    if abs(r - 1.0) <= SAME:
        return f"{who} is about the same on {_axis_words(axis)} as {named(base)} {figures}"
    if r < 1.0:
        factor = 1.0 / r if r > 0.0 else math.inf
        amount = f"{(1.0 - r) * 100:.0f} %" if factor < 1.1 else f"{times(factor, 2)}×"
        return f"{who} is {amount} better {where} {figures}"
    amount = f"{(r - 1.0) * 100:.0f} %" if r < 1.1 else f"{times(r, 2)}×"
    return f"{who} is {amount} worse {where} {figures}"


def warnings_for(summaries: Sequence[FileSummary], same_paths: Sequence[bool]) -> list[str]:
    """Warnings for runs of another path or profile than the base's."""
    base = summaries[0]
    out = []
    for s, same in zip(summaries[1:], same_paths[1:], strict=True):
        if not same:
            out.append(
                f"{s.file} follows another path than the base {base.file} "
                "(its /trajectory differs); the figures are compared anyway"
            )
        if s.settings.get("profile_digest") != base.settings.get("profile_digest"):
            out.append(
                f"{s.file} was run with another profile ('{s.settings.get('profile')}', "
                f"{str(s.settings.get('profile_digest'))[:19]}…) than the base "
                f"('{base.settings.get('profile')}', "
                f"{str(base.settings.get('profile_digest'))[:19]}…); compared anyway"
            )
    return out


def worse_checks(
    summaries: Sequence[FileSummary], percent: float, axes: Sequence[str]
) -> list[tuple[bool, str]]:
    """`--fail-if-worse`: (failed, message) for every run after the base and every axis."""
    base = summaries[0]
    out = []
    if base.diverged:
        out.append((True, f"{base.file}: the base run diverged; it is no base to gate on"))
    for s in summaries[1:]:
        if s.diverged:
            out.append((True, f"{s.file}: the run diverged; it fails --fail-if-worse"))
            continue
        for axis in axes:
            value, ref = _figure(s, axis, "rms"), _figure(base, axis, "rms")
            worse = percent_worse(value, ref)
            unit = UNITS[axis]
            failed = not worse <= percent  # NaN fails
            change = "n/a" if math.isnan(worse) else f"{worse:+.1f} %"
            message = (
                f"{s.file}: {axis} RMS {value:.3g} {unit} vs base {ref:.3g} {unit} "
                f"({change}) {'exceeds' if failed else 'within'} --fail-if-worse {percent:g} %"
            )
            out.append((failed, message))
    return out


def comparison_document(
    summaries: Sequence[FileSummary],
    ratios: Sequence[Mapping[str, Mapping[str, float]]],
    differing: Mapping[str, Sequence[Setting]],
    sentences: Sequence[str],
    warnings: Sequence[str],
    checks: Sequence[tuple[bool, str]],
    percent: float | None,
) -> dict[str, Any]:
    """The JSON document of `compare runs --json` (schema rtcli.compare/1)."""
    runs = []
    for s, r in zip(summaries, ratios, strict=True):
        doc = summary_document(s)
        runs.append(
            {
                "file": doc["file"],
                "label": doc["label"],
                "settings": doc["settings"],
                "axes": doc["axes"],
                "effort": doc["effort"],
                "parameters": doc["parameters"],
                "ratio_to_base": {
                    axis: {
                        ("last_wave_rms" if m == "last" else m): number(v) for m, v in per.items()
                    }
                    for axis, per in r.items()
                },
            }
        )
    return {
        "schema": "rtcli.compare/1",
        "base": str(summaries[0].file),
        "runs": runs,
        "differing_settings": {k: list(v) for k, v in differing.items()},
        "sentences": list(sentences),
        "warnings": list(warnings),
        "fail_if_worse": percent,
        "checks": [{"passed": not failed, "message": m} for failed, m in checks],
    }


def data_of(
    item: Input, position: int = 1, name: str = "item", goal: Input | None = None
) -> FileData:
    """What a file (CRCs checked, contents validated) or a result in memory holds, read
    as the command line reads the file; a result is named by what it is (its label:
    'adaptive, 50 kg, simulation, replay 5'). `name`: the argument `item` was given as.
    A rosbag2 recording of an exported goal is read with that goal (`goal`: the voltages
    or run file `rtcli export` was given; `rtcli.api.recordings`)."""
    if isinstance(item, str | PathLike):
        from rtcli.io.recorded_files import is_recording, recording_data

        path = arguments.path(name, item)
        if is_recording(path):
            return recording_data(path, goal_argument(goal))
        return load_file(path)
    if not callable(getattr(item, "to_bytes", None)):
        raise arguments.wrong_type(name, item, "a file (str or os.PathLike) or a result (Run, …)")
    kind = type(item).__name__
    data = load_contents(parse_mcap(item.to_bytes(), Path(f"<{kind} {position}>")))
    return replace(data, path=Path(label_of(settings_of(data)) or kind))


def datas_of(
    items: Sequence[Input], names: Sequence[str] = (), goal: Input | None = None
) -> list[FileData]:
    """`data_of` of several items (given as the arguments `names`, the last one for the
    rest; recordings with `goal`); results in memory named alike are told apart ('#2')."""
    given = [names[min(k, len(names) - 1)] if names else "items" for k in range(len(items))]
    pairs = enumerate(zip(items, given, strict=True), 1)
    datas = [data_of(item, k, n, goal) for k, (item, n) in pairs]
    seen: dict[Path, int] = {}
    out = []
    for item, data in zip(items, datas, strict=True):
        named = data
        if not isinstance(item, str | PathLike):
            seen[data.path] = seen.get(data.path, 0) + 1
            if seen[data.path] > 1:
                named = replace(data, path=Path(f"{data.path} #{seen[data.path]}"))
        out.append(named)
    return out


def goal_argument(goal: Input | None) -> Path | None:
    """The goal file of a recording (None: not given)."""
    if goal is None:
        return None
    if not isinstance(goal, str | PathLike):
        raise arguments.wrong_type("goal", goal, "a voltages or run file (str or os.PathLike)")
    return arguments.path("goal", goal)


def named(summary: FileSummary, labelled: bool = False) -> str:
    """How a sentence names a run: 'run.mcap' ('run.mcap (adaptive, 50 kg, simulation)'
    when `labelled`), or one in memory by what it is: 'the run (adaptive, 50 kg, …)'."""
    if in_memory(summary):
        return f"the run ({summary.file.name})"
    return f"{summary.file.name} ({summary.label})" if labelled else summary.file.name


def in_memory(summary: FileSummary) -> bool:
    """Whether a summary is of a result in memory (named by its label, not a file)."""
    name = summary.file.name
    return name == summary.label or name.startswith(summary.label + " #")


@dataclass(frozen=True, eq=False, repr=False)
class Report(Shown):
    """`rtcli report` of one file or run: its statistics (`statistics`: per axis RMS, max
    |e| and when, mean, 95th percentile, RMS per wave, as the encoders show them, the true
    error's beside and the encoders' floor; effort; parameters; settings; the figures per
    axis also as `rms`, `true_rms`, `floor`, `max_abs`, `per_wave`), the gates applied
    (`checks`) to the `error` they judge, and whether they all held. `summary()` is the
    report as text."""

    statistics: FileSummary
    checks: tuple[Check, ...] = ()
    error: str = "measured"

    def _figure(self, key: str, error: str = "measured") -> dict[str, float]:
        errors = self.statistics.errors_of(error)
        return {} if errors is None else {a: float(getattr(e, key)) for a, e in errors.items()}

    @property
    def rms(self) -> dict[str, float]:
        """RMS tracking error per axis (rad, m, rad) as the encoders show it; empty for a
        file without a run."""
        return self._figure("rms")

    @property
    def true_rms(self) -> dict[str, float]:
        """RMS true tracking error per axis of a simulated run; empty for a recording."""
        return self._figure("rms", "true")

    @property
    def floor(self) -> dict[str, float]:
        """Per axis the RMS a perfect tracker would show on the encoders along this path;
        empty without a run or a profile."""
        return dict(self.statistics.floor or {})

    @property
    def max_abs(self) -> dict[str, float]:
        """Largest |e| per axis; empty for a file without a run."""
        return self._figure("max_abs")

    @property
    def per_wave(self) -> dict[str, tuple[float, ...]]:
        """RMS error of each wave (or segment) per axis."""
        errors = self.statistics.errors
        return {} if errors is None else {a: tuple(e.span_rms) for a, e in errors.items()}

    def headline(self) -> str:
        s = self.statistics
        what = s.file.name if in_memory(s) else f"{s.file.name}, {s.label}"
        body = f"{s.kind} {what}"
        if s.errors is not None:
            body += ": RMS " + figures(self.rms)
        if s.diverged:
            body += ", diverged"
        if self.checks:
            held = sum(c.passed for c in self.checks)
            body += f", {held} of {len(self.checks)} gates held"
        return body

    def summary(self) -> str:
        s = self.statistics
        lines = [repr(self), f"file: {s.file}", f"samples: {s.samples}, {s.duration:.2f} s"]
        for axis, e in (s.errors or {}).items():
            unit = UNITS[axis]
            lines.append(f"{axis}: RMS {figure(e.rms, unit)}, max |e| "
                         f"{figure(e.max_abs, unit)} at {e.max_abs_time:.3f} s, mean "
                         f"{figure(e.mean, unit)}, p95 {figure(e.p95, unit)}")  # fmt: skip
        lines += [f"{'passed' if c.passed else 'FAILED'}: {c.message}" for c in self.checks]
        return "\n".join(lines)

    @property
    def passed(self) -> bool:
        """Whether every gate held (True without gates)."""
        return all(c.passed for c in self.checks)

    @property
    def document(self) -> dict[str, Any]:
        """The JSON document of `rtcli report --json` (schema rtcli.report/2): the file's
        (`summary_document`), the gates' `checks` and the `error` they judge."""
        document = summary_document(self.statistics)
        document["error"] = self.error
        document["checks"] = [c.document() for c in self.checks]
        return document


def thresholds_of(option: str, limits: Mapping[str, float] | None) -> list[Threshold]:
    """{axis: limit} of one gate option (--max-rms: `max_rms`) → thresholds; an
    ArgumentError for an unknown axis or a limit that is not a finite number >= 0."""
    name = OPTIONS[option]
    out = []
    for axis, limit in arguments.limits(name, limits).items():
        if axis not in AXES:
            known = ", ".join(AXES)
            raise ArgumentError(name, {axis: limit}, f"unknown axis {axis!r}; known axes: {known}")
        if not limit >= 0.0:
            raise ArgumentError(name, {axis: limit}, f"expected a limit >= 0 {UNITS[axis]}")
        out.append(Threshold(option, axis, limit))
    return out


def report(
    item: Input,
    *,
    max_rms: Mapping[str, float] | None = None,
    max_abs: Mapping[str, float] | None = None,
    error: str = "measured",
    goal: Input | None = None,
) -> Report:
    """The statistics of a run (or of any rtcli file: a path's), as `rtcli report` shows
    them — what the encoders show, the true error beside (a simulated run's) and the
    encoders' floor — and the gates `max_rms`, `max_abs` ({axis: limit}, rad or m) applied
    to the `error` ("measured", the default, or "true"). A rosbag2 recording of an exported
    goal is read with `goal`, the voltages or run file `rtcli export` was given.

    Example: ``rtcli.report("run.mcap", max_rms={"arm": 2e-4}).passed``
    """
    thresholds = thresholds_of("--max-rms", max_rms) + thresholds_of("--max-abs", max_abs)
    chosen = arguments.choice("error", error, ERRORS)
    return report_with(item, thresholds, chosen, goal_argument(goal))


def report_with(
    item: Input, thresholds: Sequence[Threshold], error: str = "measured",
    goal: Input | None = None,
) -> Report:  # fmt: skip
    """`report` with the gates already parsed (the command line's)."""
    summary = summarize(data_of(item, name="item", goal=goal))
    judged = summary.judged_on(error) if thresholds else summary
    return Report(summary, tuple(check_thresholds(judged, list(thresholds))), error)


@dataclass(frozen=True, eq=False, repr=False)
class Comparison(Shown):
    """`rtcli compare runs`: the runs' statistics (`summaries`, the base first), per run,
    axis and metric the ratio to the base, the settings that differ, a sentence per run and
    axis, warnings (another path or profile than the base's), and the `--fail-if-worse`
    checks as (failed, message)."""

    summaries: tuple[FileSummary, ...]
    ratios: tuple[dict[str, dict[str, float]], ...]
    differing: dict[str, list[Setting]]
    sentences: tuple[str, ...]
    warnings: tuple[str, ...]
    checks: tuple[tuple[bool, str], ...] = ()
    fail_if_worse: float | None = None
    axes: tuple[str, ...] = field(default=AXES)

    @property
    def passed(self) -> bool:
        """Whether no run is more than `fail_if_worse` % worse (True without the gate)."""
        return not any(failed for failed, _ in self.checks)

    def headline(self) -> str:
        base = self.summaries[0]
        name = named(base, labelled=True)
        gate = "" if self.fail_if_worse is None else (", passed" if self.passed else ", FAILED")
        return f"{len(self.summaries) - 1} against {name}{gate}"

    def summary(self) -> str:
        return "\n".join([repr(self), *self.sentences, *(f"warning: {w}" for w in self.warnings),
                          *(m for _, m in self.checks)])  # fmt: skip

    @property
    def document(self) -> dict[str, Any]:
        """The JSON document of `rtcli compare runs --json` (schema rtcli.compare/1)."""
        return comparison_document(
            self.summaries, self.ratios, self.differing, self.sentences, self.warnings,
            self.checks, self.fail_if_worse,
        )  # fmt: skip


def check_fail_if_worse(pct: float | None) -> float | None:
    """A `fail_if_worse` (--fail-if-worse PCT) is None or a finite percentage >= 0."""
    pct = arguments.optional(arguments.real, "fail_if_worse", pct)
    if pct is not None and not pct >= 0.0:
        raise ArgumentError("fail_if_worse", pct, "expected a percentage >= 0")
    return pct


def axes_of(axes: Any, axis: Any) -> tuple[str, ...]:
    """The axes a gate checks: `axes` or `axis` (the command line's --axis), each a name or
    several; all three when neither is given."""
    if axes is not None and axis is not None:
        raise ArgumentError("axis", axis, ("give either this or ", Option("axes"), ", not both"))
    name = "axes" if axes is not None else "axis"
    given = arguments.texts(name, axes if axes is not None else axis) if (axes or axis) else ()
    chosen = tuple(dict.fromkeys(given)) or AXES
    unknown = [a for a in chosen if a not in AXES]
    if unknown:
        raise ArgumentError(name, unknown[0],
                            f"unknown axis; known axes: {', '.join(AXES)}")  # fmt: skip
    return chosen


def compare(
    base: Input,
    *others: Input,
    fail_if_worse: float | None = None,
    axes: str | Sequence[str] | None = None,
    axis: str | Sequence[str] | None = None,
    error: str = "measured",
    goal: Input | None = None,
) -> Comparison:
    """Compare runs with a base run: statistics side by side, ratios to the base ("… is
    6.3× better on the arm"), the settings that differ; `fail_if_worse` PCT checks every
    run's RMS on `axes` (or `axis`, as `--axis` names it: one axis or several; default:
    all three) against the base's; all of the `error` ("measured", the default, what the
    encoders show, or "true", the simulation's). Runs in memory are named by what they are
    ('adaptive, 50 kg, simulation, replay 5'). Recordings among them are read with `goal`
    (`report`'s).

    Example: ``rtcli.compare(fixed, adaptive).sentences``
    """
    chosen = axes_of(axes, axis)
    fail_if_worse = check_fail_if_worse(fail_if_worse)
    error = arguments.choice("error", error, ERRORS)
    files = datas_of((base, *others), ("base", "others"), goal_argument(goal))
    for data in files:
        if data.run is None:
            raise InvalidInputError(
                f"{data.path}: a {data.info.kind} file, not a run; compare runs takes run files",
                hint="compare sweeps with `rtcli compare sweeps`"
                if data.info.kind == "sweep"
                else "make one with `rtcli replay VOLTAGES.mcap -o RUN.mcap`",
            )
    summaries = [summarize(d).judged_on(error) for d in files]
    reference = files[0].trajectory
    same_paths = [
        d.trajectory is not None and reference is not None and same_path(reference, d.trajectory)
        for d in files
    ]
    ratios = ratios_to_base(summaries)
    sentences = [
        sentence(s, summaries[0], a, r[a]["rms"])
        for s, r in zip(summaries[1:], ratios[1:], strict=True)
        for a in AXES
    ]
    checks = worse_checks(summaries, fail_if_worse, chosen) if fail_if_worse is not None else []
    return Comparison(
        tuple(summaries), tuple(ratios), differing_settings(summaries), tuple(sentences),
        tuple(warnings_for(summaries, same_paths)), tuple(checks), fail_if_worse, chosen,
    )  # fmt: skip
